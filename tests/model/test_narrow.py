"""Narrowing a compact U-Net (depthfill.model.narrow) and starting a narrower training run from a wider checkpoint."""
import pytest
import torch
from torch import nn

from depthfill.errors import InputError
from depthfill.model import ModelConfig, build_model
from depthfill.model.checkpoint import save_model
from depthfill.model.narrow import narrow_compact
from depthfill.train.loop import init_from_checkpoint

WIDE = ModelConfig(width=4, levels=2, native_width=64)


def _wide(seed=0):
    torch.manual_seed(seed)
    model = build_model(WIDE)
    for m in model.modules():  # non-trivial running statistics
        if isinstance(m, nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
    return model.eval()


def _silence_all_but(model, width, seed=0):
    """Zero gamma and beta of the channels a width-``width`` network drops (their outputs become exactly 0), and the
    normal head's output weights that read its dropped hidden channels: the narrow network is then exact."""
    g = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, nn.BatchNorm2d):
            n = m.num_features
            keep = max(1, n * width // WIDE.width) if n != 3 else n  # heads' 3-class BN (none here) untouched
            gamma = torch.rand(n, generator=g) + 0.5
            drop = torch.randperm(n, generator=g)[: n - keep]
            gamma[drop] = 0.0
            m.weight.data.copy_(gamma)
            m.bias.data[drop] = 0.0
    last = model.heads["normals"][2]
    hidden = last.in_channels
    keep = hidden * width // WIDE.width
    drop = torch.randperm(hidden, generator=g)[: hidden - keep]
    last.weight.data[:, drop] = 0.0


@torch.no_grad()
def test_same_width_is_the_same_network():
    wide = _wide()
    same, cfg = narrow_compact(wide, WIDE.width)
    assert cfg == WIDE
    x = torch.randn(2, 3, 32, 48, generator=torch.Generator().manual_seed(1))
    a, b = wide(x), same(x)
    for k in a:
        assert torch.equal(a[k], b[k]), k


@torch.no_grad()
def test_narrow_network_is_exact_when_the_dropped_channels_are_silent():
    wide = _wide()
    _silence_all_but(wide, 2)
    narrow, cfg = narrow_compact(wide, 2)
    assert cfg.width == 2
    assert sum(p.numel() for p in narrow.parameters()) < sum(p.numel() for p in wide.parameters()) / 3
    x = torch.randn(2, 3, 32, 48, generator=torch.Generator().manual_seed(2))
    a, b = wide(x), narrow(x)
    for k in a:
        assert torch.allclose(a[k], b[k], atol=1e-5), (k, float((a[k] - b[k]).abs().max()))


@torch.no_grad()
def test_keeps_the_channels_with_the_largest_batchnorm_scale():
    wide = _wide()
    bn = wide.enc[0][1]
    bn.weight.data.copy_(torch.tensor([0.1, -3.0, 0.2, 2.0]))
    narrow, _ = narrow_compact(wide, 2)
    assert torch.equal(narrow.enc[0][0].weight, wide.enc[0][0].weight[[1, 3]])
    assert torch.equal(narrow.enc[0][1].weight, torch.tensor([-3.0, 2.0]))
    second = wide.enc[0][4].weight.detach().abs()  # the block's second conv keeps its own top channels
    out = torch.sort(torch.argsort(second, descending=True)[:2]).values
    assert torch.equal(narrow.enc[0][3].weight, wide.enc[0][3].weight[out][:, [1, 3]])


def test_refuses_a_wider_width_and_other_networks():
    with pytest.raises(InputError, match="between 1 and"):
        narrow_compact(_wide(), 8)
    with pytest.raises(InputError, match="compact"):
        narrow_compact(nn.Conv2d(3, 3, 1), 2)


def test_training_starts_a_narrower_network_from_a_wider_checkpoint(tmp_path):
    wide = _wide()
    _silence_all_but(wide, 2)
    path = save_model(tmp_path / "wide.pt", wide, WIDE, half=False)
    student = build_model(ModelConfig(width=2, levels=2, native_width=64)).eval()
    missing = init_from_checkpoint(student, path)
    assert missing == []
    expected, _ = narrow_compact(wide, 2)
    for k, v in expected.state_dict().items():
        assert torch.equal(student.state_dict()[k], v), k
    # a different network (other levels) is not narrowed: only matching shapes load, the rest stays new
    other = build_model(ModelConfig(width=2, levels=1, native_width=64))
    assert init_from_checkpoint(other, path)
