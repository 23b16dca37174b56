"""Sequence readers, and `depthfill make-dataset` end to end on tiny inputs."""
from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest

from depthfill.cli import main
from depthfill.data.build_fused import parse_frame_ranges
from depthfill.data.sequences import quaternion_pose, read_sequence
from depthfill.errors import InputError
from depthfill.io import write_color, write_depth
from tests.conftest import shared_data


def test_parse_frame_ranges():
    assert parse_frame_ranges("0-3,7", 10) == [0, 1, 2, 3, 7]
    assert parse_frame_ranges("0:10:4", 10) == [0, 4, 8]
    assert parse_frame_ranges(None, 3) == [0, 1, 2]
    with pytest.raises(InputError, match="out of range"):
        parse_frame_ranges("5-12", 10)
    with pytest.raises(InputError, match="expected"):
        parse_frame_ranges("a-b", 10)


def test_quaternion_pose():
    T = quaternion_pose([1, 2, 3], [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])  # 90 degrees about z
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])


def test_tum_layout(tmp_path):
    d = np.full((4, 5), 1.5, np.float32)
    (tmp_path / "depth").mkdir()
    (tmp_path / "rgb").mkdir()
    for ts in (1.00, 1.10):
        write_depth(tmp_path / "depth" / f"{ts:.6f}.png", d, scale=5000)
        write_color(tmp_path / "rgb" / f"{ts + 0.005:.6f}.png", np.zeros((4, 5, 3), np.uint8))
    (tmp_path / "depth.txt").write_text("# depth\n1.000000 depth/1.000000.png\n1.100000 depth/1.100000.png\n"
                                        "5.0 depth/missing.png\n")
    (tmp_path / "rgb.txt").write_text("1.005000 rgb/1.005000.png\n1.105000 rgb/1.105000.png\n")
    (tmp_path / "groundtruth.txt").write_text("# t tx ty tz qx qy qz qw\n1.001 0 0 0 0 0 0 1\n1.101 1 0 0 0 0 0 1\n")
    from depthfill.errors import InputWarning

    with pytest.warns(InputWarning) as record:
        seq = read_sequence(tmp_path)
    assert seq.layout == "tum" and len(seq) == 2  # the third depth frame has no pose nearby: said so
    assert any("depth frames left out: 1 have no color image" in str(w.message) for w in record)
    np.testing.assert_allclose(seq.depth(0), 1.5)
    np.testing.assert_allclose(seq.frames[1].pose[:3, 3], [1, 0, 0])
    assert seq.intrinsics.fx == 525.0 and any("PrimeSense defaults" in str(w.message) for w in record)
    (tmp_path / "camera-intrinsics.txt").write_text("517.3 0 318.6\n0 516.5 255.3\n0 0 1\n")   # the folder's own
    with pytest.warns(InputWarning, match="no color image"):
        assert read_sequence(tmp_path).intrinsics.fx == pytest.approx(517.3)


def test_unknown_layout(tmp_path):
    with pytest.raises(InputError, match="unknown sequence layout"):
        read_sequence(tmp_path)


@pytest.mark.data
def test_7scenes_reader():
    seq = read_sequence(shared_data("7scenes-redkitchen"))
    assert seq.layout == "7scenes" and len(seq) == 600
    assert seq.intrinsics.fx == 585.0 and seq.intrinsics.width == 640
    d = seq.depth(0)
    assert d.shape == (480, 640) and 0.04 < np.mean(d == 0) < 0.27  # the 4-27% holes per frame
    T = seq.frames[0].pose
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-3)  # stored to ~1e-4


