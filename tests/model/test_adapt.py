"""Scene adaptation (depthfill.model.adapt) on a tiny frame: a tilted plane seen by a random network."""
import numpy as np
import pytest
import torch

from depthfill.errors import InputError
from depthfill.geometry import normals_from_depth
from depthfill.model import ModelConfig, Predictor, build_model
from depthfill.model.adapt import adapt_predictor, raw_depth_targets
from depthfill.types import Intrinsics

K = Intrinsics(fx=60.0, fy=60.0, cx=31.5, cy=23.5)


def _frame(seed=0):
    rng = np.random.default_rng(seed)
    H, W = 48, 64
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    # plane z = 1 + 0.01 u: its normal is tilted ~31 degrees about the y axis
    depth = (1.5 + 0.01 * (u - 32)).astype(np.float32)
    raw = depth.copy()
    raw[10:25, 20:40] = 0  # a hole
    color = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    return color, raw


def _predictor(seed=0):
    torch.manual_seed(seed)
    cfg = ModelConfig(width=4, levels=2, native_width=64)
    return Predictor(build_model(cfg), cfg, precision="fp32")


def test_raw_targets_mask_holes_and_give_the_plane_normal():
    color, raw = _frame()
    t = raw_depth_targets(raw, K, (48, 64))
    assert not t.normal_mask[7:28, 17:43].any()  # within 3 px of the hole: no target
    assert t.normal_mask.sum() > 1500
    expected = normals_from_depth(np.where(raw > 0, raw, 0), K)[t.normal_mask]
    n = t.normals[t.normal_mask]
    assert np.allclose(n, expected, atol=1e-4)
    assert not t.edges.any()  # a plane has no depth jump


def _observed_angle(pred, color, raw):
    t = raw_depth_targets(raw, K, (48, 64))
    n = pred.predict(color)["normals"][t.normal_mask]
    cos = np.clip(np.sum(n * t.normals[t.normal_mask], -1), -1, 1)
    return float(np.degrees(np.arccos(cos)).mean())


def test_adaptation_lowers_the_loss_and_moves_observed_normals_to_the_raw_ones():
    color, raw = _frame()
    pred = _predictor()
    before = {k: v.clone() for k, v in pred.model.state_dict().items()}
    a0 = _observed_angle(pred, color, raw)
    adapted, info = adapt_predictor(pred, color, raw, K, steps=30, lr=3e-3)
    assert len(info.losses) == 30
    assert info.losses[-1] < 0.5 * info.losses[0]
    a1 = _observed_angle(adapted, color, raw)
    assert a1 < 0.5 * a0
    # the input predictor is untouched unless inplace
    for k, v in pred.model.state_dict().items():
        assert torch.equal(v, before[k]), k
    assert _observed_angle(pred, color, raw) == pytest.approx(a0)


def test_inplace_adaptation_changes_the_given_model_and_keeps_batchnorm_statistics():
    color, raw = _frame()
    pred = _predictor()
    bn = {k: v.clone() for k, v in pred.model.state_dict().items() if "running" in k}
    w0 = next(pred.model.parameters()).detach().clone()
    adapted, _ = adapt_predictor(pred, color, raw, K, steps=3, lr=1e-3, inplace=True)
    assert adapted is pred
    assert not torch.equal(next(pred.model.parameters()).detach(), w0)
    for k, v in pred.model.state_dict().items():
        if k in bn:
            assert torch.equal(v, bn[k]), k


def test_zero_steps_and_bad_arguments():
    color, raw = _frame()
    pred = _predictor()
    same, info = adapt_predictor(pred, color, raw, K, steps=0)
    assert info.losses == []
    with pytest.raises(InputError):
        adapt_predictor(pred, color, raw, K, steps=-1)
    with pytest.raises(InputError):
        adapt_predictor(pred, color, raw, K, lr=0.0)
    depth_net = ModelConfig(inputs="depth", width=4, levels=2, native_width=64)
    with pytest.raises(InputError):
        adapt_predictor(Predictor(build_model(depth_net), depth_net), color, raw, K)


