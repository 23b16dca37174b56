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
