"""Bad input to the Python API: refused with an InputError naming the argument, or, where it is used as given
but is likely a mistake, an InputWarning naming the fix; never a crash deep inside numpy or a silent wrong depth."""
import json
import warnings

import numpy as np
import pytest

import depthfill
from depthfill import Completer, InputError, Intrinsics
from depthfill.errors import InputWarning
from depthfill.pipeline import complete


class AnyNetwork:
    """A stand-in network at any frame size: fronto-parallel normals (or random camera-facing ones with
    ``seed``), no boundaries."""

    def __init__(self, seed=None):
        self.seed = seed

    def predict(self, color, depth=None):
        H, W = color.shape[:2]
        n = np.zeros((H, W, 3), np.float32)
        n[..., 2] = -1
        if self.seed is not None:
            n = np.random.default_rng(self.seed).normal(size=(H, W, 3)).astype(np.float32)
            n[..., 2] = -np.abs(n[..., 2]) - 0.5
            n /= np.linalg.norm(n, axis=-1, keepdims=True)
        probs = np.zeros((H, W, 3), np.float32)
        probs[..., 0] = 1
        return {"normals": n, "boundary_probs": probs}


def _no_warning(fn):
    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)
        return fn()


def _tensors(color, raw):
    torch = pytest.importorskip("torch")
    return torch, torch.from_numpy(color).permute(2, 0, 1).float()[None] / 255.0, torch.from_numpy(raw)[None, None]


def test_a_float_color_tensor_must_lie_in_0_1_and_be_finite(room):
    color, raw, K, net = room
    torch, tc, td = _tensors(color, raw)
    with pytest.raises(InputError, match=r"\[0, 1\].*divide the tensor by 255"):
        complete(tc * 255, td, K, predictor=net)  # 0-255 floats: would be clipped to a white image
    with pytest.raises(InputError, match=r"\[0, 1\]"):
        complete(tc - 2, td, K, predictor=net)
    bad = tc.clone()
    bad[0, 0, 3, 4] = float("nan")
    with pytest.raises(InputError, match="non-finite"):
        complete(bad, td, K, predictor=net)
    ref = complete(tc, td, K, predictor=net).depth
    # half-precision colors: bfloat16 is read (numpy has no such dtype), and the depth stays float32
    for dtype in (torch.bfloat16, torch.float16):
        out = complete(tc.to(dtype), td, K, predictor=net).depth
        assert out.dtype == torch.float32
        np.testing.assert_array_equal(out.numpy(), ref.numpy())  # the same uint8 color after rounding


def test_uint16_65535_is_missing_and_8bit_depth_is_refused(room):
    color, raw, K, net = room
    mm = np.rint(raw * 1000).astype(np.uint16)
    marked = np.where(mm == 0, np.uint16(65535), mm)  # Kinect / 7-Scenes "no depth", as read_frame takes it
    a = complete(color, mm, K, predictor=net, depth_scale=1000).depth
    np.testing.assert_array_equal(complete(color, marked, K, predictor=net, depth_scale=1000).depth, a)
    with pytest.raises(InputError, match="8-bit"):
        complete(color, (raw * 10).astype(np.uint8), K, predictor=net, depth_scale=10)
    with pytest.raises(InputError, match="depth_scale"):
        complete(color, mm, K, predictor=net, depth_scale="1000")


def test_a_camera_matrix_is_checked_and_intrinsics_hold_python_numbers(room):
    color, raw, K, net = room
    M = depthfill.as_intrinsics(K).K
    with pytest.raises(InputError, match="transposed"):
        complete(color, raw, M.T, predictor=net)
    with pytest.raises(InputError, match=r"\[0, 0, 1\]"):
        complete(color, raw, M * 2, predictor=net)
    skewed = M.copy()
    skewed[0, 1] = 5
    with pytest.raises(InputError, match="skew"):
        complete(color, raw, skewed, predictor=net)
    K32 = Intrinsics(*(np.float32(v) for v in (K.fx, K.fy, K.cx, K.cy)), np.int64(64), np.int64(48))
    assert all(type(getattr(K32, f)) is float for f in ("fx", "fy", "cx", "cy")) and type(K32.width) is int
    json.dumps(complete(color, raw, K32, predictor=net).record())  # numpy scalars would not serialise
    with pytest.raises(InputError, match="width"):
        Intrinsics(50.0, 50.0, 32.0, 24.0, 64.7, 48)
    with pytest.raises(InputError, match="fx"):
        Intrinsics(True, 50.0, 32.0, 24.0)


def test_intrinsics_of_a_2x_image_and_millimetres_as_metres_warn(room):
    color, raw, K, net = room
    _no_warning(lambda: complete(color, raw, (K.fx, K.fy, K.cx, K.cy), predictor=net))
    double = (2 * K.fx, 2 * K.fy, 63.5, 47.5)  # a centred 128x96 camera given for 64x48 frames
    with pytest.warns(InputWarning, match="2x larger image") as record:
        complete(color, raw, double, predictor=net)
    assert record[0].filename == __file__  # attributed to the caller's line, not depthfill's
    half = (K.fx / 2, K.fy / 2, 15.5, 11.5)  # a centred 32x24 camera given for 64x48 frames
    with pytest.warns(InputWarning, match="2x smaller image"):
        complete(color, raw, half, predictor=net)
    with pytest.warns(InputWarning, match="millimetres given as metres"):
        complete(color, raw * 1000, K, predictor=net)


