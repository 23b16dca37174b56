"""`depthfill complete`: one frame and folders, every output, bad input exits non-zero without output."""
import json
import subprocess
import sys

import numpy as np
import pytest

from depthfill.cli import main
from depthfill.io import read_color, read_depth, write_color, write_depth
from tests.conftest import pair_folder


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    torch = pytest.importorskip("torch")
    from depthfill.model.checkpoint import save_model
    from depthfill.model.config import ModelConfig
    from depthfill.model.nets import build_model

    torch.manual_seed(0)
    cfg = ModelConfig(arch="compact", width=4, levels=2, native_width=32)
    return save_model(tmp_path_factory.mktemp("m") / "tiny.pt", build_model(cfg), cfg)


def test_single_frame_all_outputs(frame, tiny_model):
    d, _ = frame
    rc = main(["complete", "--color", str(d / "c.png"), "--depth", str(d / "d.png"), "--intrinsics", "60,60,31.5,23.5",
               "-o", str(d / "out.png"), "--model", str(tiny_model), "--normals", str(d / "n.png"),
               "--boundaries", str(d / "b.png"), "--weight", str(d / "w.png"), "--confidence", str(d / "conf.png"),
               "--panel", str(d / "panel.png"), "--ply", str(d / "x.ply"), "--json", str(d / "r.json")])
    assert rc == 0
    out = read_depth(d / "out.png", scale=1000)
    assert out.shape == (48, 64) and np.all(out > 0)
    for name in ("n.png", "b.png", "w.png", "conf.png", "panel.png", "x.ply", "r.json"):
        assert (d / name).stat().st_size > 0
    rec = json.loads((d / "r.json").read_text())
    assert rec["method"] == "ours" and {"network", "solve", "total"} <= set(rec["timings_s"])
    assert rec["hole_fraction"] == pytest.approx(15 * 20 / (48 * 64))
    from depthfill.io.ply import read_ply

    pts, cols = read_ply(d / "x.ply")
    assert pts.shape == (48 * 64, 3) and cols.dtype == np.uint8


def test_baseline_method_keeps_scale_and_exact_plane(frame):
    d, depth = frame
    write_depth(d / "d5.png", read_depth(d / "d.png", scale=1000), scale=5000)
    rc = main(["complete", "--color", str(d / "c.png"), "--depth", str(d / "d5.png"), "--depth-scale", "5000",
               "--camera", "tum", "-o", str(d / "o5.png"), "--method", "smooth"])
    assert rc == 0  # the TUM preset (640x480) is rescaled to the 64x48 image
    out = read_depth(d / "o5.png", scale=5000)
    assert np.abs(out - depth).max() < 0.01


def _run(*args):
    return subprocess.run([sys.executable, "-m", "depthfill.cli", "complete", *map(str, args)],
                          capture_output=True, text=True)


@pytest.mark.parametrize("case,match", [
    ("size", "--resize"),
    ("eight_bit", "8-bit"),
    ("empty", "--anchor-depth"),
    ("pp", "principal point"),
    ("same", "also an input"),
    ("truncated", "unreadable"),
    ("no_intrinsics", "no camera intrinsics for this depth: give --camera"),
])
def test_bad_input_exits_nonzero_without_output(frame, case, match):
    d, _ = frame
    depth, color, out = d / "d.png", d / "c.png", d / "out.png"
    K = ["--intrinsics", "60,60,31.5,23.5"]
    if case == "size":
        write_color(color, np.zeros((40, 64, 3), np.uint8))
    elif case == "eight_bit":
        from PIL import Image

        Image.fromarray(np.full((48, 64), 9, np.uint8)).save(depth)
    elif case == "empty":
        write_depth(depth, np.zeros((48, 64)), scale=1000)
    elif case == "pp":
        K = ["--intrinsics", "60,60,200,23.5"]
    elif case == "same":
        out = depth
    elif case == "truncated":
        depth.write_bytes(depth.read_bytes()[:60])
    elif case == "no_intrinsics":
        K = []
    before = depth.read_bytes()
    r = _run("--color", color, "--depth", depth, *K, "-o", out, "--method", "smooth", "--panel", d / "p.png")
    assert r.returncode != 0 and match in r.stderr, r.stderr
    assert depth.read_bytes() == before  # inputs never touched
    if case != "same":
        assert not out.exists() and not (d / "p.png").exists()