def _fake_7scenes(root):
    """Three views of a box in a room, written in the 7-Scenes layout (depth = exact render, mm)."""
    pytest.importorskip("open3d")
    from depthfill.render.raycast import MeshRaycaster, look_at
    from depthfill.render.scene import box_mesh
    from depthfill.types import Intrinsics

    Vr, Fr, Nr = box_mesh((3.0, 3.0, 2.5), center=(0, 0, 1.25), inward=True)
    Vb, Fb, Nb = box_mesh((0.6, 0.8, 1.0), center=(0.2, 0.1, 0.5))
    c = MeshRaycaster(np.vstack([Vr, Vb]), np.vstack([Fr, Fb + len(Vr)]))
    K = Intrinsics(96.0, 96.0, 63.5, 47.5, 128, 96)
    root.mkdir()
    (root / "camera-intrinsics.txt").write_text("96 0 63.5\n0 96 47.5\n0 0 1\n")
    for i, eye in enumerate(([1.2, -1.1, 1.4], [1.3, 0.9, 1.5], [-0.6, -1.3, 1.2])):
        T = look_at(eye, [0.2, 0.1, 0.5])
        d = c.render(K, T).depth
        if i == 0:
            d[40:56, 56:72] = 0  # a raw hole on the box, which the other two views see
        write_depth(root / f"frame-{i:06d}.depth.png", d, scale=1000)
        write_color(root / f"frame-{i:06d}.color.png", np.full((96, 128, 3), 100, np.uint8))
        np.savetxt(root / f"frame-{i:06d}.pose.txt", T)


def test_make_dataset_fuse_end_to_end(tmp_path):
    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    out = tmp_path / "out"
    rc = main(["make-dataset", "fuse", str(seq), str(out), "--size", "128x96", "--voxel", "0.02",
               "--val-frames", "2", "--min-frames", "1", "--quiet", "--trunc", "6"])
    assert rc == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["options"]["trunc_voxels"] == 6.0
    assert m["splits"] == {"train": 2, "val": 1} and m["intrinsics"]["width"] == 128
    assert m["intrinsics"]["cx"] == pytest.approx(63.5)
    st = m["stats"]
    assert st["median_abs_dstar_minus_raw_m"] < 0.005  # 2 cm voxels
    assert st["fill_fraction_of_raw_missing"] > 0.9  # the hole in frame 0 is seen by the other views
    assert (out / "mesh.ply").is_file()
    from depthfill.data.dataset import DepthCompletionDataset

    item = DepthCompletionDataset(out, "train", as_tensors=False)[0]  # frame 0
    assert item["unobserved"].sum() > 200 and item["boundary"].max() >= 1