def test_options_are_checked_when_the_completer_is_built(room):
    color, raw, K, net = room
    bad = [(dict(method="nope"), "method"), (dict(max_range=-1), "max_range"),
           (dict(hole_tangent_scale=5), "hole_tangent_scale"), (dict(adapt="yes"), "adapt"),
           (dict(adapt=2.7), "adapt"), (dict(smoothness_weight=0), "smoothness_weight"),
           (dict(output_size=(320.5, 240)), "output_size"), (dict(preserve_observed="no"), "preserve_observed")]
    for options, name in bad:
        with pytest.raises(InputError, match=name):
            Completer(K, predictor=net, **options)
        with pytest.raises(InputError, match=name):
            complete(color, raw, K, predictor=net, **options)
    for size in ((64.5, 48), "64x48", (0, 48)):
        with pytest.raises(InputError, match="size"):
            Completer(K, size, predictor=net)
    with pytest.raises(InputError, match="depth_scale"):
        Completer(K, predictor=net, depth_scale="5000")
    a = complete(color, raw, K, predictor=net, output_size=np.array([32, 24])).depth
    np.testing.assert_array_equal(a, complete(color, raw, K, predictor=net, output_size=(32, 24)).depth)
    np.testing.assert_array_equal(Completer(K, predictor=net, depth_trunc=3.0)(color, raw).depth,
                                  complete(color, raw, K, predictor=net, max_range=3.0).depth)


def test_a_rejected_frame_or_warm_up_does_not_fix_the_completers_size(room):
    color, raw, K, net = room
    c = Completer((K.fx, K.fy, K.cx, K.cy), predictor=net)
    with pytest.raises(InputError, match="color is 64x48 but depth is 48x64"):
        c(color, np.ascontiguousarray(raw.T))
    assert c.size is None
    np.testing.assert_array_equal(c(color, raw).depth, complete(color, raw, K, predictor=net).depth)
    w = Completer(Intrinsics(2 * K.fx, 2 * K.fy, 63.5, 47.5, 128, 96), predictor=AnyNetwork()).warm_up()
    assert w.size is None and w(color, raw).depth.shape == (48, 64)  # the 128x96 camera, fitted to the frame
    # a frame refused for its camera (its principal point outside it: the 64x48 camera's, on a 32x24 frame)
    # leaves the size open too
    c = Completer((K.fx, K.fy, K.cx, K.cy), predictor=net)
    with pytest.raises(InputError, match="principal point"):
        c(color[:24, :32], raw[:24, :32])
    assert c.size is None
    np.testing.assert_array_equal(c(color, raw).depth, complete(color, raw, K, predictor=net).depth)


def test_batch_errors_name_the_frame_and_empty_or_mixed_batches_are_refused(room):
    color, raw, K, net = room
    c = Completer(K, predictor=net)
    with pytest.raises(InputError, match="empty batch"):
        c.complete_batch(np.zeros((0, 48, 64, 3), np.uint8), np.zeros((0, 48, 64), np.float32))
    raws = np.stack([raw, np.zeros_like(raw)])
    with pytest.raises(InputError, match="frame 1 of the batch"):
        c.complete_batch(np.stack([color, color]), raws)
    with pytest.raises(InputError, match="share one size"):
        c.complete_batch([color, color[:32]], [raw, raw[:32]])
    with pytest.raises(InputError, match="complete_batch"):
        list(c.stream([(np.stack([color, color]), np.stack([raw, raw]))]))


def test_solve_depth_checks_the_principal_point_and_takes_tensors_with_grad(room):
    torch = pytest.importorskip("torch")
    color, raw, K, net = room
    r = complete(color, raw, K, predictor=net)
    with pytest.warns(InputWarning, match="principal point"):   # the solver warns; complete() refuses
        depthfill.solve_depth(raw, r.normals, r.weight, (K.fx, K.fy, 900.0, 900.0))
    ref, _ = depthfill.solve_depth(raw, r.normals, r.weight, K)
    out, _ = depthfill.solve_depth(torch.from_numpy(raw).requires_grad_(), r.normals, r.weight,
                                   torch.tensor(K.K, requires_grad=True))
    np.testing.assert_array_equal(out, ref)
    assert depthfill.as_intrinsics(torch.tensor(K.K, requires_grad=True)) == Intrinsics(K.fx, K.fy, K.cx, K.cy)


def test_weights_that_clamp_most_pixels_warn(room):
    color, raw, K, net = room
    # normals no surface has, and a tangent term that outweighs the data: D = 0 satisfies it best
    with pytest.warns(InputWarning, match="3072 of 3072 pixels were clamped"):
        complete(color, raw, K, predictor=AnyNetwork(seed=0), data_weight=1e-12, tangent_weight=1e9)
    _no_warning(lambda: complete(color, raw, K, predictor=AnyNetwork(seed=0)))


def test_a_max_range_that_drops_every_observed_pixel_says_so(room):
    color, raw, K, net = room
    with pytest.raises(InputError, match="max_range = 0.1 m drops every observed pixel"):
        complete(color, raw, K, predictor=net, max_range=0.1)


def test_65535_is_missing_in_every_integer_dtype_as_in_files(room):
    color, raw, K, net = room
    mm = np.rint(raw * 1000).astype(np.int32)
    mm[0, :5] = 65535                                               # the Kinect's "no depth", in an int32 array
    ref = np.rint(raw * 1000).astype(np.int32)
    ref[0, :5] = 0
    np.testing.assert_array_equal(complete(color, mm, K, predictor=net, depth_scale=1000).depth,
                                  complete(color, ref, K, predictor=net, depth_scale=1000).depth)


def test_a_channel_first_color_is_named_as_such(room):
    color, raw, K, net = room
    with pytest.raises(InputError, match=r"channel-first: .*np.moveaxis"):
        complete(np.moveaxis(color, -1, 0), raw, K, predictor=net)
