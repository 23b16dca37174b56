"""`depthfill depth2depth`: the drop-in CLI on the original's files, exit codes, no partial output."""
import subprocess
import sys

import numpy as np
import pytest

from depthfill.cli import main
from depthfill.commands.depth2depth import d2d_nearest_resample
from depthfill.io import read_depth, write_depth, write_normals_h5
from depthfill.samples import SAMPLES

#: The depth2depth reference frame ships with the package (the same files as ../shared/data/depth2depth-reference).
D2D_SAMPLE = SAMPLES / "d2d-reference"

REF_ARGS = ["-xres", "256", "-yres", "144", "-fx", "185", "-fy", "185", "-cx", "128", "-cy", "72",
            "-inertia_weight", "1000", "-smoothness_weight", "0.001", "-tangent_weight", "1"]


def test_reference_command_reproduces_original(tmp_path):
    ref = D2D_SAMPLE
    out = tmp_path / "out.png"
    rc = main(["depth2depth", str(ref / "input-depth.png"), str(out), *REF_ARGS,
               "-input_normals", str(ref / "normals.h5"), "-input_tangent_weight", str(ref / "occlusion-weight.png")])
    assert rc == 0
    err_mm = np.abs(read_depth(out, scale=4000) - read_depth(ref / "expected-output-depth.png", scale=4000)) * 1000
    assert np.median(err_mm) <= 0.5 and np.percentile(err_mm, 99) <= 5.0


def _inputs(tmp_path, H=12, W=16, nshape=None):
    rng = np.random.default_rng(0)
    d = rng.uniform(1, 2, (H, W)).astype(np.float32)
    d[3:7, 4:10] = 0
    write_depth(tmp_path / "in.png", d, scale=4000)
    n = np.zeros(nshape or (H, W, 3), np.float32)
    n[..., 2] = -1
    write_normals_h5(tmp_path / "n.h5", n)
    return tmp_path / "in.png", tmp_path / "n.h5"


def _run(*argv):
    return subprocess.run([sys.executable, "-m", "depthfill.cli", "depth2depth", *map(str, argv)],
                          capture_output=True, text=True)


def test_exit_zero_and_output(tmp_path):
    d, n = _inputs(tmp_path)
    r = _run(d, tmp_path / "o.png", "-fx", 10, "-fy", 10, "-input_normals", n)
    assert r.returncode == 0, r.stderr
    out = read_depth(tmp_path / "o.png", scale=4000)
    assert out.shape == (12, 16) and np.all(out > 0)


@pytest.mark.parametrize("case,match", [
    ("shape", "must match the resolution"),
    ("zeros", "no observed pixel"),
    ("missing", "no such file"),
    ("same", "also an input"),
    ("garbage", "unreadable"),
])
def test_bad_input_exits_nonzero_without_output(tmp_path, case, match):
    d, n = _inputs(tmp_path, nshape=(10, 16, 3) if case == "shape" else None)
    out = tmp_path / "o.png"
    if case == "zeros":
        write_depth(d, np.zeros((12, 16)), scale=4000)
    if case == "missing":
        d = tmp_path / "nope.png"
    if case == "same":
        out = d
    if case == "garbage":
        d.write_bytes(b"\x89PNG\r\n\x1a\nnot really a png")
    r = _run(d, out, "-fx", 10, "-fy", 10, "-input_normals", n)
    assert r.returncode != 0
    assert match in r.stderr, r.stderr
    if case != "same":
        assert not out.exists()
    assert not list(tmp_path.glob(".*tmp*"))


def test_nearest_resample_rule_matches_original_formula():
    img = np.arange(12.0).reshape(3, 4)
    same = d2d_nearest_resample(img, 4, 3)
    assert same is img
    up = d2d_nearest_resample(img, 8, 6)
    # columns: int(i * 0.5 + 0.5) -> 0,1,1,2,2,3,3,3 ; rows bottom-up the same rule
    assert list(up[-1]) == [img[-1, c] for c in (0, 1, 1, 2, 2, 3, 3, 3)]
    assert [up[r, 0] for r in range(6)][::-1] == [img[::-1][r, 0] for r in (0, 1, 1, 2, 2, 2)]


@pytest.mark.parametrize("flags,match", [
    (["-inertia_weight", "0"], "-inertia_weight must be > 0"),
    (["-smoothness_weight", "-1"], "-smoothness_weight: smoothness_weight must be >= 0"),  # the flag named
    (["-tangent_weight", "nan"], "-tangent_weight: tangent_weight must be a finite number"),
])
def test_bad_weights_name_their_flag_and_write_nothing(tmp_path, capsys, flags, match):
    out = tmp_path / "out.png"
    assert main(["depth2depth", str(D2D_SAMPLE / "input-depth.png"), str(out), *REF_ARGS, *flags]) == 2
    assert match in capsys.readouterr().err and not out.exists()