def test_folder_mode_pairs_resumable(frame):
    d, _ = frame
    seq = pair_folder(d)
    args = ["complete", "--input", str(seq), "--out", str(d / "res"), "--intrinsics", "60,60,31.5,23.5",
            "--method", "pde", "--save", "panel,json", "--workers", "1"]
    assert main(args) == 0
    outs = sorted(p.name for p in (d / "res").iterdir())
    assert outs == sorted([f"f{i}.{k}" for i in range(3) for k in ("depth.png", "panel.png", "json")]
                          + ["depthfill-run.json", ".depthfill.lock"])  # the run's settings, for a resume; its lock
    mtime = (d / "res" / "f0.depth.png").stat().st_mtime_ns
    assert main(args) == 0  # resumed: nothing redone
    assert (d / "res" / "f0.depth.png").stat().st_mtime_ns == mtime


def _write_sun_png(path, depth_m):
    """``depth_m`` as SUN RGB-D stores it: mm, bit-rotated ((v << 3) | (v >> 13))."""
    from depthfill.io import write_uint16_png

    mm = np.rint(depth_m * 1000).astype(np.uint16)
    write_uint16_png(path, ((mm << 3) | (mm >> 13)).astype(np.uint16))


def test_input_warnings_are_one_line_each_and_said_once(frame, capsys):
    """The API's InputWarnings on the command line: "depthfill complete: warning: ...", one line; a float depth file
    in millimetres gets the command's own warning (naming the file), not the API's as well."""
    d, _ = frame
    common = ["complete", "--color", str(d / "c.png"), "--method", "smooth"]
    double = ["--intrinsics", "120,120,63.5,47.5"]  # a centred 128x96 camera for the 64x48 frame
    assert main([*common, "--depth", str(d / "d.png"), *double, "-o", str(d / "a.png")]) == 0
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(lines) == 1 and lines[0].startswith("depthfill complete: warning: the principal point (63.5, 47.5)")
    assert "2x larger image" in lines[0]
    np.save(d / "mm.npy", read_depth(d / "d.png", scale=1000) * 1000)
    assert main([*common, "--depth", str(d / "mm.npy"), "--intrinsics", "60,60,31.5,23.5", "-o", str(d / "b.npy")]) == 0
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(lines) == 1 and "mm.npy" in lines[0] and "millimetres" in lines[0]
    # a folder: once for the whole run, not once per frame
    seq = pair_folder(d)
    assert main(["complete", "--input", str(seq), "--out", str(d / "o"), "--workers", "1", "--method", "smooth",
                 *double]) == 0
    assert capsys.readouterr().err.count("warning: the principal point") == 1


def test_sun_rgbd_encoding_reads_as_the_mm_png_and_a_linear_read_warns(frame, capsys):
    d, _ = frame
    _write_sun_png(d / "sun.png", read_depth(d / "d.png", scale=1000))
    common = ["complete", "--color", str(d / "c.png"), "--intrinsics", "60,60,31.5,23.5", "--method", "smooth"]
    assert main([*common, "--depth", str(d / "d.png"), "-o", str(d / "mm.png")]) == 0
    assert main([*common, "--depth", str(d / "sun.png"), "--depth-encoding", "sun-rgbd", "-o", str(d / "s.png")]) == 0
    assert "warning" not in capsys.readouterr().err  # plausible depths (1.5-2.4 m): no warning
    # written as linear mm, the same completion as the mm PNG's
    np.testing.assert_array_equal(read_depth(d / "s.png", scale=1000), read_depth(d / "mm.png", scale=1000))
    assert main([*common, "--depth", str(d / "sun.png"), "-o", str(d / "wrong.png")]) == 0  # completed all the same
    err = capsys.readouterr().err
    assert "median observed depth is 15" in err and "--depth-encoding sun-rgbd" in err