def test_complete_with_adapt_uses_adapted_normals_and_keeps_the_predictor():
    from depthfill.pipeline import complete

    color, raw = _frame()
    pred = _predictor()
    before = {k: v.clone() for k, v in pred.model.state_dict().items()}
    plain = complete(color, raw, K, predictor=pred)
    adapted = complete(color, raw, K, predictor=pred, adapt=5)
    assert "adapt" in adapted.timings and "adapt" not in plain.timings
    assert not np.allclose(plain.normals, adapted.normals)
    assert not np.allclose(plain.boundary_probs, adapted.boundary_probs)  # both heads from the adapted copy
    for k, v in pred.model.state_dict().items():
        assert torch.equal(v, before[k]), k
    with pytest.raises(InputError):
        complete(color, raw, K, predictor=pred, adapt=-2)


def _step_scene():
    """Two planes at 1.0 m and 2.0 m side by side: one vertical depth jump (an occluding edge) at u = 32."""
    rng = np.random.default_rng(1)
    raw = np.full((48, 64), 2.0, np.float32)
    raw[:, :32] = 1.0
    color = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    color[:, :32] //= 2  # the near plane is darker: an edge the network can see
    return color, raw


def test_raw_targets_mark_depth_jumps_as_occlusion_edges():
    color, raw = _step_scene()
    t = raw_depth_targets(raw, K, (48, 64))
    assert t.edges[:, 31].all() and t.edges[:, 32].all() and t.edges.sum() == 2 * 48
    assert t.edge_mask[t.edges].all() and not t.normal_mask[:, 29:35].any()


def test_boundary_term_raises_occlusion_probability_on_the_raw_jumps():
    color, raw = _step_scene()
    pred = _predictor(2)
    p0 = pred.predict(color)["boundary_probs"][..., 1]
    adapted, info = adapt_predictor(pred, color, raw, K, steps=60, lr=1e-2, boundary_weight=1.0)
    p1 = adapted.predict(color)["boundary_probs"][..., 1]
    edge = np.zeros(raw.shape, bool)
    edge[:, 31:33] = True
    assert abs(p0[edge].mean() - p0[~edge].mean()) < 0.05  # the random network sees no edge
    assert p1[edge].mean() > 0.5 and p1[~edge].mean() < 0.2
    assert info.losses[-1] < 0.1 * info.losses[0]


def test_raw_normal_disagreement_is_the_median_angle_to_the_raw_normals():
    from depthfill.model.adapt import raw_normal_disagreement

    _, raw = _frame()
    same = raw_depth_targets(raw, K, raw.shape).normals  # the raw depth's own normals (0 where it has none)
    assert raw_normal_disagreement(same, raw, K) == pytest.approx(0.0, abs=0.05)
    a = np.radians(30.0)  # rotated 30 degrees about the y axis
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]], np.float32)
    assert raw_normal_disagreement(same @ R.T, raw, K) == pytest.approx(30.0, abs=0.05)
    assert np.isnan(raw_normal_disagreement(same, np.zeros_like(raw), K))


def test_complete_adapts_only_where_the_network_disagrees_with_the_raw_depth():
    from depthfill import complete

    color, raw = _frame()
    pred = _predictor()
    plain = complete(color, raw, K, predictor=pred, threads=1)
    kept = complete(color, raw, K, predictor=pred, threads=1, adapt=3, adapt_threshold=179.0)
    assert "adapt" not in kept.timings  # it agrees within 179 degrees: not adapted, the unadapted answer
    np.testing.assert_array_equal(kept.depth, plain.depth)
    adapted = complete(color, raw, K, predictor=pred, threads=1, adapt=3, adapt_threshold=0.0)
    assert "adapt" in adapted.timings and not np.array_equal(adapted.normals, plain.normals)
    with pytest.raises(InputError, match="adapt_threshold"):
        complete(color, raw, K, predictor=pred, adapt=3, adapt_threshold=-1.0)


def test_the_cli_default_threshold_is_the_library_default():
    from depthfill.cli import build_parser
    from depthfill.pipeline import ADAPT_THRESHOLD_DEG

    args = build_parser().parse_args(["complete", "--color", "c", "--depth", "d", "-o", "o"])
    assert args.adapt_threshold == ADAPT_THRESHOLD_DEG
    assert args.adapt == 0  # off unless asked