def test_bilinear_resample_is_r2grids_corner_aligned_rule():
    """R2Grid::Resample samples new pixel i at old coordinate i (W - 1) / (w - 1), bilinearly: the corners map to
    the corners (cv2's half-pixel centres do not; a 2x smaller weight image moved a solve by up to 181 mm)."""
    from depthfill.commands.depth2depth import d2d_bilinear_resample

    img = np.array([[0.0, 3.0], [6.0, 9.0]])
    up = d2d_bilinear_resample(img, 4, 3)
    assert np.allclose(up[0], [0, 1, 2, 3]) and np.allclose(up[-1], [6, 7, 8, 9])
    assert np.allclose(up[:, 0], [0, 3, 6])
    ramp = np.arange(5.0)[None, :].repeat(3, 0)
    assert np.allclose(d2d_bilinear_resample(ramp, 3, 3)[0], [0, 2, 4])
    assert d2d_bilinear_resample(img, 2, 2) is img


def test_original_flags_png_normals_and_no_op_flags(tmp_path, capsys):
    """-input_nx/-input_ny/-input_nz ((v - 32768) / 32768 in the original's frame: x right, y up, z towards the
    camera) give the solve of the same normals as HDF5; -duv_weight is -derivative_weight; the original's
    no-op flags are accepted; its flags depthfill does not implement are refused by name."""
    import cv2

    d, n = _inputs(tmp_path)
    H, W = 12, 16
    rng = np.random.default_rng(1)
    ncv = rng.normal(size=(H, W, 3))
    ncv[..., 2] = -np.abs(ncv[..., 2]) - 2.0  # camera-facing in OpenCV's frame
    d2d = np.stack([ncv[..., 0], -ncv[..., 1], -ncv[..., 2]], -1)
    q = np.clip(np.rint(d2d / np.linalg.norm(d2d, axis=-1, keepdims=True) * 32768 + 32768), 0, 65535)
    back = (q - 32768) / 32768
    write_normals_h5(n, np.stack([back[..., 0], -back[..., 1], -back[..., 2]], -1).astype(np.float32))
    for i, c in enumerate("xyz"):
        cv2.imwrite(str(tmp_path / f"n{c}.png"), q[..., i].astype(np.uint16))
    common = [str(d), "-fx", "10", "-fy", "10"]
    assert main(["depth2depth", common[0], str(tmp_path / "h5.png"), *common[1:], "-input_normals", str(n)]) == 0
    assert main(["depth2depth", common[0], str(tmp_path / "png.png"), *common[1:], "-csparse", "-duv_weight", "1",
                 *[a for c in "xyz" for a in (f"-input_n{c}", str(tmp_path / f"n{c}.png"))]]) == 0
    a, b = (read_depth(tmp_path / f, scale=4000) for f in ("h5.png", "png.png"))
    assert np.max(np.abs(a - b)) <= 0.25e-3  # the same solve, to one PNG step
    smooth = tmp_path / "smooth.png"
    assert main(["depth2depth", common[0], str(smooth)]) == 0
    assert np.max(np.abs(read_depth(smooth, scale=4000) - a)) > 1e-3  # the normals were used
    capsys.readouterr()
    assert main(["depth2depth", common[0], str(tmp_path / "o.png"), "-debug"]) == 0
    assert "-debug changes nothing here" in capsys.readouterr().err
    for flags, match in ((["-ceres"], "-ceres is a flag of the original"),
                         (["-normalize_tangent_vectors"], "non-linear"),
                         (["-range_weight", "1"], "-range_weight 1"),
                         (["-input_nx", str(tmp_path / "nx.png")], "go together")):
        assert main(["depth2depth", common[0], str(tmp_path / "x.png"), *flags]) == 2
        assert match in capsys.readouterr().err and not (tmp_path / "x.png").exists()


def test_notes_on_an_input_the_original_reads_otherwise(tmp_path, capsys):
    """65535 (the sensors' invalid marker) is missing here and 16.38 m in the original: said; a depth in
    millimetres read at 4000 per metre is named by the depth-scale hint."""
    import cv2

    mm = np.full((12, 16), 1500, np.uint16)
    mm[2, 2] = 65535
    cv2.imwrite(str(tmp_path / "in.png"), mm)
    assert main(["depth2depth", str(tmp_path / "in.png"), str(tmp_path / "o.png")]) == 0
    err = capsys.readouterr().err
    assert "1 input pixels hold 65535, read as missing" in err
    far = np.full((12, 16), 60000, np.uint16)  # 15 m at 4000 per metre: 60 m at 1000
    cv2.imwrite(str(tmp_path / "far.png"), far)
    assert main(["depth2depth", str(tmp_path / "far.png"), str(tmp_path / "o2.png"), "-png_depth_scale", "1000"]) == 0
    err = capsys.readouterr().err
    assert "median observed depth is 60.0 m" in err and "(-png_depth_scale)" in err
