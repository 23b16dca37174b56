"""Checkpoint round trips: identical outputs; fp16 files are small."""
import numpy as np
import pytest
import torch

from depthfill.errors import InputError
from depthfill.model import ModelConfig, build_model, load_model, save_model


def _model(cfg):
    torch.manual_seed(0)
    m = build_model(cfg)
    m.train()
    with torch.no_grad():  # give BatchNorm non-trivial running statistics
        m(torch.randn(2, cfg.in_channels, 32, 32))
    return m.eval()


def _out(m, cfg):
    x = torch.randn(1, cfg.in_channels, 32, 48, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        return m(x)


def test_fp32_round_trip_identical(tmp_path):
    cfg = ModelConfig(outputs=("normals", "boundaries", "depth"))
    m = _model(cfg)
    p = save_model(tmp_path / "m.pt", m, cfg, meta={"step": 3}, half=False)
    m2, cfg2, meta = load_model(p)
    assert cfg2 == cfg and meta == {"step": 3}
    a, b = _out(m, cfg), _out(m2, cfg)
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_fp16_round_trip_identical_and_small(tmp_path):
    cfg = ModelConfig()
    m = _model(cfg)
    p1 = save_model(tmp_path / "a.pt", m, cfg)
    m1, _, _ = load_model(p1)
    p2 = save_model(tmp_path / "b.pt", m1, cfg)
    m2, _, _ = load_model(p2)
    a, b, ref = _out(m1, cfg), _out(m2, cfg), _out(m, cfg)
    for k in a:
        assert torch.equal(a[k], b[k]), k
    # fp16 rounding of the weights moves the normals by well under a degree
    cos = (a["normals"] * ref["normals"]).sum(1).clamp(-1, 1)
    assert torch.rad2deg(torch.arccos(cos)).max() < 1.0
    assert p1.stat().st_size < 5e6


def test_bad_checkpoint_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_model(tmp_path / "none.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="cannot be read"):
        load_model(bad)
    torch.save({"x": np.float64(1.0).item()}, tmp_path / "other.pt")
    with pytest.raises(InputError, match="not a depthfill checkpoint"):
        load_model(tmp_path / "other.pt")
