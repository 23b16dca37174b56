"""Folder layouts: TUM and 7-Scenes are parsed once (io/layouts.py) and ``complete --input`` (detect_layout)
and the posed-sequence readers (data/sequences.py) see the same frames, names, intrinsics and missing-depth value."""
from __future__ import annotations

import numpy as np
import pytest

from depthfill import InputError
from depthfill.data.sequences import read_7scenes, read_tum
from depthfill.geometry import fit_intrinsics
from depthfill.io import CAMERA_PRESETS, write_color, write_depth
from depthfill.io.layouts import (TUM_MAX_DT, detect_layout, nearest_in_time, read_tum_list, seven_scenes_files,
                                  seven_scenes_intrinsics)


def test_read_tum_list_skips_comments_and_names_bad_lines(tmp_path):
    f = tmp_path / "rgb.txt"
    f.write_text("# color images\n  # an indented comment\n\n1.0 rgb/1.png\n2.5 rgb/2.png extra\n")
    assert read_tum_list(f) == [(1.0, ["rgb/1.png"]), (2.5, ["rgb/2.png", "extra"])]
    f.write_text("1.0 rgb/1.png\nnan rgb/2.png\n")
    with pytest.raises(InputError, match=r"rgb.txt:2: malformed line"):
        read_tum_list(f)
    g = tmp_path / "groundtruth.txt"
    g.write_text("1.0 0 0 0 0 0 0 1\n2.0 0 0 x 0 0 0 1\n")
    with pytest.raises(InputError, match=r"groundtruth.txt:2: malformed line .*TIMESTAMP NUMBER"):
        read_tum_list(g, fields=7, numbers=True)
    g.write_text("1.0 0 0 0\n")
    with pytest.raises(InputError, match=r"groundtruth.txt:1: malformed line"):
        read_tum_list(g, fields=7, numbers=True)
    with pytest.raises(InputError, match="unreadable TUM list"):
        read_tum_list(tmp_path / "missing.txt")


def test_nearest_in_time():
    t = [1.0, 1.1, 1.2]
    assert nearest_in_time(t, 1.104) == 1
    assert nearest_in_time(t, 1.23) is None  # 0.03 s from the nearest
    assert nearest_in_time([10.0], 10.5, max_dt=0.5) == 0  # inclusive
    assert nearest_in_time([10.0], 10.75, max_dt=0.5) is None
    assert nearest_in_time([], 1.0) is None
    assert TUM_MAX_DT == 0.02


def _tum_folder(root):
    """Depth at 1.00, 1.10, 1.20, 1.30; color 5, 15, 25 and 0 ms later; poses near all but 1.30."""
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    d = np.full((4, 5), 1.5, np.float32)
    rgb, dep = [], []
    for t, dt in ((1.00, 0.005), (1.10, 0.015), (1.20, 0.025), (1.30, 0.0)):
        write_depth(root / "depth" / f"{t:.6f}.png", d, scale=5000)
        write_color(root / "rgb" / f"{t + dt:.6f}.png", np.zeros((4, 5, 3), np.uint8))
        dep.append(f"{t:.6f} depth/{t:.6f}.png")
        rgb.append(f"{t + dt:.6f} rgb/{t + dt:.6f}.png")
    (root / "depth.txt").write_text("# depth\n" + "\n".join(dep) + "\n")
    (root / "rgb.txt").write_text("\n".join(rgb) + "\n")
    (root / "groundtruth.txt").write_text("# t tx ty tz qx qy qz qw\n1.001 0 0 0 0 0 0 1\n1.101 1 0 0 0 0 0 1\n"
                                          "1.201 2 0 0 0 0 0 1\n")
    return root


def test_tum_one_rule_for_folders_and_sequences(tmp_path):
    root = _tum_folder(tmp_path / "tum")
    layout = detect_layout(root)
    assert layout.layout == "tum" and layout.depth_scale == 5000 and layout.intrinsics == CAMERA_PRESETS["tum"]
    # 1.20 has no color within 0.02 s; 1.30 has a color image but no pose (only the sequence needs one)
    assert [f.name for f in layout.frames] == ["1.000000", "1.100000", "1.300000"]
    from depthfill.errors import InputWarning

    with pytest.warns(InputWarning, match="left out: 1 have no color image .* and 1 have no ground-truth pose"):
        seq = read_tum(root)
    assert [f.name for f in seq.frames] == ["1.000000", "1.100000"]
    by_name = {f.name: f for f in layout.frames}
    for f in seq.frames:
        assert (f.color_path, f.depth_path) == (by_name[f.name].color, by_name[f.name].depth)
    np.testing.assert_allclose(seq.frames[1].pose[:3, 3], [1, 0, 0])
    assert seq.depth_scale == layout.depth_scale and seq.intrinsics == layout.intrinsics