def test_folder_mode_takes_the_encoding_and_warns_once_about_a_wrong_scale(frame, capsys):
    d, _ = frame
    seq = pair_folder(d)
    raw = read_depth(d / "d.png", scale=1000)
    for i in range(3):
        _write_sun_png(seq / f"f{i}_depth.png", raw)
    base = ["complete", "--input", str(seq), "--intrinsics", "60,60,31.5,23.5", "--method", "smooth",
            "--workers", "1"]
    assert main([*base, "--out", str(d / "a"), "--depth-encoding", "sun-rgbd"]) == 0
    assert "warning" not in capsys.readouterr().err
    np.testing.assert_allclose(read_depth(d / "a" / "f1.depth.png", scale=1000)[raw > 0], raw[raw > 0], atol=1e-3)
    assert main([*base, "--out", str(d / "b")]) == 0
    assert capsys.readouterr().err.count("--depth-encoding sun-rgbd") == 1  # the first frame's, not every frame's


def test_nyu_raw_frame_through_the_cli(tmp_path, capsys):
    from tests.conftest import shared_data

    base = shared_data("rgbd-samples") / "other_formats"
    common = ["complete", "--color", str(base / "NYU_color.ppm"), "--depth", str(base / "NYU_depth.pgm"),
              "--camera", "nyu-depth", "--method", "smooth"]
    assert main([*common, "--depth-encoding", "nyu-raw", "-o", str(tmp_path / "n.png")]) == 0
    out = capsys.readouterr()
    assert "7.2% missing" in out.out and "warning" not in out.err  # SOURCE.txt: 7.23% invalid disparity
    assert abs(float(np.median(read_depth(tmp_path / "n.png", scale=1000))) - 3.27) < 0.1  # mm, median ~3.27 m
    assert main([*common, "-o", str(tmp_path / "linear.png")]) == 0
    assert "--depth-encoding nyu-raw" in capsys.readouterr().err
    # registered into the undistorted color camera by the bundled rig: NYU's own crop box keeps the depth
    rigged = [a for a in common if a not in ("--camera", "nyu-depth")]
    assert main([*rigged, "--depth-encoding", "nyu-raw", "--rig", "nyu", "-o", str(tmp_path / "r.png")]) == 0
    out = capsys.readouterr()
    assert "warning" not in out.err and "(640x480" in out.out
    done = read_depth(tmp_path / "r.png", scale=1000)
    assert done.shape == (480, 640) and abs(float(np.median(done[45:471, 41:601])) - 3.27) < 0.15


def test_folder_mode_7scenes_layout_on_real_frames(tmp_path):
    from tests.conftest import shared_data

    src = shared_data("7scenes-redkitchen")
    seq = tmp_path / "seq"
    seq.mkdir()
    for name in ("frame-000000", "frame-000001"):
        for suffix in (".color.jpg", ".depth.png", ".pose.txt"):
            (seq / f"{name}{suffix}").write_bytes((src / f"{name}{suffix}").read_bytes())
    assert main(["complete", "--input", str(seq), "--out", str(tmp_path / "o"), "--method", "smooth",
                 "--output-size", "160x120", "--workers", "1"]) == 0
    out = read_depth(tmp_path / "o" / "frame-000000.depth.png", scale=1000)
    assert out.shape == (120, 160) and np.all(out > 0)


def test_seven_scenes_camera_is_told_by_its_intrinsics_at_any_size():
    from depthfill.commands.complete import seven_scenes_camera
    from depthfill.types import Intrinsics

    assert seven_scenes_camera((585, 585, 320, 240))
    assert seven_scenes_camera(Intrinsics(292.5, 292.5, 159.75, 119.75, 320, 240))  # the same camera at 320x240
    assert not seven_scenes_camera(Intrinsics(292.5, 292.5, 159.75, 119.75, 320, 180))  # another aspect ratio
    assert not seven_scenes_camera((517.3, 516.5, 318.6, 255.3))  # TUM fr1, registered by its driver
    assert not seven_scenes_camera((585, 585, 320, 260))