def test_make_dataset_bad_input(tmp_path, capsys):
    assert main(["make-dataset", "fuse", str(tmp_path / "nope"), str(tmp_path / "o")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert main(["make-dataset", "synth", str(tmp_path / "o"), "--scenes", "1", "--views-per-scene", "1",
                 "--seed", "0", "--size", "320by256"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
    assert main(["make-dataset", "synth", str(tmp_path / "o"), "--scenes", "1", "--views-per-scene", "1",
                 "--seed", "0", "--sensor", "kinect-v9"]) == 2
    assert "--sensor" in capsys.readouterr().err
    (tmp_path / "seq").mkdir()
    assert main(["make-dataset", "fuse", str(tmp_path / "seq"), str(tmp_path / "o"), "--trunc", "0.5"]) == 2
    assert "--trunc" in capsys.readouterr().err


def _digest(root):
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def test_make_dataset_synth_is_deterministic(tmp_path):
    pytest.importorskip("open3d")
    args = ["--scenes", "2", "--views-per-scene", "2", "--seed", "11", "--size", "64x48", "--val-scenes", "1",
            "--quiet"]
    assert main(["make-dataset", "synth", str(tmp_path / "a"), "--workers", "1", *args]) == 0
    assert main(["make-dataset", "synth", str(tmp_path / "b"), "--workers", "2", *args]) == 0
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")  # same seed, same bytes, whatever the workers
    m = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert m["splits"] == {"train": 2, "val": 2} and m["seeds"]["master"] == 11
    assert main(["make-dataset", "synth", str(tmp_path / "c"), "--workers", "1", *args[:5], "12", *args[6:]]) == 0
    assert _digest(tmp_path / "a") != _digest(tmp_path / "c")
    # an interrupted run (one scene's files lost, no manifest) resumed gives the same bytes
    for p in (tmp_path / "b").rglob("s00001_*"):
        p.unlink()
    (tmp_path / "b" / "manifest.json").unlink()
    assert main(["make-dataset", "synth", str(tmp_path / "b"), "--workers", "1", "--resume", *args]) == 0
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")


def test_make_dataset_fuse_with_a_rig_renders_in_the_color_camera(tmp_path):
    """An unregistered sensor: outputs are in the color camera (its intrinsics and pose), and the raw depth
    registered into it agrees with the rendering there."""
    from depthfill.data.dataset import DepthCompletionDataset
    from depthfill.geometry.register import Rig, write_rig_json
    from depthfill.render.raycast import MeshRaycaster, look_at
    from depthfill.render.scene import box_mesh
    from depthfill.types import Intrinsics

    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    T = np.eye(4)
    T[0, 3] = -0.05
    Kd = Intrinsics(96.0, 96.0, 63.5, 47.5, 128, 96)
    Kc = Intrinsics(86.0, 87.0, 64.0, 47.0, 128, 96)
    write_rig_json(tmp_path / "rig.json", Rig(Kd, Kc, T, "test"))
    out = tmp_path / "out"
    assert main(["make-dataset", "fuse", str(seq), str(out), "--size", "128x96", "--voxel", "0.02",
                 "--min-frames", "1", "--quiet", "--rig", str(tmp_path / "rig.json"), "--crop", "8,6,112,84"]) == 0
    m = json.loads((out / "manifest.json").read_text())
    # crop (8, 6, 112, 84) of the color camera, then resized to 128x96: x 8/7, principal point moved with it
    assert m["intrinsics"]["fx"] == pytest.approx(86.0 * 128 / 112) and m["source"]["rig"]["name"] == "test"
    assert m["intrinsics"]["cx"] == pytest.approx((64.0 - 8 + 0.5) * 128 / 112 - 0.5)
    assert m["options"]["crop"] == [8, 6, 112, 84]
    item = DepthCompletionDataset(out, "train", as_tensors=False)[1]
    # the exact scene seen from the color camera of frame 1
    Vr, Fr, _ = box_mesh((3.0, 3.0, 2.5), center=(0, 0, 1.25), inward=True)
    Vb, Fb, _ = box_mesh((0.6, 0.8, 1.0), center=(0.2, 0.1, 0.5))
    caster = MeshRaycaster(np.vstack([Vr, Vb]), np.vstack([Fr, Fb + len(Vr)]))
    pose_c = look_at([1.3, 0.9, 1.5], [0.2, 0.1, 0.5]) @ np.linalg.inv(T)
    exact = caster.render(Intrinsics(**m["intrinsics"]), pose_c).depth
    dstar, raw = item["depth"][..., 0] if item["depth"].ndim == 3 else item["depth"], item["depth_raw"]
    raw = raw[..., 0] if raw.ndim == 3 else raw
    both = (dstar > 0) & (exact > 0)
    assert np.median(np.abs(dstar[both] - exact[both])) < 0.01
    obs = (raw > 0) & (exact > 0)
    assert obs.mean() > 0.5 and np.median(np.abs(raw[obs] - exact[obs])) < 0.01  # nearest-resampled x 8/7
    assert np.any(raw == 0)  # the parallax shadow beside the box: the color camera sees what the depth camera cannot


def test_crop_rig_is_the_common_view_box_of_the_rig(tmp_path, capsys):
    """crop= takes one type, a box: "rig" is the CLI's word for common_view_crop(rig), resolved at the edge."""
    from depthfill.data.build_fused import build_fused_dataset
    from depthfill.geometry.register import Rig, common_view_crop, load_rig, write_rig_json
    from depthfill.types import Intrinsics

    assert common_view_crop("7scenes") == load_rig("7scenes").common_view == (32, 28, 560, 420)
    Kd = Intrinsics(96.0, 96.0, 63.5, 47.5, 128, 96)
    Kc = Intrinsics(86.0, 87.0, 64.0, 47.0, 128, 96)
    T = np.eye(4)
    T[0, 3] = -0.05
    with pytest.raises(InputError, match="common_view"):
        common_view_crop(Rig(Kd, Kc, T, "no-view"))
    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    with pytest.raises(InputError, match="box"):  # the string of the CLI is not an API value
        build_fused_dataset(read_sequence(seq), tmp_path / "o", crop="rig", progress=False)
    write_rig_json(tmp_path / "rig.json", Rig(Kd, Kc, T, "test", common_view=(8, 6, 112, 84)))
    out = tmp_path / "out"
    assert main(["make-dataset", "fuse", str(seq), str(out), "--size", "128x96", "--voxel", "0.02",
                 "--min-frames", "1", "--quiet", "--rig", str(tmp_path / "rig.json"), "--crop", "rig"]) == 0
    assert json.loads((out / "manifest.json").read_text())["options"]["crop"] == [8, 6, 112, 84]
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "o2"), "--quiet", "--crop", "rig"]) == 2
    assert "--crop rig needs --rig" in capsys.readouterr().err


def test_render_offset_to_raw_finds_a_known_shift():
    from depthfill.data.build_fused import render_offset_to_raw

    rendered = np.full((60, 80), 3.0, np.float32)
    rendered[20:40, 25:50] = 1.5                       # a near box in front of a wall
    raw = np.roll(np.roll(rendered, 2, axis=1), -1, axis=0)   # the sensor saw it 2 px right, 1 px up
    raw[5:10, 5:10] = 0.0                              # and has a hole
    dx, dy, before, after = render_offset_to_raw(rendered, raw)
    assert (dx, dy) == (2.0, -1.0)
    assert after == 1.0 and before < 0.8
    assert render_offset_to_raw(rendered, raw, max_shift=1.0)[:2] != (2.0, -1.0)   # out of range
    flat = np.full((60, 80), 2.0, np.float32)           # no depth edges: no evidence, no shift
    dx, dy, before, after = render_offset_to_raw(flat, flat)
    assert (dx, dy) == (0.0, 0.0) and np.isnan(before) and np.isnan(after)


def test_make_dataset_fuse_align_render_keeps_exact_poses(tmp_path):
    """With exact poses the render already matches the raw depth: --align-render must not move it."""
    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    out = tmp_path / "out"
    assert main(["make-dataset", "fuse", str(seq), str(out), "--size", "128x96", "--voxel", "0.02",
                 "--min-frames", "1", "--quiet", "--align-render"]) == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["options"]["align_render"] is True
    shifts = np.array([s["render_shift_px"] for s in m["samples"]])
    assert shifts.shape == (3, 2) and np.abs(shifts).max() <= 0.5
    before, after = m["stats"]["edge_agreement_before_after"]
    assert after >= before


@pytest.mark.parametrize("name, n, K", [("tum-fr1-rpy", 358, (517.3, 516.5, 318.6, 255.3)),
                                        ("tum-fr3-cabinet", 58, (535.4, 539.2, 320.1, 247.6))])
def test_tum_rooms_in_the_frame_layout(name, n, K):
    """The two TUM rooms ship in the 7-Scenes frame layout: millimetre depth registered to color, their own
    camera-intrinsics.txt (not the 7-Scenes default), camera-to-world poses."""
    seq = read_sequence(shared_data(name))
    assert seq.layout == "7scenes" and len(seq) == n
    assert (seq.intrinsics.fx, seq.intrinsics.fy, seq.intrinsics.cx, seq.intrinsics.cy) == pytest.approx(K)
    d = seq.depth(0)
    assert d.shape == (480, 640) and d.dtype == np.float32
    assert 0.3 < np.median(d[d > 0]) < 4.0  # metres (mm / 1000), not TUM's 5000/m
    assert seq.color(0).shape == (480, 640, 3)
    T = seq.frames[0].pose
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6)