def test_tum_sequence_with_a_malformed_groundtruth_is_an_input_error(tmp_path):
    """Regression: data/sequences.py parsed groundtruth.txt with float() unguarded (a ValueError)."""
    root = _tum_folder(tmp_path / "tum")
    (root / "groundtruth.txt").write_text("1.001 0 0 0 0 0 0 1\n1.101 one 0 0 0 0 0 1\n")
    with pytest.raises(InputError, match=r"groundtruth.txt:2: malformed line"):
        read_tum(root)
    (root / "groundtruth.txt").write_text("1.001 0 0 0 0 0 0 1\n")
    (root / "rgb.txt").write_text("1.0\n")
    with pytest.raises(InputError, match=r"rgb.txt:1: malformed line"):
        read_tum(root)


def _seven_scenes(root, size=(128, 96), *, txt=True, lacking_color=False):
    w, h = size
    root.mkdir()
    if txt:
        (root / "camera-intrinsics.txt").write_text("96 0 63.5\n0 96 47.5\n0 0 1\n")
    for i in range(3):
        write_depth(root / f"frame-{i:06d}.depth.png", np.full((h, w), 2.0, np.float32), scale=1000)
        if not (lacking_color and i == 1):
            ext = ".png" if i != 2 else ".jpg"
            write_color(root / f"frame-{i:06d}.color{ext}", np.full((h, w, 3), 100, np.uint8))
        np.savetxt(root / f"frame-{i:06d}.pose.txt", np.eye(4))
    return root


def test_7scenes_one_rule_for_folders_and_sequences(tmp_path):
    root = _seven_scenes(tmp_path / "s")
    layout, seq = detect_layout(root), read_7scenes(root)
    assert [f.name for f in layout.frames] == [f.name for f in seq.frames] == [f"frame-{i:06d}" for i in range(3)]
    assert [(f.color, f.depth) for f in layout.frames] == [(f.color_path, f.depth_path) for f in seq.frames]
    assert seq.frames[2].color_path.suffix == ".jpg"
    # camera-intrinsics.txt holds the folder's own intrinsics (128x96 here): neither reader rescales them
    assert fit_intrinsics(layout.intrinsics, 128, 96) == seq.intrinsics
    assert (seq.intrinsics.fx, seq.intrinsics.width) == (96.0, 128)
    assert layout.invalid_value == seq.invalid_value == 65535
    assert layout.depth_scale == seq.depth_scale == 1000


def test_7scenes_default_intrinsics_are_the_kinect_fitted_to_the_images(tmp_path):
    root = _seven_scenes(tmp_path / "s", (320, 240), txt=False)
    assert seven_scenes_intrinsics(root) == CAMERA_PRESETS["kinect-v1"]
    seq = read_7scenes(root)
    assert seq.intrinsics == fit_intrinsics(detect_layout(root).intrinsics, 320, 240)
    assert seq.intrinsics.fx == pytest.approx(292.5)
    with pytest.raises(InputError, match="another aspect ratio"):
        read_7scenes(_seven_scenes(tmp_path / "wide", (320, 180), txt=False))


def test_7scenes_frame_without_color_skipped_by_folders_refused_by_sequences(tmp_path):
    root = _seven_scenes(tmp_path / "s", lacking_color=True)
    assert [c is None for _, c, _ in seven_scenes_files(root)] == [False, True, False]
    assert [f.name for f in detect_layout(root).frames] == ["frame-000000", "frame-000002"]
    with pytest.raises(InputError, match="frame-000001 lacks its color image"):
        read_7scenes(root)



def test_nyu_raw_dump_pairs_each_depth_with_the_nearest_color_in_time(tmp_path):
    from depthfill.io.layouts import NYU_MAX_DT, detect_layout, nyu_frames

    names = ["d-1294439283.372279-2428839145.pgm",
             "r-1294439283.360000-2429523497.ppm",            # 12 ms before the first depth: nearer than
             "r-1294439283.390000-2429600000.ppm",            # this one, 18 ms after it
             "d-1294439283.405000-2428900000.pgm",            # 15 ms before the second color
             "d-1294439284.000000-2429000000.pgm",            # 0.61 s from any color: a dropped color frame
             "a-1294439283.372000-2428839100.dump", "INDEX.txt", "r-notatime-1.ppm"]
    for n in names:
        (tmp_path / n).write_bytes(b"")
    frames = nyu_frames(tmp_path)
    assert [(f.name, f.color.name) for f in frames] == [
        ("1294439283.372279-2428839145", "r-1294439283.360000-2429523497.ppm"),
        ("1294439283.405000-2428900000", "r-1294439283.390000-2429600000.ppm")]
    assert frames[0].timestamp == 1294439283.372279 and NYU_MAX_DT < 0.61
    layout = detect_layout(tmp_path)
    assert (layout.layout, layout.encoding, layout.rig, len(layout.frames)) == ("nyu", "nyu-raw", "nyu", 2)