@pytest.mark.parametrize("K, note", [("58.5 0 32\n0 58.5 24\n0 0 1\n", True),  # 7-Scenes' Kinect, 64x48
                                     ("51.73 0 31.86\n0 51.65 25.53\n0 0 1\n", False)])  # TUM fr1
def test_folder_in_7scenes_layout_notes_the_missing_registration_only_for_7scenes_camera(frame, capsys, K, note):
    d, _ = frame
    seq = d / "seq7"
    seq.mkdir()
    (seq / "camera-intrinsics.txt").write_text(K)
    for i in range(2):
        (seq / f"frame-{i:06d}.color.png").write_bytes((d / "c.png").read_bytes())
        (seq / f"frame-{i:06d}.depth.png").write_bytes((d / "d.png").read_bytes())
    assert main(["complete", "--input", str(seq), "--out", str(d / "o7"), "--method", "smooth", "--workers", "1"]) == 0
    assert ("--rig 7scenes" in capsys.readouterr().err) == note
    assert (d / "o7" / "frame-000001.depth.png").is_file()


def test_single_frame_with_a_rig_is_completed_in_the_color_camera(tmp_path):
    """An unregistered pair: 64x48 depth camera, a color camera with another focal length and a 5 cm baseline.
    A wall at 2 m comes out at 2 m over the whole color image (outside the depth camera's view as well)."""
    from depthfill.geometry.register import Rig, write_rig_json
    from depthfill.types import Intrinsics

    T = np.eye(4)
    T[0, 3] = -0.05
    write_rig_json(tmp_path / "rig.json", Rig(Intrinsics(60.0, 60.0, 31.5, 23.5, 64, 48),
                                              Intrinsics(50.0, 50.0, 31.5, 23.5, 64, 48), T, "t"))
    write_depth(tmp_path / "d.png", np.full((48, 64), 2.0, np.float32), scale=1000)
    write_color(tmp_path / "c.png", np.full((48, 64, 3), 128, np.uint8))
    assert main(["complete", "--color", str(tmp_path / "c.png"), "--depth", str(tmp_path / "d.png"),
                 "--rig", str(tmp_path / "rig.json"), "-o", str(tmp_path / "o.png"), "--method", "smooth",
                 "--json", str(tmp_path / "r.json")]) == 0
    out = read_depth(tmp_path / "o.png", scale=1000)
    assert out.shape == (48, 64) and np.abs(out - 2.0).max() < 0.005
    rec = json.loads((tmp_path / "r.json").read_text())
    assert rec["hole_fraction"] > 0.1  # the color camera's wider view has no raw depth at its border
    # a rig and intrinsics together are ambiguous
    assert main(["complete", "--color", str(tmp_path / "c.png"), "--depth", str(tmp_path / "d.png"),
                 "--rig", str(tmp_path / "rig.json"), "--camera", "tum", "-o", str(tmp_path / "o2.png"),
                 "--method", "smooth"]) == 2
    assert not (tmp_path / "o2.png").exists()


def test_calibrate_rig_on_real_7scenes_frames(tmp_path, capsys):
    from depthfill.geometry.register import read_rig_json
    from tests.conftest import shared_data

    src = shared_data("7scenes-redkitchen")
    assert main(["calibrate-rig", str(src), "-o", str(tmp_path / "rig.json"), "--frames", "0:600:60",
                 "--quiet"]) == 0
    rig = read_rig_json(tmp_path / "rig.json")
    assert 515 < rig.color.fx < 535 and 0.02 < -rig.color_from_depth[0, 3] < 0.03
    x0, y0, w, h = rig.common_view  # written, so that make-dataset fuse --crop rig takes the fitted rig
    assert w / h == 4 / 3 and 500 < w < 600 and 10 < x0 < 60 and 10 < y0 < 50
    err = capsys.readouterr().err
    assert "registered already" not in err and "not a plausible" not in err