def test_the_cli_default_steps_are_the_library_default():
    from depthfill.cli import build_parser
    from depthfill.pipeline import DEFAULT_ADAPT_STEPS

    args = build_parser().parse_args(["complete", "--color", "c", "--depth", "d", "-o", "o", "--adapt"])
    assert args.adapt == DEFAULT_ADAPT_STEPS


def test_decoder_only_adaptation_keeps_the_encoder_and_still_fits():
    color, raw = _frame()
    pred = _predictor()
    x = torch.rand(1, 3, 48, 64, generator=torch.Generator().manual_seed(1)) - 0.5
    with torch.no_grad():  # the split is the network: decode(encode(x)) == forward(x)
        whole, split = pred.model(x), pred.model.decode(pred.model.encode(x))
    for k in whole:
        torch.testing.assert_close(whole[k], split[k], rtol=0, atol=0)
    a0 = _observed_angle(pred, color, raw)
    adapted, info = adapt_predictor(pred, color, raw, K, steps=30, lr=3e-3, layers="decoder")
    assert info.losses[-1] < 0.5 * info.losses[0]
    assert _observed_angle(adapted, color, raw) < 0.5 * a0
    old, new = pred.model.state_dict(), adapted.model.state_dict()
    assert all(torch.equal(old[k], new[k]) for k in old if k.startswith("enc."))
    assert any(not torch.equal(old[k], new[k]) for k in old if k.startswith("dec."))
    with pytest.raises(InputError, match="layers must be"):
        adapt_predictor(pred, color, raw, K, steps=1, layers="encoder")
    cfg = ModelConfig(arch="paper", native_width=64)
    paper = Predictor(build_model(cfg), cfg, precision="fp32")
    with pytest.raises(InputError, match="encode/decode split"):
        adapt_predictor(paper, color, raw, K, steps=1, layers="decoder")


def test_adaptation_at_a_narrower_width_fits_the_native_prediction():
    from depthfill.model.adapt import adapt_to_sequence

    color, raw = _frame()
    pred = _predictor()  # native width 64, sizes in multiples of 4
    a0 = _observed_angle(pred, color, raw)
    full, info_full = adapt_predictor(pred, color, raw, K, steps=30, lr=3e-3)
    narrow, info = adapt_predictor(pred, color, raw, K, steps=30, lr=3e-3, width=32)
    assert info.pixels < 0.3 * info_full.pixels  # its steps saw 32x24 images, a quarter of the pixels
    assert info.losses[-1] < 0.5 * info.losses[0]
    assert _observed_angle(narrow, color, raw) < 0.5 * a0  # judged at the native width the network predicts at
    assert narrow.predict(color)["normals"].shape == (48, 64, 3)
    with pytest.raises(InputError, match="multiple of 4"):
        adapt_predictor(pred, color, raw, K, steps=1, width=30)
    seq, sinfo = adapt_to_sequence(pred, [(color, raw, K)] * 2, steps=3, batch_size=2, width=32)
    assert sinfo.pixels < 0.3 * 2 * info_full.pixels and len(sinfo.losses) == 3


def test_complete_adapts_at_the_adaptation_width(monkeypatch):
    import depthfill.model.adapt as adapt_module
    from depthfill.core import ADAPT_WIDTH_FRACTION, adapt_width
    from depthfill.pipeline import complete

    assert adapt_width(ModelConfig()) == 224  # 0.7 of the bundled networks' 320 px
    assert adapt_width(ModelConfig(width=4, levels=2, native_width=64)) == 44 and ADAPT_WIDTH_FRACTION == 0.7
    assert adapt_width(ModelConfig(width=4, levels=2, native_width=64), 0.01) == 4  # never below one multiple
    seen = []
    real = adapt_module.adapt_predictor
    monkeypatch.setattr(adapt_module, "adapt_predictor", lambda *a, **kw: seen.append(kw["width"]) or real(*a, **kw))
    color, raw = _frame()
    complete(color, raw, K, predictor=_predictor(), adapt=2, adapt_threshold=0)
    assert seen == [44]
