"""The "color+rawnormals" network variant: its input encoding, its start from a color-only checkpoint, its
training-time flips and its place in complete()."""
import numpy as np
import pytest
import torch

from depthfill.errors import InputError
from depthfill.model import ModelConfig, Predictor, build_model
from depthfill.model.checkpoint import save_model
from depthfill.model.encoding import encode_input, raw_normal_input
from depthfill.train.data import augment, prepare_frame
from depthfill.train.loop import init_from_checkpoint
from depthfill.types import Intrinsics

K = Intrinsics(fx=60.0, fy=60.0, cx=31.5, cy=23.5, width=64, height=48)


def _frame(seed=0):
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:48, 0:64].astype(np.float32)
    raw = (1.5 + 0.01 * (u - 32)).astype(np.float32)  # a plane tilted about the y axis
    raw[10:25, 20:40] = 0
    return rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), raw


def _predictor(inputs, seed=0):
    torch.manual_seed(seed)
    cfg = ModelConfig(inputs=inputs, width=4, levels=2, native_width=64)
    return Predictor(build_model(cfg), cfg, precision="fp32")


def test_raw_normal_input_is_the_planes_normal_and_zero_in_the_hole():
    color, raw = _frame()
    n = raw_normal_input(raw, K, (48, 64))
    assert n.shape == (48, 64, 3) and n.dtype == np.float32
    assert not np.abs(n[11:24, 21:39]).sum()  # missing pixels (and 1 px around them) carry no normal
    valid = np.abs(n).sum(-1) > 0
    assert valid.sum() > 2000
    # the plane's normal: z = 1.5 + 0.01 (u - 32) with u = fx X / z + cx  ->  tilted about y, facing the camera
    med = np.median(n[valid], axis=0)
    assert med[2] < -0.5 and med[0] > 0.3 and abs(med[1]) < 0.02


def test_encode_input_color_rawnormals_has_7_channels_and_a_mask():
    color, raw = _frame()
    n = raw_normal_input(raw, K, (48, 64))
    x = encode_input(color, inputs="color+rawnormals", raw_normals=n)
    assert x.shape == (7, 48, 64)
    np.testing.assert_allclose(x[:3], encode_input(color)[:3])
    np.testing.assert_array_equal(x[3:6], np.moveaxis(n, 2, 0))
    np.testing.assert_array_equal(x[6], (np.abs(n).sum(-1) > 0).astype(np.float32))
    with pytest.raises(InputError, match="raw_normals"):
        encode_input(color, inputs="color+rawnormals")
    with pytest.raises(InputError, match="raw_normals must be"):
        encode_input(color, inputs="color+rawnormals", raw_normals=n[:10])


def test_predictor_needs_depth_and_intrinsics_for_the_variant():
    color, raw = _frame()
    p = _predictor("color+rawnormals")
    with pytest.raises(InputError, match="needs depth"):
        p.predict(color)
    with pytest.raises(InputError, match="intrinsics"):
        p.predict(color, raw)
    out = p.predict(color, raw, intrinsics=K)
    assert out["normals"].shape == (48, 64, 3)
    batch = p.predict_batch(np.stack([color, color]), np.stack([raw, raw]), intrinsics=K)
    np.testing.assert_allclose(batch[1]["normals"], out["normals"], atol=1e-5)


def test_init_from_a_color_checkpoint_starts_as_that_network(tmp_path):
    color, raw = _frame()
    base = _predictor("color", seed=3)
    path = tmp_path / "color.pt"
    save_model(path, base.model, base.config, half=False)
    ext = _predictor("color+rawnormals", seed=4)
    left = init_from_checkpoint(ext.model, path)
    assert left == []  # the first convolution is extended, not left as initialised
    first = next(m for m in ext.model.modules() if isinstance(m, torch.nn.Conv2d))
    assert first.weight.shape[1] == 7 and not first.weight[:, 3:].abs().sum()
    a = base.predict(color)
    b = ext.predict(color, raw, intrinsics=K)
    np.testing.assert_allclose(b["normals"], a["normals"], atol=1e-5)
    np.testing.assert_allclose(b["boundary_probs"], a["boundary_probs"], atol=1e-5)


def test_training_frames_carry_raw_normals_and_flips_negate_their_x():
    color, raw = _frame()
    f = {"color": color, "raw_depth": raw, "depth": np.where(raw > 0, raw, 1.5).astype(np.float32),
         "normals": np.zeros((48, 64, 3), np.float32), "boundaries": np.zeros((48, 64), np.uint8), "intrinsics": K}
    p = prepare_frame(f, raw_normals=True)
    np.testing.assert_allclose(p["raw_normals"], raw_normal_input(raw, K, (48, 64)), atol=1e-3)  # float16 kept
    assert "raw_normals" not in prepare_frame(f)
    for seed in range(20):  # find a seed whose draw flips
        out = augment(p, np.random.default_rng(seed), color_jitter=0.0)
        if not np.array_equal(out["color"], p["color"]):
            break
    else:
        pytest.fail("no flip in 20 draws")
    np.testing.assert_array_equal(out["raw_normals"][..., 0], -p["raw_normals"][:, ::-1, 0])
    np.testing.assert_array_equal(out["raw_normals"][..., 1:], p["raw_normals"][:, ::-1, 1:])


def test_complete_runs_the_variant_with_the_frames_intrinsics():
    from depthfill import complete

    color, raw = _frame()
    res = complete(color, raw, K, predictor=_predictor("color+rawnormals"))
    assert res.depth.shape == (48, 64) and np.all(res.depth > 0)
    np.testing.assert_allclose(res.depth[raw > 0], raw[raw > 0], atol=2e-3)