def test_calibrate_rig_refuses_an_implausible_fit_and_an_existing_file(tmp_path, capsys):
    """Too few viewpoints (every 10th of 7-Scenes' first 300 frames) fit fx / fy 27% apart: not written (exit 1; it
    was written with exit 0, and --rig never checks again), unless --force; an existing -o is not replaced
    without --overwrite."""
    from tests.conftest import shared_data

    src, out = str(shared_data("7scenes-redkitchen")), tmp_path / "rig.json"
    assert main(["calibrate-rig", src, "-o", str(out), "--frames", "0:300:10", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "not a plausible RGB-D rig" in err and "fit on more frames" in err and "not written" in err
    assert not out.exists()
    assert main(["calibrate-rig", src, "-o", str(out), "--frames", "0:300:10", "--quiet", "--force"]) == 0
    assert "warning: the fit is not a plausible" in capsys.readouterr().err and out.is_file()
    assert main(["calibrate-rig", src, "-o", str(out), "--frames", "0:300:10", "--quiet", "--force"]) == 2
    assert "exists (a rig of yours?)" in capsys.readouterr().err
    # every 30th: the optimiser tries baselines over 0.3 m on the way (they ended the fit as 'millimetres?')
    assert main(["calibrate-rig", src, "-o", str(tmp_path / "r30.json"), "--frames", "0:300:30", "--quiet"]) == 1
    assert "not a plausible RGB-D rig" in capsys.readouterr().err


def test_calibrate_rig_warns_on_a_registered_sequence(tmp_path, capsys):
    """TUM's depth is registered to color by the sensor driver: the fit barely beats identity and is warned."""
    from tests.conftest import shared_data

    src = shared_data("tum-fr1-rpy")
    assert main(["calibrate-rig", str(src), "-o", str(tmp_path / "rig.json"), "--frames", "0:358:12",
                 "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "most likely registered already" in err and "without --rig" in err


def test_fcn_method_uses_the_networks_depth(frame, tmp_path):
    """--method fcn: a depth->depth network's output is the completion (a tiny untrained one here: only
    shapes, the no-solve path and the wrong-network error are checked)."""
    torch = pytest.importorskip("torch")
    from depthfill.model.checkpoint import save_model
    from depthfill.model.config import ModelConfig
    from depthfill.model.nets import build_model

    d, _ = frame
    torch.manual_seed(0)
    cfg = ModelConfig(arch="compact", width=4, levels=2, native_width=32, inputs="depth", outputs=("depth",))
    fcn = save_model(tmp_path / "fcn.pt", build_model(cfg), cfg)
    assert main(["complete", "--color", str(d / "c.png"), "--depth", str(d / "d.png"), "--intrinsics",
                 "60,60,31.5,23.5", "-o", str(d / "f.png"), "--method", "fcn", "--model", str(fcn),
                 "--preserve-observed", "--json", str(d / "f.json")]) == 0
    out = read_depth(d / "f.png", scale=1000)
    raw = read_depth(d / "d.png", scale=1000)
    assert out.shape == (48, 64)
    np.testing.assert_allclose(out[raw > 0], raw[raw > 0], atol=1e-3)
    rec = json.loads((d / "f.json").read_text())
    assert rec["method"] == "fcn" and "solve" not in rec["timings_s"]
    color_net = save_model(tmp_path / "c.pt", build_model(ModelConfig(arch="compact", width=4, levels=2,
                                                                      native_width=32)), ModelConfig(
        arch="compact", width=4, levels=2, native_width=32))
    assert main(["complete", "--color", str(d / "c.png"), "--depth", str(d / "d.png"), "--intrinsics",
                 "60,60,31.5,23.5", "-o", str(d / "g.png"), "--method", "fcn", "--model", str(color_net)]) == 2
    assert not (d / "g.png").exists()


def test_folder_mode_adapt_sequence_saves_and_reuses_the_adapted_network(frame, tiny_model):
    import torch

    from depthfill.model.checkpoint import load_model

    d, _ = frame
    seq = pair_folder(d)
    out = d / "res"
    args = ["complete", "--input", str(seq), "--out", str(out), "--intrinsics", "60,60,31.5,23.5",
            "--model", str(tiny_model), "--adapt-sequence", "3", "--adapt-threshold", "0", "--workers", "1"]
    assert main(args) == 0
    adapted = out / "adapted-model.pt"
    model, _, meta = load_model(adapted)
    base, _, _ = load_model(tiny_model)
    assert meta["adapt_steps"] == 3 and meta["adapt_frames"] == 3 and meta["adapted_to"] == str(seq.resolve())
    assert any(not torch.equal(a, b) for a, b in zip(model.state_dict().values(), base.state_dict().values()))
    assert all((out / f"f{i}.depth.png").exists() for i in range(3))
    mtime = adapted.stat().st_mtime_ns
    (out / "f0.depth.png").unlink()  # resumed: the adapted network is reused, not fitted again
    assert main(args) == 0
    assert adapted.stat().st_mtime_ns == mtime and (out / "f0.depth.png").exists()


def test_folder_mode_adapt_sequence_then_each_frame(frame, tiny_model):
    """--adapt-sequence with --adapt: every frame adapted again, starting from the sequence-fitted network."""
    d, _ = frame
    seq = pair_folder(d)
    out = d / "res"
    assert main(["complete", "--input", str(seq), "--out", str(out), "--intrinsics", "60,60,31.5,23.5",
                 "--model", str(tiny_model), "--adapt-sequence", "3", "--adapt", "2", "--adapt-threshold", "0",
                 "--workers", "1", "--save", "json"]) == 0
    assert (out / "adapted-model.pt").exists()
    for i in range(3):
        net = json.loads((out / f"f{i}.json").read_text())["network"]
        assert net["adapted"] and net["adapt_steps"] == 2 and net["sequence_adapt_steps"] == 3, net
        assert net["checkpoint"] == "adapted-model.pt"


def test_folder_mode_adapt_sequence_leaves_a_network_that_knows_the_room(frame, tiny_model, capsys):
    d, _ = frame
    seq = pair_folder(d)
    out = d / "res"
    assert main(["complete", "--input", str(seq), "--out", str(out), "--intrinsics", "60,60,31.5,23.5",
                 "--model", str(tiny_model), "--adapt-sequence", "3", "--adapt-threshold", "179",
                 "--workers", "1"]) == 0
    assert "not adapted" in capsys.readouterr().out
    assert not (out / "adapted-model.pt").exists() and all((out / f"f{i}.depth.png").exists() for i in range(3))


@pytest.mark.parametrize("extra, match", [
    (["--method", "smooth"], "--method ours"),
    (["--adapt-sequence", "-1"], ">= 1"),
])
def test_adapt_sequence_bad_flags(frame, extra, match, capsys):
    d, _ = frame
    seq = pair_folder(d)
    rc = main(["complete", "--input", str(seq), "--out", str(d / "r"), "--intrinsics", "60,60,31.5,23.5",
               "--adapt-sequence", "3", *extra])
    assert rc != 0 and match in capsys.readouterr().err
    assert not (d / "r").exists()


def test_adapt_sequence_needs_a_folder(frame, capsys):
    d, _ = frame
    rc = main(["complete", "--color", str(d / "c.png"), "--depth", str(d / "d.png"), "--intrinsics",
               "60,60,31.5,23.5", "-o", str(d / "o.png"), "--adapt-sequence"])
    assert rc != 0 and "--input" in capsys.readouterr().err


def test_single_frame_does_not_load_the_compiled_kernels(frame, monkeypatch):
    """One frame through the CLI runs the solve's numpy path: no numba import or kernel load (~0.3 s)."""
    from depthfill.solve import _kernels

    monkeypatch.setattr(_kernels, "HAVE_NUMBA", True)
    monkeypatch.setattr(_kernels, "_COMPILED", {})
    d, _ = frame
    assert main(["complete", "--color", str(d / "c.png"), "--depth", str(d / "d.png"), "--intrinsics",
                 "60,60,31.5,23.5", "-o", str(d / "out_nokernels.png"), "--method", "smooth"]) == 0
    assert _kernels.HAVE_NUMBA is False and _kernels._COMPILED == {}


def test_nyu_raw_folder_reads_registers_and_writes_mm(tmp_path, capsys):
    from tests.conftest import shared_data

    base = shared_data("rgbd-samples") / "other_formats"
    seq = tmp_path / "bedroom_0001"
    seq.mkdir()
    (seq / "d-1294439283.372279-2428839145.pgm").write_bytes((base / "NYU_depth.pgm").read_bytes())
    (seq / "r-1294439283.380000-2429523497.ppm").write_bytes((base / "NYU_color.ppm").read_bytes())
    common = ["complete", "--input", str(seq), "--method", "smooth", "--workers", "1"]
    assert main([*common, "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert "rig nyu" in err and "warning" not in err  # the layout's encoding and rig, said once
    done = read_depth(tmp_path / "o" / "1294439283.372279-2428839145.depth.png", scale=1000)
    assert done.shape == (480, 640) and abs(float(np.median(done[45:471, 41:601])) - 3.27) < 0.15
    # --rig none: the depth camera's images as they are, with its intrinsics
    assert main([*common, "--out", str(tmp_path / "n"), "--rig", "none", "--save", "json"]) == 0
    assert "rig nyu" not in capsys.readouterr().err
    raw = read_depth(tmp_path / "n" / "1294439283.372279-2428839145.depth.png", scale=1000)
    assert raw.shape == (480, 640) and not np.array_equal(raw, done)
    record = json.loads((tmp_path / "n" / "1294439283.372279-2428839145.json").read_text())
    assert abs(record["intrinsics"]["fx"] - 582.62) < 0.01, record["intrinsics"]  # NYU's depth camera


def test_sun_rgbd_folder_each_frame_with_its_own_camera_and_size(frame, capsys):
    """Frames of two cameras and sizes in one SUN RGB-D tree: each completed with its intrinsics.txt, as one
    frame would be; the depth read as bit-rotated mm, written as linear mm."""
    import cv2

    from depthfill import complete, read_frame

    d, _ = frame
    root = d / "SUNRGBD"
    color = read_color(d / "c.png")
    raw = read_depth(d / "d.png", scale=1000)
    small_c = cv2.resize(color, (32, 24), interpolation=cv2.INTER_AREA)
    small_d = raw[::2, ::2]
    for sub, c, z, K in (("kv1/NYU0001", color, raw, (60, 60, 31.5, 23.5)),
                         ("xtion/F2", small_c, small_d, (30, 30, 15.75, 11.75))):
        f = root / sub
        (f / "image").mkdir(parents=True)
        (f / "depth").mkdir()
        write_color(f / "image" / "x.jpg", c)  # JPEG, as SUN ships its color
        _write_sun_png(f / "depth" / "x.png", z)
        (f / "intrinsics.txt").write_text(f"{K[0]} 0 {K[2]}\n0 {K[1]} {K[3]}\n0 0 1\n")
    assert main(["complete", "--input", str(root), "--out", str(d / "o"), "--method", "smooth", "--workers", "1"]) == 0
    for sub, K, shape in (("kv1/NYU0001", (60, 60, 31.5, 23.5), (48, 64)), ("xtion/F2", (30, 30, 15.75, 11.75),
                                                                          (24, 32))):
        got = read_depth(d / "o" / f"{sub.replace('/', '__')}.depth.png", scale=1000)
        c, z = read_frame(root / sub / "image" / "x.jpg", root / sub / "depth" / "x.png", depth_encoding="sun-rgbd")
        want = complete(c, z, K, method="smooth").depth
        assert got.shape == shape
        np.testing.assert_allclose(got, want, atol=1e-3)  # mm PNG rounding
    assert main(["complete", "--input", str(root), "--out", str(d / "a"), "--adapt-sequence", "3"]) == 2
    assert "many cameras" in capsys.readouterr().err


def test_max_range_outputs_describe_the_raw_depth_the_solve_used(frame, capsys):
    """Raw depth beyond --max-range is dropped from the solve: the JSON's hole fraction and the printed line count
    it as missing (the panel's raw tile shows it so too)."""
    d, depth = frame
    common = ["complete", "--color", str(d / "c.png"), "--depth", str(d / "d.png"), "--intrinsics", "60,60,31.5,23.5",
              "--method", "smooth"]
    assert main([*common, "-o", str(d / "a.png"), "--json", str(d / "a.json")]) == 0
    cut = float(np.median(depth))
    assert main([*common, "-o", str(d / "b.png"), "--json", str(d / "b.json"), "--max-range", f"{cut}"]) == 0
    raw = read_depth(d / "d.png", scale=1000)
    want = float(((raw == 0) | (raw > cut)).mean())
    assert json.loads((d / "b.json").read_text())["hole_fraction"] == pytest.approx(want)
    assert json.loads((d / "a.json").read_text())["hole_fraction"] == pytest.approx(float((raw == 0).mean()))
    assert f"{100 * want:.1f}% missing" in capsys.readouterr().out


def test_a_symlink_loop_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    assert main(["complete", "--input", str(tmp_path / "a"), "--out", str(tmp_path / "o"), "--method", "smooth"]) == 2
    err = capsys.readouterr().err
    assert "depthfill complete: error:" in err and "Symlink loop" in err and "Traceback" not in err


def test_the_librarys_option_checks_run_before_any_file_is_read(tmp_path, capsys):
    assert main(["complete", "--color", str(tmp_path / "none.png"), "--depth", str(tmp_path / "none2.png"),
                 "--camera", "tum", "-o", str(tmp_path / "o.png"), "--hole-tangent-scale", "2"]) == 2
    err = capsys.readouterr().err
    assert "--hole-tangent-scale" in err and "none.png" not in err


def test_depth_scale_on_a_float_depth_file_is_warned(tmp_path, capsys):
    from PIL import Image

    np.save(tmp_path / "d.npy", np.full((48, 64), 1.5, np.float32))
    Image.fromarray(np.zeros((48, 64, 3), np.uint8)).save(tmp_path / "c.png")
    args = ["complete", "--color", str(tmp_path / "c.png"), "--depth", str(tmp_path / "d.npy"), "--intrinsics",
            "60,60,31.5,23.5", "-o", str(tmp_path / "o.png"), "--method", "smooth"]
    assert main(args + ["--depth-scale", "5000"]) == 0
    assert "--depth-scale applies to integer depth files; d.npy holds float metres" in capsys.readouterr().err
    assert read_depth(tmp_path / "o.png", scale=5000)[0, 0] == pytest.approx(1.5)  # read as metres, written at 5000
    assert main(args) == 0
    assert "--depth-scale" not in capsys.readouterr().err


def test_calibrate_rig_reads_a_folder_without_poses(tmp_path, capsys):
    """It read only 7-Scenes (poses required, though the fit never uses them) and TUM folders: a user's own
    recording as NAME_color / NAME_depth pairs, with the depth camera's --camera, fits the same rig."""
    import shutil

    from depthfill.geometry.register import read_rig_json
    from tests.conftest import shared_data

    src, seq = shared_data("7scenes-redkitchen"), tmp_path / "mine"
    seq.mkdir()
    for i in range(0, 600, 30):
        shutil.copy(src / f"frame-{i:06d}.color.jpg", seq / f"f{i:06d}_color.jpg")
        shutil.copy(src / f"frame-{i:06d}.depth.png", seq / f"f{i:06d}_depth.png")
    assert main(["calibrate-rig", str(seq), "-o", str(tmp_path / "rig.json"), "--quiet"]) == 2
    assert "no camera intrinsics in this folder (layout pairs)" in capsys.readouterr().err
    assert main(["calibrate-rig", str(seq), "-o", str(tmp_path / "rig.json"), "--camera", "kinect-v1",
                 "--quiet"]) == 0
    rig = read_rig_json(tmp_path / "rig.json")
    assert 515 < rig.color.fx < 535 and 0.02 < -rig.color_from_depth[0, 3] < 0.03
