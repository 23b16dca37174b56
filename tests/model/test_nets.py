"""Shapes and value ranges of the networks' heads, input/output variants, the Predictor's resizing."""
import numpy as np
import pytest
import torch

from depthfill.errors import InputError
from depthfill.model import DEFAULT_CHECKPOINT, ModelConfig, Predictor, build_model, count_parameters
from tests.conftest import needs_bf16


def _run(cfg, h=32, w=48, seed=0):
    torch.manual_seed(seed)
    m = build_model(cfg).eval()
    with torch.no_grad():
        return m, m(torch.randn(2, cfg.in_channels, h, w))


@pytest.mark.parametrize("arch", ["compact", "paper"])
def test_heads_shapes_and_ranges(arch):
    cfg = ModelConfig(arch=arch, outputs=("normals", "boundaries", "depth", "derivatives"))
    _, out = _run(cfg)
    assert out["normals"].shape == (2, 3, 32, 48)
    assert out["boundaries"].shape == (2, 3, 32, 48)
    assert out["depth"].shape == (2, 1, 32, 48)
    assert out["derivatives"].shape == (2, 8, 32, 48)
    norms = out["normals"].norm(dim=1)
    torch.testing.assert_close(norms, torch.ones_like(norms), atol=1e-5, rtol=0)
    probs = torch.softmax(out["boundaries"], 1)
    torch.testing.assert_close(probs.sum(1), torch.ones(2, 32, 48), atol=1e-5, rtol=0)
    assert all(v.dtype == torch.float32 for v in out.values())


@pytest.mark.parametrize("inputs,channels", [("color", 3), ("depth", 2), ("both", 5)])
def test_input_variants(inputs, channels):
    cfg = ModelConfig(inputs=inputs)
    assert cfg.in_channels == channels
    _, out = _run(cfg, 16, 16)
    assert out["normals"].shape == (2, 3, 16, 16)


def test_compact_is_small_and_paper_is_vgg():
    assert 1.5e6 < count_parameters(build_model(ModelConfig())) < 2.5e6
    assert 25e6 < count_parameters(build_model(ModelConfig(arch="paper"))) < 30e6


def test_bad_configs_and_inputs_raise():
    with pytest.raises(InputError, match="arch"):
        ModelConfig(arch="resnet")
    with pytest.raises(InputError, match="outputs"):
        ModelConfig(outputs=("normals", "normals"))
    m = build_model(ModelConfig()).eval()
    with pytest.raises(ValueError, match="multiples of 16"):
        m(torch.zeros(1, 3, 20, 32))
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        m(torch.zeros(1, 5, 32, 32))


@pytest.mark.parametrize("precision", ["fp32", pytest.param("bf16", marks=needs_bf16)])
def test_predictor_resizes_back_to_input(precision):
    torch.manual_seed(0)
    cfg = ModelConfig(native_width=64)
    pred = Predictor(build_model(cfg), cfg, precision=precision)
    color = np.random.default_rng(0).integers(0, 256, (50, 70, 3), dtype=np.uint8)
    out = pred.predict(color)
    assert out["normals"].shape == (50, 70, 3) and out["normals"].dtype == np.float32
    assert out["boundary_probs"].shape == (50, 70, 3)
    np.testing.assert_allclose(np.linalg.norm(out["normals"], axis=2), 1.0, atol=1e-5)
    np.testing.assert_allclose(out["boundary_probs"].sum(2), 1.0, atol=1e-5)
    assert out["boundary_probs"].min() >= 0


def test_predictor_checks_inputs():
    cfg = ModelConfig(native_width=32)
    pred = Predictor(build_model(cfg), cfg, precision="fp32")
    with pytest.raises(InputError, match="uint8"):
        pred.predict(np.zeros((32, 32, 3), np.float32))
    both = ModelConfig(inputs="both", native_width=32)
    with pytest.raises(InputError, match="needs depth input"):
        Predictor(build_model(both), both).predict(np.zeros((32, 32, 3), np.uint8))


def test_default_checkpoint_loads_or_says_why():
    if DEFAULT_CHECKPOINT.is_file():
        pred = Predictor.load()
        out = pred.predict(np.full((240, 320, 3), 128, np.uint8))
        assert out["normals"].shape == (240, 320, 3)
        assert pred.config.arch == "compact"
    else:
        with pytest.raises(InputError, match="not installed"):
            Predictor.load()