def test_make_dataset_refuses_a_non_empty_folder_and_overwrite_replaces_a_dataset(tmp_path, capsys):
    """A second build into a dataset's folder would leave the first one's files beside the new manifest: refused
    unless --overwrite, which replaces a depthfill dataset (never another folder's files); a failed build removes
    the folder it created."""
    pytest.importorskip("open3d")
    args = ["--views-per-scene", "1", "--size", "64x48", "--workers", "1", "--quiet"]
    out = tmp_path / "st"
    assert main(["make-dataset", "synth", str(out), "--scenes", "3", "--seed", "0", *args]) == 0
    first = sorted(p.name for p in (out / "color").iterdir())
    assert main(["make-dataset", "synth", str(out), "--scenes", "2", "--seed", "1", *args]) == 2
    assert "is not empty (a depthfill dataset): --overwrite" in capsys.readouterr().err
    assert sorted(p.name for p in (out / "color").iterdir()) == first  # untouched
    assert main(["make-dataset", "synth", str(out), "--scenes", "2", "--seed", "1", "--overwrite", *args]) == 0
    assert len(list((out / "color").iterdir())) == 2 and json.loads((out / "manifest.json").read_text())[
        "seeds"]["master"] == 1  # no file of the first build is left
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    assert main(["make-dataset", "synth", str(other), "--scenes", "1", "--seed", "0", "--overwrite", *args]) == 2
    assert "not a depthfill dataset" in capsys.readouterr().err and (other / "notes.txt").read_text() == "keep"
    (other / "manifest.json").write_text('{"name": "my-web-app"}')  # a manifest.json, but not a dataset's
    assert main(["make-dataset", "synth", str(other), "--scenes", "1", "--seed", "0", "--overwrite", *args]) == 2
    assert "not a depthfill dataset" in capsys.readouterr().err and (other / "notes.txt").read_text() == "keep"
    (out / "notes.txt").write_text("mine")  # a dataset with the user's files beside it: not deleted with it
    assert main(["make-dataset", "synth", str(out), "--scenes", "2", "--seed", "2", "--overwrite", *args]) == 2
    assert "also holds notes.txt" in capsys.readouterr().err and (out / "notes.txt").read_text() == "mine"
    # --resume into a folder of other files (no build.json) is refused, not mixed into them
    assert main(["make-dataset", "synth", str(other), "--scenes", "1", "--seed", "0", "--resume", *args]) == 2
    assert "holds files of no interrupted synth build" in capsys.readouterr().err
    assert sorted(p.name for p in other.iterdir()) == ["manifest.json", "notes.txt"]
    _fake_7scenes(tmp_path / "seq")  # one frame fused where a surface needs two: said so, no folder left behind
    assert main(["make-dataset", "fuse", str(tmp_path / "seq"), str(tmp_path / "one"), "--frames", "0",
                 "--size", "128x96", "--quiet"]) == 2
    assert "--min-frames" in capsys.readouterr().err and not (tmp_path / "one").exists()


