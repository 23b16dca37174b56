"""Unusual inputs a user hits through the Python API: each gives a one-line InputError naming what to change (or
the right result), found by a bad-input audit (tall images, 1-pixel rows, an anchor beyond max_range, batches of
mixed sizes, malformed cues, a diverging adaptation, options the method ignores, masked arrays, ...)."""
from __future__ import annotations

import numpy as np
import pytest

import depthfill
from depthfill.errors import InputError
from depthfill.types import Cues, Intrinsics

K = (50.0, 50.0, 31.5, 23.5)


def _frame(H=48, W=64, seed=0):
    rng = np.random.default_rng(seed)
    color = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    yy, xx = np.mgrid[0:H, 0:W]
    depth = (1.5 + 0.01 * xx + 0.005 * yy).astype(np.float32)
    depth[H // 4:H // 2, W // 4:W // 2] = 0
    return color, depth


class _Counting:
    """A stand-in predictor: flat normals, no boundaries; counts its calls and the sizes it was asked for."""

    def __init__(self):
        self.calls = []

    def predict(self, color, depth=None):
        H, W = color.shape[:2]
        self.calls.append((H, W))
        n = np.zeros((H, W, 3), np.float32)
        n[..., 2] = -1
        probs = np.zeros((H, W, 3), np.float32)
        probs[..., 0] = 1
        return {"normals": n, "boundary_probs": probs}


def test_a_tall_narrow_image_runs_the_network_on_a_bounded_area():
    """A 1000 x 8 image ran the network at 320 x 40000 (3 GB for 8,000 pixels)."""
    from depthfill.model.config import ModelConfig
    from depthfill.model.encoding import MAX_AREA_FACTOR, native_size

    cfg = ModelConfig(native_width=320)
    for H, W in ((1000, 8), (600, 4), (5000, 40), (640, 320)):
        h, w = native_size(H, W, cfg)
        assert h * w <= MAX_AREA_FACTOR * 320 ** 2 and h % 16 == 0 and w % 16 == 0
    assert native_size(240, 320, cfg) == (240, 320) and native_size(480, 640, cfg) == (240, 320)
    assert native_size(640, 480, cfg) == (432, 320) and native_size(640, 320, cfg) == (640, 320)  # portrait kept


def test_one_pixel_rows_are_refused_before_the_network_runs():
    pred = _Counting()
    with pytest.raises(InputError, match="at least 2x2 pixels, got 300x1"):
        depthfill.complete(np.zeros((1, 300, 3), np.uint8), np.ones((1, 300), np.float32), K, predictor=pred,
                           threads=1)
    assert pred.calls == []
    with pytest.raises(InputError, match="at least 2x2"):  # every baseline too (bilateral gave 0.75 for 1.5 m)
        depthfill.complete(np.zeros((1, 1, 3), np.uint8), np.full((1, 1), 1.5, np.float32), K, method="bilateral")


def test_an_anchor_beyond_max_range_is_refused():
    color, depth = _frame()
    with pytest.raises(InputError, match="anchor_depth .3 m. lies beyond max_range .1 m."):
        depthfill.complete(color, np.zeros_like(depth), K, anchor_depth=3.0, max_range=1.0, predictor=_Counting())
    with pytest.raises(InputError, match="drops every observed pixel"):  # with an anchor it was a flat 0.5 m map
        depthfill.complete(color, depth, K, anchor_depth=0.4, max_range=0.5, predictor=_Counting())


def test_a_list_of_frames_of_two_sizes_names_the_frame():
    (c0, d0), (c1, d1) = _frame(), _frame(45, 60)
    with pytest.raises(InputError, match=r"frame 1 of the batch has shape \(45, 60, 3\), frame 0 \(48, 64, 3\)"):
        depthfill.complete([c0, c1], [d0, d1], K, predictor=_Counting())
    with pytest.raises(InputError, match="frame 1 of the batch"):
        depthfill.Completer(K, predictor=_Counting()).complete_batch([c0, c1], [d0, d1])


def test_malformed_cues_are_named():
    color, depth = _frame()
    n = _Counting().predict(color)
    with pytest.raises(InputError, match=r"cues.boundary_probs must be \(H, W, 3\)"):
        depthfill.complete(color, depth, K, cues=Cues(normals=n["normals"], boundary_probs=n["boundary_probs"][1:]))
    with pytest.raises(InputError, match="cues must be a depthfill.types.Cues"):
        depthfill.complete(color, depth, K, cues=dict(n))


def test_a_network_predicting_nan_is_named_not_taken_for_bad_boundary_input():
    class NaNs(_Counting):
        def predict(self, color, depth=None):
            out = super().predict(color)
            out["normals"][:4] = np.nan
            return out

    color, depth = _frame()
    with pytest.raises(InputError, match="the network predicted non-finite normals at 256 pixels"):
        depthfill.complete(color, depth, K, predictor=NaNs(), threads=1)


def test_options_the_method_ignores_are_refused():
    """method='smooth' with smoothness_weight=10 returned the default fill bit for bit."""
    color, depth = _frame()
    with pytest.raises(InputError, match=r"smoothness_weight: an option of method 'ours'.*method_options"):
        depthfill.complete(color, depth, K, method="smooth", smoothness_weight=10)
    with pytest.raises(InputError, match="adapt"):
        depthfill.complete(color, depth, K, method="pde", adapt=True)
    with pytest.raises(InputError, match=r"method_options \['smoothnes_weight'\]: method 'smooth' takes"):
        depthfill.Completer(K, method="smooth", method_options={"smoothnes_weight": 0.1})  # at construction
    with pytest.raises(InputError, match="method 'ours' takes none"):
        depthfill.complete(color, depth, K, method_options={"alpha": 5}, predictor=_Counting())
    with pytest.raises(InputError, match="method 'fcn' predicts the depth directly"):
        depthfill.complete(color, depth, K, method="fcn", hole_tangent_scale=1.0)
    bumpy = np.where(depth > 0, depth + 0.05 * np.sin(np.arange(depth.shape[1]) / 3.0), 0).astype(np.float32)
    a = depthfill.complete(color, bumpy, K, method="smooth", method_options={"data_weight": 1e-3}).depth
    b = depthfill.complete(color, bumpy, K, method="smooth").depth
    assert np.abs(a - b).max() > 1e-3  # where the option goes, it acts


def test_threads_out_of_range():
    from depthfill._threads import MAX_THREADS_PER_CORE, resolve_threads

    for bad in (float("inf"), True, 2.5, -1):
        with pytest.raises(InputError, match="threads must be a positive integer"):
            resolve_threads(bad)
    import os

    with pytest.raises(InputError, match="more threads than cores"):
        resolve_threads(MAX_THREADS_PER_CORE * (os.cpu_count() or 1) + 1)
    assert resolve_threads(3) == 3


def test_a_masked_array_marks_its_masked_pixels_missing():
    color, depth = _frame()
    masked = np.ma.masked_greater(depth, 2.0)
    r = depthfill.complete(color, masked, K, method="smooth")
    plain = depthfill.complete(color, np.where(depth > 2.0, 0, depth).astype(np.float32), K, method="smooth")
    np.testing.assert_array_equal(r.depth, plain.depth)


def test_a_float_color_error_says_how_to_convert():
    color, depth = _frame()
    with pytest.raises(InputError, match=r"floats in \[0, 1\]\? give \(np.clip"):
        depthfill.complete(color / 255.0, depth, K, predictor=_Counting())
    with pytest.raises(InputError, match=r"floats in \[0, 1\]"):
        depthfill.complete(color / 255.0, depth, K, method="tgv")


def test_stream_and_sequence_adaptation_arguments_are_checked():
    color, depth = _frame()
    c = depthfill.Completer(K, predictor=_Counting(), threads=1)
    for bad in (1.5, "2", 0, True):
        with pytest.raises(InputError, match="workers must be a whole number >= 1"):
            list(c.stream([(color, depth)], workers=bad))
    with pytest.raises(InputError, match="frame 0 of the stream is not a .color, depth. pair"):
        list(c.stream([color, depth]))
    with pytest.raises(InputError, match="steps must be a whole number"):
        c.adapt_to_sequence([(color, depth)], steps=1.5)
    with pytest.raises(InputError, match="max_frames must be a whole number"):
        c.adapt_to_sequence([(color, depth)], max_frames="3")
    with pytest.raises(InputError, match="to name a network give model='compact'"):
        depthfill.Completer(K, predictor="compact")


def test_write_outputs_checks_its_arguments(tmp_path):
    color, depth = _frame()
    r = depthfill.complete(color, depth, K, method="smooth")
    out = {"depth": tmp_path / "d.png"}
    cases = [(dict(color=color / 255.0, raw=depth), r"color must be uint8 RGB .0-255., got dtype float64"),
             (dict(color=color[..., 0], raw=depth), r"color must be the frame's \(H, W, 3\)"),
             (dict(color=color, raw=None), "raw must be the frame's"),
             (dict(color=color[:10], raw=depth), "another aspect ratio"),
             (dict(color=color, raw=depth, depth_scale=0), "depth_scale")]
    for kw, msg in cases:
        with pytest.raises(InputError, match=msg):
            depthfill.write_outputs(r, out, **kw)
        assert not out["depth"].exists()
    with pytest.raises(InputError, match="one frame's depthfill.Completion"):
        depthfill.write_outputs(r.depth, out, color=color, raw=depth)


def test_boolean_intrinsics_and_lazy_subpackages():
    with pytest.raises(InputError, match="booleans are not numbers"):
        depthfill.as_intrinsics((True, True, True, True))
    assert depthfill.as_intrinsics((1, 2, 3, 4)) == Intrinsics(1.0, 2.0, 3.0, 4.0)
    assert "smooth" in depthfill.baselines.BASELINES  # after `import depthfill` alone
    with pytest.raises(AttributeError):
        depthfill.no_such_thing  # noqa: B018


def test_a_depth_of_no_numbers_is_refused_before_a_batch_network_runs():
    torch = pytest.importorskip("torch")

    class Never(_Counting):
        def predict_batch(self, colors, depths):
            raise AssertionError("the network ran on a depth that is refused afterwards")

    c = depthfill.Completer(K, predictor=Never(), threads=1)
    for dtype in (torch.bool, torch.complex64):
        with pytest.raises(InputError, match="must hold numbers"):
            c.complete_batch(torch.rand(2, 3, 48, 64), torch.ones(2, 48, 64, dtype=dtype))


def test_solve_depth_flags_must_be_booleans():
    with pytest.raises(InputError, match="scale_tangent_by_fx must be True or False"):
        depthfill.solve_depth(np.ones((4, 5), np.float32), None, None, K, scale_tangent_by_fx="no")
