"""`depthfill complete` on bad input (issue 14): a clear one-line error, exit status 2, no output file; valid
inputs that used to give wrong numbers now give the right ones."""
import errno
import json
import os

import numpy as np
import pytest
from PIL import Image

from depthfill.io import read_depth

from tests.conftest import holed, pair_folder

from .conftest import K_ARGS, assert_clear_error


def _complete(cli, d, depth, *extra, out=None, k=K_ARGS):
    out = out or d / "out.png"
    return cli("complete", "--color", d / "c.png", "--depth", depth, *k, "-o", out, "--method", "smooth",
               *extra), out


# ---- silently wrong numbers -------------------------------------------------------------------------------

def test_float_tiff_depth_is_metres_not_divided_by_the_png_scale(frame, cli):
    d, depth = frame
    Image.fromarray(holed(depth)).save(d / "d.tif")  # mode F: float32 metres
    (rc, _, err), out = _complete(cli, d, d / "d.tif")
    assert rc == 0, err
    assert np.abs(read_depth(out, scale=1000) - depth).max() < 0.01


def test_integer_npy_depth_is_raw_units_at_the_depth_scale(frame, cli):
    d, depth = frame
    np.save(d / "d.npy", np.rint(holed(depth) * 1000).astype(np.uint16))  # millimetres
    (rc, _, err), out = _complete(cli, d, d / "d.npy", "--depth-scale", "1000")
    assert rc == 0, err
    assert np.abs(read_depth(out, scale=1000) - depth).max() < 0.01


def test_nan_in_float_depth_is_missing_like_zero(frame, cli):
    d, depth = frame
    raw = holed(depth)
    np.save(d / "zero.npy", raw)
    np.save(d / "nan.npy", np.where(raw == 0, np.nan, raw).astype(np.float32))
    (rc0, _, e0), o0 = _complete(cli, d, d / "zero.npy", out=d / "o0.npy")
    (rc1, _, e1), o1 = _complete(cli, d, d / "nan.npy", out=d / "o1.npy")
    assert rc0 == 0 and rc1 == 0, e0 + e1
    np.testing.assert_array_equal(np.load(o0), np.load(o1))


@pytest.mark.parametrize("case,match", [
    ("inf", "infinite"),
    ("neg_inf", "infinite"),
    ("negative", "negative"),
    ("huge_patch", "above 10000 m"),
    ("micrometres", "above 10000 m"),
    ("nanometres", "below 0.0001 m"),
])
def test_bad_float_depth_values_exit_2_without_output(frame, cli, case, match):
    d, depth = frame
    raw = holed(depth)
    if case == "inf":
        raw[0, 0] = np.inf
    elif case == "neg_inf":
        raw[0, 0] = -np.inf
    elif case == "negative":
        raw[0, :5] = -1.0
    elif case == "huge_patch":
        raw[30:34, 30:34] = 1e30
    elif case == "micrometres":
        raw = raw * 1e6
    elif case == "nanometres":
        raw = raw * 1e-9
    for suffix in (".npy", ".pfm"):
        path = d / f"d{suffix}"
        if suffix == ".npy":
            np.save(path, raw)
        else:
            from depthfill.io import write_pfm
            write_pfm(path, raw)
        (rc, _, err), out = _complete(cli, d, path)
        assert_clear_error(rc, err, match)
        assert not out.exists()


def test_negative_npy_is_rejected_on_the_cli_and_in_the_api_alike(frame, cli):
    from depthfill import InputError, complete
    from depthfill.io import read_color

    d, depth = frame
    raw = holed(depth)
    raw[0, 0] = -0.5
    np.save(d / "d.npy", raw)
    (rc, _, err), _ = _complete(cli, d, d / "d.npy")
    assert_clear_error(rc, err, "negative")
    with pytest.raises(InputError, match="negative"):
        complete(read_color(d / "c.png"), raw, (60, 60, 31.5, 23.5), method="smooth")


def test_depth_beyond_the_png_range_is_an_error_not_saturated(frame, cli):
    d, depth = frame
    np.save(d / "d.npy", holed(depth) * 40)  # 60-96 m: more than 65.535 m at 1000 units per metre
    (rc, _, err), out = _complete(cli, d, d / "d.npy", "--max-range", "1000")
    assert_clear_error(rc, err, "does not fit a 16-bit file")
    assert not out.exists()
    (rc, _, err), out = _complete(cli, d, d / "d.npy", "--out-scale", "500")
    assert rc == 0, err
    assert np.abs(read_depth(out, scale=500) - depth * 40).max() < 0.5