def test_parse_frame_ranges_refuses_empty_reversed_and_overlong_ranges():
    for text, match in (("", "empty frame range"), ("50:5", "selects no frame"), ("5:50:0", "step"),
                        ("10-5", "5 < 10"), ("0:10000", "reaches past"), ("-3:5", "reaches past")):
        with pytest.raises(InputError, match=match):
            parse_frame_ranges(text, 60)
    assert parse_frame_ranges("0:60:20", 60) == [0, 20, 40] and parse_frame_ranges("all", 3) == [0, 1, 2]


def test_a_failed_overwrite_keeps_the_old_dataset_and_no_build_leaves_a_partial_one(tmp_path, capsys):
    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    out = tmp_path / "out"
    args = ["--size", "128x96", "--voxel", "0.02", "--min-frames", "1", "--quiet"]
    assert main(["make-dataset", "fuse", str(seq), str(out), *args]) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    # a typo'd frame range with --overwrite used to delete the finished dataset before the range was read
    assert main(["make-dataset", "fuse", str(seq), str(out), "--frames", "7", "--overwrite", *args]) == 2
    assert "out of range" in capsys.readouterr().err
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert not list(tmp_path.glob(".out.partial-*"))   # nor a staging folder
    # val frames outside --frames were dropped without a word
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "v"), "--frames", "0-1", "--val-frames", "2",
                 *args]) == 2
    assert "not among the frames written" in capsys.readouterr().err and not (tmp_path / "v").exists()
    # an output folder holding the input would be replaced with it
    inner = out / "myseq"
    _fake_7scenes(inner)
    assert main(["make-dataset", "fuse", str(inner), str(out), "--overwrite", *args]) == 2
    assert "lies inside the output folder" in capsys.readouterr().err and (inner / "frame-000000.pose.txt").is_file()
    # --resume on a complete dataset: nothing to do
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "r"), *args]) == 0
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "r"), "--resume", *args]) == 0
    assert "complete already" in capsys.readouterr().err