def _sun_frame(d, name, K_text, *, depth=True):
    (d / "image").mkdir(parents=True)
    (d / "depth").mkdir()
    (d / "image" / f"{name}.jpg").write_bytes(b"")
    if depth:
        (d / "depth" / f"{name}.png").write_bytes(b"")
    (d / "intrinsics.txt").write_text(K_text)


def test_sun_rgbd_tree_lists_every_frame_folder_with_its_own_camera(tmp_path):
    from depthfill.io.layouts import sun_rgbd_frames

    root = tmp_path / "SUNRGBD"
    _sun_frame(root / "kv1" / "NYUdata" / "NYU0001", "NYU0001",
               "518.857901 0 284.582449\n0 519.469611 208.736166\n0 0 1\n")
    _sun_frame(root / "kv2" / "kinect2data" / "000002", "0000103", "529.5 0 365 0 529.5 265 0 0 1")  # one line
    _sun_frame(root / "xtion" / "broken", "b", "1 0 0\n0 1 0\n0 0 1\n", depth=False)  # no depth image: skipped
    (root / "kv1" / "NYUdata" / "NYU0001" / "depth_bfx").mkdir()  # the dataset's own filled depth: not read
    layout = detect_layout(root)
    assert (layout.layout, layout.encoding, layout.rig, layout.intrinsics) == ("sunrgbd", "sun-rgbd", None, None)
    assert [f.name for f in layout.frames] == ["kv1__NYUdata__NYU0001", "kv2__kinect2data__000002"]
    K1, K2 = (f.intrinsics for f in layout.frames)
    assert (K1.fx, K1.cy, K2.fx, K2.cx, K2.width) == (518.857901, 208.736166, 529.5, 365.0, 0)
    assert layout.frames[0].depth.name == "NYU0001.png" and layout.frames[0].depth.parent.name == "depth"
    one = sun_rgbd_frames(root / "kv2" / "kinect2data" / "000002")  # one frame's own folder
    assert [f.name for f in one] == ["000002"]
    (root / "kv2" / "kinect2data" / "000002" / "intrinsics.txt").write_text("1 2 3\n")
    with pytest.raises(InputError, match="000002/intrinsics.txt.*9 numbers"):
        sun_rgbd_frames(root)


def test_files_without_a_partner_are_listed_and_said(tmp_path, capsys):
    from depthfill.cli import main
    from depthfill.io import write_color, write_depth

    rng = np.random.default_rng(0)
    pairs = tmp_path / "pairs"
    pairs.mkdir()
    for stem in ("a", "b"):
        write_color(pairs / f"{stem}_color.png", rng.integers(0, 255, (24, 32, 3), dtype=np.uint8))
        write_depth(pairs / f"{stem}_depth.png", np.full((24, 32), 1.5, np.float32), scale=1000)
    write_color(pairs / "c_color.png", rng.integers(0, 255, (24, 32, 3), dtype=np.uint8))  # its depth is missing
    layout = detect_layout(pairs)
    assert [f.name for f in layout.frames] == ["a", "b"] and layout.unpaired == ("c_color.png",)
    assert main(["complete", "--input", str(pairs), "--out", str(tmp_path / "o"), "--intrinsics", "30,30,15.5,11.5",
                 "--method", "smooth", "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "1 file(s)" in err and "no partner" in err and "c_color.png" in err
    seven = tmp_path / "seven"  # a depth without its color, a color without its depth
    seven.mkdir()
    for i in range(3):
        if i != 1:
            write_color(seven / f"frame-{i:06d}.color.png", rng.integers(0, 255, (24, 32, 3), dtype=np.uint8))
        if i != 2:
            write_depth(seven / f"frame-{i:06d}.depth.png", np.full((24, 32), 1.5, np.float32), scale=1000)
    assert detect_layout(seven).unpaired == ("frame-000001.depth.png", "frame-000002.color.png")
    with pytest.raises(InputError, match="layout 'scannet' needs a color/ folder"):
        detect_layout(pairs, "scannet")


def test_a_tum_folders_camera_is_read_alike_for_completion_and_for_datasets(tmp_path):
    from depthfill.data.sequences import read_tum
    from depthfill.errors import InputWarning

    root = _tum_folder(tmp_path / "tum")
    (root / "camera-intrinsics.txt").write_text("517.3 0 318.6\n0 516.5 255.3\n0 0 1\n")
    with pytest.warns(InputWarning):          # its left-out frames
        seq = read_tum(root)
    assert detect_layout(root).intrinsics == seq.intrinsics and seq.intrinsics.fx == pytest.approx(517.3)