@pytest.mark.parametrize("flags,match", [
    (["--out-scale", "-1"], "--out-scale"),
    (["--out-scale", "nan"], "--out-scale"),
    (["--out-scale", "0"], "--out-scale"),
    (["--max-range", "nan"], "--max-range"),
    (["--max-range", "-2"], "--max-range"),
    (["--anchor-depth", "inf"], "--anchor-depth"),
    (["--depth-scale", "inf"], "--depth-scale"),
    (["--depth-scale", "nan"], "--depth-scale"),
    (["--depth-scale", "0"], "--depth-scale"),
    (["--output-size", "100000x100000"], "GiB of memory"),
    (["--workers", "0"], "--workers"),
    (["--ply-min-confidence", "2"], "--ply-min-confidence"),
    (["--ply-min-confidence", "nan"], "--ply-min-confidence"),
    (["--adapt", "100000000"], "--adapt takes 0 to 1000 steps"),
    (["--adapt-threshold", "-3"], "--adapt-threshold: adapt_threshold (degrees) must be >= 0"),  # the flag named
    (["--threads", "-2"], "--threads: threads must be a positive integer"),
    (["--save", "panel,ply"], "--save applies to --input folders"),
    (["--workers", "4", "--limit", "3"], "--workers, --limit apply to --input folders"),
    (["--engine", "ray"], "--engine ray applies to --input folders"),
    (["--retries", "-1"], "--retries must be >= 0"),
    (["--method", "smooth", "--normals", "n.png"], "cannot write normals"),
])
def test_bad_numeric_flags_exit_2_without_output(frame, cli, flags, match):
    d, _ = frame
    (rc, _, err), out = _complete(cli, d, d / "d.png", *flags)
    assert_clear_error(rc, err, match)
    assert not out.exists()


def test_a_depth_map_given_as_the_color(frame, cli):
    d, _ = frame
    rc, _, err = cli("complete", "--color", d / "d.png", "--depth", d / "d.png", *K_ARGS, "-o", d / "o.png")
    assert_clear_error(rc, err, "--color and --depth name the same file")
    (d / "d2.png").write_bytes((d / "d.png").read_bytes())
    rc, _, err = cli("complete", "--color", d / "d2.png", "--depth", d / "d.png", *K_ARGS, "--method", "smooth",
                     "-o", d / "o.png")
    assert rc == 0 and "warning: d2.png is a single-channel 16-bit image" in err


def test_one_frames_output_flags_in_folder_mode_are_refused_before_any_frame(frame, cli):
    d, _ = frame
    seq = pair_folder(d)
    for flags, match in ((["--panel", d / "p.png"], "--panel name one frame's outputs"),
                         (["--method", "smooth", "--save", "normals"], "cannot write normals")):
        rc, _, err = cli("complete", "--input", seq, "--out", d / "res", *K_ARGS, "--workers", "1", *flags)
        assert_clear_error(rc, err, match)
        assert not (d / "res").exists()


def test_negative_limit_is_refused_not_dropping_frames(frame, cli):
    d, _ = frame
    seq = pair_folder(d)
    rc, _, err = cli("complete", "--input", seq, "--out", d / "res", *K_ARGS, "--method", "smooth", "--limit", "-3",
                     "--workers", "1")
    assert_clear_error(rc, err, "--limit")
    assert not (d / "res").exists()


# ---- tracebacks and misleading messages -------------------------------------------------------------------

def test_malformed_pfm_headers_are_input_errors(frame, cli):
    d, _ = frame
    for i, content in enumerate([b"Pf\nabc def\n-1.0\n", b"Pf\n64\n-1.0\n", b"Pf\n64 48\nxyz\n",
                                 b"Pf\n64 48\n0\n", b"Pf\n-64 48\n-1.0\n", b"Pf\n\xff\xfe 48\n-1.0\n",
                                 b"Pf\n64 48\n-1.0\n" + b"\0" * 100, b"PZ\n64 48\n-1.0\n",
                                 b"Pf\n2000000000 2000000000\n-1.0\n"]):  # found by the fuzz: a MemoryError
        path = d / f"bad{i}.pfm"
        path.write_bytes(content)
        (rc, _, err), out = _complete(cli, d, path)
        assert_clear_error(rc, err, "PFM")
        assert not out.exists()


def test_output_that_is_a_directory_fails_before_computing(frame, cli, monkeypatch):
    import depthfill.pipeline as pipeline

    def boom(*a, **k):  # pragma: no cover - must not be reached
        raise AssertionError("computed before validating the output")
    monkeypatch.setattr(pipeline, "complete", boom)
    d, _ = frame
    (d / "outdir").mkdir()
    (rc, _, err), _ = _complete(cli, d, d / "d.png", out=d / "outdir")
    assert_clear_error(rc, err, "is a directory")
    (rc, _, err), _ = _complete(cli, d, d / "d.png", out=d / "out.bmpx")
    assert_clear_error(rc, err, "unknown format")