def test_fuse_warns_of_frames_it_leaves_out(tmp_path, capsys):
    from depthfill.errors import InputWarning

    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    (seq / "frame-000001.depth.png").unlink()                       # its color and pose stay: left out, said so
    with pytest.warns(InputWarning, match="1 frame.s. have no depth file .* frame-000001"):
        assert len(read_sequence(seq)) == 2
    write_depth(seq / "frame-000001.depth.png", np.zeros((96, 128), np.float32), scale=1000)   # a dropout
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "out"), "--size", "128x96", "--voxel",
                 "0.02", "--min-frames", "1", "--quiet"]) == 0
    assert ("warning: 1 depth frame(s) without any observed pixel within depth_max (4 m) were not fused (first: "
            "frame-000001.depth.png)" in capsys.readouterr().err)
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert m["stats"]["frames_fused"] == 2 and m["stats"]["frames_written"] == 3
    # a frame seeing only what lies beyond depth_max (out of a window) is left out the same way (it was an Open3D
    # traceback that ended the build)
    write_depth(seq / "frame-000001.depth.png", np.full((96, 128), 6.0, np.float32), scale=1000)
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "out2"), "--size", "128x96", "--voxel",
                 "0.02", "--min-frames", "1", "--quiet"]) == 0
    assert "1 depth frame(s) without any observed pixel within depth_max" in capsys.readouterr().err


def test_synth_resume_refuses_other_arguments_and_far_depths_are_written_as_missing(tmp_path, capsys):
    pytest.importorskip("open3d")
    args = ["--scenes", "2", "--views-per-scene", "1", "--seed", "3", "--workers", "1", "--quiet"]
    out = tmp_path / "s"
    assert main(["make-dataset", "synth", str(out), "--size", "64x48", *args]) == 0
    (out / "manifest.json").unlink()                                  # as if interrupted
    assert main(["make-dataset", "synth", str(out), "--size", "96x64", "--resume", *args]) == 2
    assert "started with other arguments: size [64, 48], now [96, 64]" in capsys.readouterr().err
    assert main(["make-dataset", "synth", str(out), "--size", "64x48", "--resume", *args]) == 0
    assert main(["make-dataset", "synth", str(tmp_path / "n"), "--size", "64x48", "--scenes", "1",
                 "--views-per-scene", "1", "--seed", "-1"]) == 2
    assert "--seed must be >= 0" in capsys.readouterr().err and not (tmp_path / "n").exists()
    from depthfill.data.format import MAX_DEPTH_M, read_sample, write_sample

    depth = np.full((4, 5), 2.0, np.float32)
    depth[0, 0] = 17.0                                                 # beyond the 16-bit files' 16.38 m
    normals = np.zeros((4, 5, 3), np.float32)
    normals[..., 2] = -1
    write_sample(tmp_path / "w", "a", color=np.zeros((4, 5, 3), np.uint8), raw=depth, depth=depth,
                 normals=normals, boundary=np.zeros((4, 5), np.uint8), color_ext="png")
    s = read_sample(tmp_path / "w", "a", color_ext="png")
    assert MAX_DEPTH_M == 65534 / 4000  # the uint16 files at 4000 per metre (65535: missing)
    assert s["depth"][0, 0] == 0 and s["depth_raw"][0, 0] == 0 and s["depth"][1, 1] == 2.0
    assert np.all(s["normals"][0, 0] == 0)


def test_make_dataset_without_open3d_says_which_extra_in_one_line(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "open3d", None)      # import open3d raises ImportError
    out = tmp_path / "s"
    assert main(["make-dataset", "synth", str(out), "--scenes", "1", "--views-per-scene", "1", "--seed", "0",
                 "--size", "64x48", "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'depthfill[render]'" in err and "Traceback" not in err and not out.exists()


def test_fuse_refuses_or_warns_of_a_dataset_that_would_be_wrong(tmp_path, capsys):
    """Wrong pose conventions, mirrored poses and impossible intrinsics gave a dataset (rc 0) without a word."""
    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    args = ["--size", "128x96", "--voxel", "0.02", "--min-frames", "1", "--quiet", "--trunc", "6"]
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "ok"), *args]) == 0
    err = capsys.readouterr().err
    assert "likely wrong" not in err and "aspect ratio" not in err
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "sq"), *args[2:], "--size", "96x96"]) == 0
    assert "--size 96x96 has another aspect ratio than the 128x96 images" in capsys.readouterr().err
    w2c = tmp_path / "w2c"  # world-to-camera poses where camera-to-world are read
    shutil.copytree(seq, w2c)
    for p in w2c.glob("*.pose.txt"):
        np.savetxt(p, np.linalg.inv(np.loadtxt(p)))
    assert main(["make-dataset", "fuse", str(w2c), str(tmp_path / "o_w2c"), *args]) == 0
    assert "the dataset is likely wrong" in capsys.readouterr().err
    mirror = tmp_path / "mirror"
    shutil.copytree(seq, mirror)
    p = mirror / "frame-000001.pose.txt"
    np.savetxt(p, np.loadtxt(p) @ np.diag([1.0, -1.0, 1.0, 1.0]))
    assert main(["make-dataset", "fuse", str(mirror), str(tmp_path / "o_mirror"), *args]) == 2
    err = capsys.readouterr().err
    assert "frame-000001.pose.txt mirrors (its rotation's determinant is -1)" in err  # named by its file
    for name, K in (("norm", "0.75 0 0.5\n0 0.75 0.5\n0 0 1\n"), ("off", "96 0 300\n0 96 47.5\n0 0 1\n")):
        bad = tmp_path / name
        shutil.copytree(seq, bad)
        (bad / "camera-intrinsics.txt").write_text(K)
        assert main(["make-dataset", "fuse", str(bad), str(tmp_path / f"o_{name}"), *args]) == 2
        err = capsys.readouterr().err
        assert ("normalized intrinsics?" in err) if name == "norm" else ("principal point outside" in err)
        assert not (tmp_path / f"o_{name}").exists()


