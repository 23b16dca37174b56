"""depth2depth, folder layouts and the Python API on bad input (issue 14): InputError / exit 2, never a
traceback or a silently wrong number."""
import numpy as np
import pytest

from depthfill import InputError, Intrinsics, complete, solve_depth
from depthfill.io import write_depth, write_normals_h5
from tests.conftest import holed, plane

from .conftest import assert_clear_error


@pytest.fixture
def d2d(tmp_path):
    depth = plane(12, 16)
    raw = depth.copy()
    raw[4:8, 5:10] = 0
    write_depth(tmp_path / "in.png", raw, scale=4000)
    n = np.zeros((12, 16, 3), np.float32)
    n[..., 2] = -1
    write_normals_h5(tmp_path / "n.h5", n)
    return tmp_path


def _d2d(cli, d, *extra, out=None):
    out = out or d / "o.png"
    return cli("depth2depth", d / "in.png", out, "-fx", 10, "-fy", 10, "-input_normals", d / "n.h5", *extra), out


@pytest.mark.parametrize("flags,match", [
    (["-fx", "0"], "-fx must be a positive focal length"),
    (["-fy", "-3"], "-fy must be a positive focal length"),
    (["-cy", "5000"], "-cy 5000 lies outside"),
    (["-cx", "-40"], "-cx -40 lies outside"),
    (["-xres", "100000", "-yres", "100000"], "GiB of memory"),
    (["-xres", "-5"], "-xres must be > 0"),
    (["-input_derivatives", "missing.h5"], "no such file"),
])
def test_depth2depth_bad_flags_exit_2_without_output(d2d, cli, flags, match):
    (rc, _, err), out = _d2d(cli, d2d, *flags)
    assert_clear_error(rc, err, match)
    assert not out.exists()


def test_depth2depth_fx_zero_is_not_silently_one(d2d, cli):
    # without normals the focal length does not matter; an explicit 0 is still refused
    rc, _, err = cli("depth2depth", d2d / "in.png", d2d / "o.png", "-fx", "0", "-fy", "1")
    assert_clear_error(rc, err, "-fx must be a positive focal length")


def test_depth2depth_8_bit_weight_png_is_refused(d2d, cli):
    from PIL import Image

    Image.fromarray(np.full((12, 16), 200, np.uint8)).save(d2d / "w8.png")
    (rc, _, err), out = _d2d(cli, d2d, "-input_tangent_weight", d2d / "w8.png")
    assert_clear_error(rc, err, "8-bit weight image")
    assert not out.exists()


def test_depth2depth_into_a_missing_directory_creates_it(d2d, cli):
    (rc, _, err), out = _d2d(cli, d2d, out=d2d / "new" / "sub" / "o.png")
    assert rc == 0, err
    assert out.is_file()


def test_malformed_tum_rgb_txt_line(tmp_path, cli):
    seq = tmp_path / "tum"
    seq.mkdir()
    (seq / "rgb.txt").write_text("# comment\n1.0 rgb/1.png\nnot-a-timestamp rgb/2.png\n")
    (seq / "depth.txt").write_text("1.0 depth/1.png\n")
    rc, _, err = cli("complete", "--input", seq, "--out", tmp_path / "o", "--method", "smooth", "--workers", "1")
    assert_clear_error(rc, err, "rgb.txt:3: malformed line")
    (seq / "rgb.txt").write_text("1.0\n")
    rc, _, err = cli("complete", "--input", seq, "--out", tmp_path / "o", "--method", "smooth", "--workers", "1")
    assert_clear_error(rc, err, "malformed line")


def test_malformed_scannet_intrinsic_depth_txt(tmp_path, cli):
    seq = tmp_path / "scan"
    for sub in ("color", "depth", "intrinsic"):
        (seq / sub).mkdir(parents=True)
    (seq / "intrinsic" / "intrinsic_depth.txt").write_text("577 0 319.5\n0 x 239.5\n")
    rc, _, err = cli("complete", "--input", seq, "--out", tmp_path / "o", "--method", "smooth", "--workers", "1")
    assert_clear_error(rc, err, "not a 3x3 matrix")


# ---- the Python API -----------------------------------------------------------------------------------------

def _frame():
    depth = plane(24, 32)
    return np.zeros((24, 32, 3), np.uint8), holed(depth), Intrinsics(30.0, 30.0, 15.5, 11.5)


@pytest.mark.parametrize("opts,match", [
    (dict(bound_margin=-1), "bound_margin"),
    (dict(bound_margin=float("nan")), "bound_margin"),
    (dict(max_range=float("nan")), "max_range"),
    (dict(max_range=0), "max_range"),
    (dict(anchor_depth=-3.0), "anchor_depth"),
    (dict(data_weight=0), "data_weight"),
    (dict(smoothness_weight=float("inf")), "smoothness_weight"),
    (dict(tangent_weight=-1), "tangent_weight"),
    (dict(output_size=(100000, 100000)), "GiB of memory"),
    (dict(output_size=(8, 8)), "at least 16x16"),
    (dict(output_size="64x48"), "output_size"),
    (dict(method="nope"), "method must be one of"),
    (dict(backend="magic"), "backend must be one of"),
])
def test_complete_option_checks(opts, match):
    color, raw, K = _frame()
    with pytest.raises(InputError, match=match):
        complete(color, raw, K, method=opts.pop("method", "smooth"), **opts)


def test_complete_nan_is_missing_like_zero():
    color, raw, K = _frame()
    a = complete(color, raw, K, method="smooth").depth
    b = complete(color, np.where(raw == 0, np.nan, raw), K, method="smooth").depth
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("rtol", [0, -1, 1, float("nan")])
def test_solve_depth_rtol_out_of_range(rtol):
    _, raw, K = _frame()
    with pytest.raises(InputError, match="rtol"):
        solve_depth(raw, None, None, K, rtol=rtol)


def test_solve_depth_refuses_non_unit_normals():
    _, raw, K = _frame()
    n = np.zeros(raw.shape + (3,))
    n[..., 2] = -100.0
    with pytest.raises(InputError, match="unit vectors"):
        solve_depth(raw, n, None, K)
    n[..., 2] = -1.0  # unit normals are accepted
    depth, _ = solve_depth(raw, n, None, K)
    assert np.all(np.isfinite(depth))


@pytest.mark.parametrize("value", [("a", "b", "c", "d"), "60,60,1,1", None, object(), [1, 2, 3], {"fx": "x"}])
def test_bad_intrinsics_objects_are_input_errors(value):
    color, raw, _ = _frame()
    with pytest.raises(InputError, match="intrinsics"):
        complete(color, raw, value, method="smooth")


def test_open3d_like_intrinsics_object_gets_a_clear_message():
    class PinholeCameraIntrinsic:  # the shape of open3d.camera.PinholeCameraIntrinsic (no sequence protocol)
        width, height = 32, 24
        intrinsic_matrix = np.array([[30.0, 0, 15.5], [0, 30.0, 11.5], [0, 0, 1]])

        def __array__(self, *a, **k):
            raise TypeError("not array-like")
    color, raw, K = _frame()
    try:  # supported (the intrinsics-conventions work) or a clear InputError naming the fix; never a TypeError
        result = complete(color, raw, PinholeCameraIntrinsic(), method="smooth")
    except InputError as exc:
        assert "PinholeCameraIntrinsic" in str(exc) and "from_matrix" in str(exc)
    else:
        assert (result.intrinsics.fx, result.intrinsics.cx) == (K.fx, K.cx)
