"""The inference copy (BatchNorm folded, fused convolution + ReLU) computes what the network computes."""
import numpy as np
import pytest
import torch

from depthfill.model import ModelConfig, Predictor, build_model
from depthfill.model.inference import ConvReLU, fused_conv_relu_available, inference_copy
from tests.conftest import needs_bf16


def _trained_like(arch: str, seed: int = 0) -> torch.nn.Module:
    """A network whose BatchNorm layers have non-trivial running statistics and affine parameters."""
    torch.manual_seed(seed)
    cfg = ModelConfig(arch=arch, width=4, levels=2, native_width=32) if arch == "compact" else ModelConfig(arch=arch)
    model = build_model(cfg)
    g = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.copy_(torch.randn(m.num_features, generator=g) * 0.1)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.bias.data.copy_(torch.randn(m.num_features, generator=g) * 0.1)
    return model.eval()


def test_folded_copy_matches_the_network_in_fp32():
    model = _trained_like("compact")
    x = torch.rand(2, 3, 16, 32, generator=torch.Generator().manual_seed(1)) - 0.5
    fused = inference_copy(model, bf16=False)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fused.modules())
    assert any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())  # the input is untouched
    with torch.no_grad():
        ref, out = model(x), fused(x)
    for name in ref:
        torch.testing.assert_close(out[name], ref[name], rtol=1e-4, atol=1e-4)


@pytest.mark.skipif(not fused_conv_relu_available(), reason="torch has no oneDNN fused convolution + ReLU here")
def test_fused_conv_relu_is_conv_then_relu():
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(5, 7, 3, padding=1)
    x = torch.randn(1, 5, 9, 11)
    with torch.no_grad():
        torch.testing.assert_close(ConvReLU(conv)(x), torch.relu(conv(x)), rtol=1e-5, atol=1e-5)
    fused = inference_copy(_trained_like("compact"))
    assert any(isinstance(m, ConvReLU) for m in fused.modules())


def test_predictor_uses_the_copy_and_rebuilds_it_after_in_place_changes():
    model = _trained_like("compact")
    cfg = model.config
    p = Predictor(model, cfg, precision="fp32")
    color = np.random.default_rng(0).integers(0, 256, (16, 32, 3), dtype=np.uint8)
    first = p.predict(color)["normals"]
    assert p.inference_model() is p.inference_model()  # cached while the weights stay
    with torch.no_grad():
        for prm in p.model.parameters():
            prm.add_(0.05)
    second = p.predict(color)["normals"]
    assert np.abs(second - first).max() > 1e-3  # the edit reached prediction
    with torch.no_grad():
        ref = p.model(torch.from_numpy(np.moveaxis(color.astype(np.float32) / 255 - 0.5, 2, 0))[None])
    np.testing.assert_allclose(second, ref["normals"][0].permute(1, 2, 0).numpy(), atol=1e-4)


@needs_bf16
def test_bf16_prediction_stays_close_to_fp32():
    model = _trained_like("compact")
    color = np.random.default_rng(2).integers(0, 256, (16, 32, 3), dtype=np.uint8)
    fp32 = Predictor(model, model.config, precision="fp32").predict(color)
    bf16 = Predictor(model, model.config, precision="bf16").predict(color)
    cos = np.clip(np.sum(fp32["normals"] * bf16["normals"], -1), -1, 1)
    assert np.median(np.degrees(np.arccos(cos))) < 2.0
    np.testing.assert_allclose(bf16["boundary_probs"].sum(-1), 1, atol=1e-3)


@pytest.mark.parametrize("precision", ["fp32", pytest.param("bf16", marks=needs_bf16)])
def test_paper_network_folds_too(precision):
    model = _trained_like("paper")
    x = torch.rand(1, 3, 32, 32, generator=torch.Generator().manual_seed(3)) - 0.5
    p = Predictor(model, model.config, precision=precision)
    with torch.no_grad():
        ref = model(x)
    out = p.forward(x)
    cos = (out["normals"] * ref["normals"]).sum(1).clamp(-1, 1)
    assert float(torch.rad2deg(torch.acos(cos)).median()) < (0.01 if precision == "fp32" else 2.0)