def test_frames_numbered_without_padding_keep_their_order(tmp_path):
    """frame-10 was sorted before frame-2, so --val-frames took frames from the middle of a sequence."""
    from depthfill.io.layouts import seven_scenes_files

    root = tmp_path / "seq"
    root.mkdir()
    for i in (0, 1, 2, 10, 11):
        write_depth(root / f"frame-{i}.depth.png", np.ones((4, 4), np.float32), scale=1000)
    assert [stem for stem, _, _ in seven_scenes_files(root)] == [f"frame-{i}" for i in (0, 1, 2, 10, 11)]


def test_fuse_warns_of_another_depth_scale_and_takes_depth_scale(tmp_path, capsys):
    """TUM-style millimetres x 5 in a 7-Scenes folder ended in an Open3D traceback; fuse had no --depth-scale."""
    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    for p in seq.glob("*.depth.png"):
        from depthfill.io import read_depth

        write_depth(p, read_depth(p, scale=1000) * 5, scale=1000)  # stored: mm x 5
    args = ["--size", "128x96", "--voxel", "0.02", "--min-frames", "1", "--quiet", "--trunc", "6"]
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "a"), *args]) == 2
    err = capsys.readouterr().err
    assert "multiples of 5" in err and "--depth-scale 5000" in err and "Traceback" not in err
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "b"), "--depth-scale", "5000", *args]) == 0
    assert "multiples of 5" not in capsys.readouterr().err
    m = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert m["stats"]["median_abs_dstar_minus_raw_m"] < 0.01


def test_fuse_resume_refuses_a_build_of_other_settings(tmp_path, capsys):
    """--resume with another --size or --voxel said 'complete already' and kept the old build (a multi-sequence
    resume mixed datasets of two settings)."""
    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    args = ["--voxel", "0.02", "--min-frames", "1", "--quiet", "--trunc", "6"]
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "r"), "--size", "128x96", *args]) == 0
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "r"), "--size", "128x96", "--resume", *args]) == 0
    assert "complete already" in capsys.readouterr().err
    assert main(["make-dataset", "fuse", str(seq), str(tmp_path / "r"), "--size", "64x48", "--resume", *args]) == 2
    assert "built with other settings: size [128, 96] (now [64, 48])" in capsys.readouterr().err


def test_a_7scenes_folder_without_intrinsics_says_which_are_used(tmp_path):
    from depthfill.errors import InputWarning

    seq = tmp_path / "seq"
    _fake_7scenes(seq)
    (seq / "camera-intrinsics.txt").unlink()
    with pytest.warns(InputWarning, match="no camera-intrinsics.txt: 7-Scenes' Kinect v1 values fx = fy = 585"):
        read_sequence(seq)


def test_a_size_train_cannot_take_as_it_is_is_said_at_build_time(capsys):
    """--size 160x120 built a dataset that `depthfill train` refused at its first step (120 is not a multiple of 16):
    said when building, with sizes of the same aspect that train as they are."""
    from depthfill.commands.make_dataset import _warn_untrainable_size

    _warn_untrainable_size((160, 120))
    assert "sizes of its aspect ratio that train as they are: 128x96, 192x144" in capsys.readouterr().err
    _warn_untrainable_size((320, 240))
    assert capsys.readouterr().err == ""