def test_output_under_a_file_parent(frame, cli):
    d, _ = frame
    (d / "afile").write_text("x")
    (rc, _, err), out = _complete(cli, d, d / "d.png", out=d / "afile" / "out.png")
    assert_clear_error(rc, err, "is a file, not a folder")


@pytest.mark.parametrize("code,match", [(errno.EROFS, "read-only file system"), (errno.EACCES, "permission denied")])
def test_read_only_output_folder_is_a_clear_error(frame, cli, monkeypatch, code, match):
    d, _ = frame
    real = os.replace

    def deny(src, dst, *a, **k):
        if str(dst).endswith(("out.png", "p.png")):
            raise OSError(code, os.strerror(code), str(dst))
        return real(src, dst, *a, **k)
    monkeypatch.setattr(os, "replace", deny)
    (rc, _, err), out = _complete(cli, d, d / "d.png", "--panel", d / "p.png")
    assert_clear_error(rc, err, match)
    assert not out.exists() and not (d / "p.png").exists()
    assert not list(d.glob(".*tmp*"))


def test_unwritable_folder_is_refused_before_computing(frame, cli, monkeypatch):
    d, _ = frame
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **k: False if str(p) == str(d / "ro") else real(p, mode, **k))
    (d / "ro").mkdir()
    (rc, _, err), out = _complete(cli, d, d / "d.png", out=d / "ro" / "out.png")
    assert_clear_error(rc, err, "not writable")


def test_intrinsics_json_directory_or_list(frame, cli):
    d, _ = frame
    (d / "kdir").mkdir()
    (rc, _, err), _ = _complete(cli, d, d / "d.png", k=["--intrinsics-json", d / "kdir"])
    assert_clear_error(rc, err, "is a directory")
    (d / "k.json").write_text(json.dumps([60, 60, 31.5, 23.5]))
    (rc, _, err), _ = _complete(cli, d, d / "d.png", k=["--intrinsics-json", d / "k.json"])
    assert_clear_error(rc, err, "not an Open3D intrinsics JSON")
    (d / "k2.json").write_text(json.dumps({"intrinsic_matrix": ["a"] * 9}))
    (rc, _, err), _ = _complete(cli, d, d / "d.png", k=["--intrinsics-json", d / "k2.json"])
    assert_clear_error(rc, err, "not an Open3D intrinsics JSON")


def test_color_or_model_that_is_a_directory_says_so(frame, cli):
    d, _ = frame
    (d / "cdir").mkdir()
    rc, _, err = cli("complete", "--color", d / "cdir", "--depth", d / "d.png", *K_ARGS, "-o", d / "o.png",
                     "--method", "smooth")
    assert_clear_error(rc, err, "is a directory")
    rc, _, err = cli("complete", "--color", d / "c.png", "--depth", d / "d.png", *K_ARGS, "-o", d / "o.png",
                     "--model", d / "cdir")
    assert_clear_error(rc, err, "is a directory")


def test_checkpoint_whose_weights_do_not_match_its_config(frame, cli):
    torch = pytest.importorskip("torch")
    from depthfill.model.checkpoint import save_model
    from depthfill.model.config import ModelConfig
    from depthfill.model.nets import build_model

    d, _ = frame
    cfg = ModelConfig(arch="compact", width=4, levels=2, native_width=32)
    path = save_model(d / "m.pt", build_model(cfg), cfg)
    ck = torch.load(path, weights_only=True)
    ck["config"]["width"] = 8  # the weights are for width 4
    torch.save(ck, path)
    rc, _, err = cli("complete", "--color", d / "c.png", "--depth", d / "d.png", *K_ARGS, "-o", d / "o.png",
                     "--model", path)
    assert_clear_error(rc, err, "do not match")


def test_negative_first_intrinsic_needs_no_equals_sign(frame, cli):
    d, _ = frame
    (rc, _, err), _ = _complete(cli, d, d / "d.png", k=["--intrinsics", "-525,525,31.5,23.5"])
    assert_clear_error(rc, err, "focal lengths must be positive")  # parsed, then refused as a value


def test_depth_scale_inf_is_named_not_no_observed_pixel(frame, cli):
    d, _ = frame
    (rc, _, err), _ = _complete(cli, d, d / "d.png", "--depth-scale", "inf")
    assert_clear_error(rc, err, "--depth-scale must be a finite positive number")
