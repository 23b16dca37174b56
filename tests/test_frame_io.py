"""depthfill.frame_io: read_frame (plain, 65535 = missing, rig-registered, resized, mismatched sizes) and
write_outputs (every kind read back, unknown kinds, outputs a method does not produce, no partial output)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from depthfill import InputError, Intrinsics
from depthfill.core import Completion
from depthfill.frame_io import (OUTPUT_SUFFIXES, SAVE_SUFFIXES, WRITERS, check_outputs, frame_outputs, read_frame,
                                write_outputs)
from depthfill.geometry.register import Rig, register_depth
from depthfill.io import read_color, read_depth, write_color, write_depth
from tests.conftest import H, W, holed

K = Intrinsics(60.0, 60.0, 31.5, 23.5, W, H)


def _shift_rig(tx: float = 0.1, color_size=(W, H)) -> Rig:
    """A rig whose color camera sits ``tx`` metres right of the depth camera (color at ``color_size``)."""
    T = np.eye(4)
    T[0, 3] = -tx
    cw, ch = color_size
    s = cw / W
    Kc = Intrinsics(60.0 * s, 60.0 * s, s * 32 - 0.5, s * 24 - 0.5, cw, ch)
    return Rig(K, Kc, T, "shift")


# ---- read_frame ------------------------------------------------------------------------------------------------

def test_read_frame_plain(frame):
    d, depth = frame
    color, raw = read_frame(d / "c.png", d / "d.png", depth_scale=1000)
    assert color.shape == (H, W, 3) and color.dtype == np.uint8
    assert raw.shape == (H, W) and raw.dtype == np.float32
    np.testing.assert_array_equal(color, read_color(d / "c.png"))
    expected = holed(depth)
    np.testing.assert_allclose(raw, expected, atol=0.5e-3)  # millimetre PNG
    assert np.array_equal(raw == 0, expected == 0)


def test_read_frame_65535_is_missing_unless_told_otherwise(frame):
    d, depth = frame
    q = np.rint(depth * 1000).astype(np.uint16)
    q[0, :5] = 65535
    from PIL import Image

    Image.fromarray(q).save(d / "d16.png")
    _, raw = read_frame(d / "c.png", d / "d16.png", depth_scale=1000)
    assert np.all(raw[0, :5] == 0)
    _, raw = read_frame(d / "c.png", d / "d16.png", depth_scale=1000, invalid_value=None)
    np.testing.assert_allclose(raw[0, :5], 65.535)


def test_read_frame_needs_a_scale_for_integer_depth(frame):
    d, _ = frame
    with pytest.raises(InputError, match="explicit scale"):
        read_frame(d / "c.png", d / "d.png")


def test_read_frame_float_depth_ignores_the_scale(frame):
    d, depth = frame
    write_depth(d / "d.npy", holed(depth))
    _, raw = read_frame(d / "c.png", d / "d.npy", depth_scale=5000)
    np.testing.assert_array_equal(raw, holed(depth))


def test_read_frame_registers_the_depth_into_the_color_camera(frame):
    d, _ = frame
    rig = _shift_rig(0.1)
    color, raw = read_frame(d / "c.png", d / "d.png", depth_scale=1000, rig=rig)
    plain = read_depth(d / "d.png", scale=1000, invalid_value=65535)
    np.testing.assert_array_equal(raw, register_depth(plain, rig))
    assert color.shape[:2] == raw.shape
    assert not np.array_equal(raw, plain)  # moved by about fx * tx / Z = 60 * 0.1 / 2 = 3 px


def test_read_frame_registers_at_the_color_images_size(frame):
    """A color image at half the rig's color resolution: the depth is registered onto that grid."""
    d, _ = frame
    rig = _shift_rig(0.1, color_size=(2 * W, 2 * H))
    color, raw = read_frame(d / "c.png", d / "d.png", depth_scale=1000, rig=rig)
    assert color.shape == (H, W, 3) and raw.shape == (H, W)
    plain = read_depth(d / "d.png", scale=1000)
    np.testing.assert_array_equal(raw, register_depth(plain, rig, size=(W, H)))


def test_read_frame_rig_errors_name_the_files(frame):
    d, _ = frame
    small = Rig(Intrinsics(30.0, 30.0, 15.5, 11.5, W // 2, H // 2), K, np.eye(4))
    with pytest.raises(InputError, match=r"d.png is 64x48 but the rig's depth camera is 32x24"):
        read_frame(d / "c.png", d / "d.png", depth_scale=1000, rig=small)
    write_color(d / "wide.png", np.zeros((H, 2 * W, 3), np.uint8))
    with pytest.raises(InputError, match=r"wide.png is 128x48, another aspect ratio than the rig's color camera"):
        read_frame(d / "wide.png", d / "d.png", depth_scale=1000, rig=_shift_rig())


def test_read_frame_resize_resamples_the_color_to_the_depth(frame):
    import cv2

    d, _ = frame
    big = np.random.default_rng(1).integers(0, 255, (2 * H, 2 * W, 3), dtype=np.uint8)
    write_color(d / "big.png", big)
    with pytest.raises(InputError, match=r"big.png is 128x96 but d.png is 64x48: .*resize=True"):
        read_frame(d / "big.png", d / "d.png", depth_scale=1000)
    color, raw = read_frame(d / "big.png", d / "d.png", depth_scale=1000, resize=True)
    assert color.shape == (H, W, 3) and raw.shape == (H, W)
    np.testing.assert_array_equal(color, cv2.resize(big, (W, H), interpolation=cv2.INTER_AREA))
    import warnings

    from depthfill.errors import InputWarning

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one camera's view at twice the size: no warning
        read_frame(d / "big.png", d / "d.png", depth_scale=1000, resize=True)
    write_color(d / "wide.png", big[: 2 * H * 9 // 16 * 4 // 3])  # 128x72: 16:9 onto 4:3
    with pytest.warns(InputWarning, match=r"wide.png \(128x72, aspect 1.778\) is resampled to d.png's 64x48"):
        read_frame(d / "wide.png", d / "d.png", depth_scale=1000, resize=True)


def test_read_frame_missing_file_is_named(frame):
    d, _ = frame
    with pytest.raises(InputError, match="nope.png"):
        read_frame(d / "nope.png", d / "d.png", depth_scale=1000)


# ---- write_outputs ---------------------------------------------------------------------------------------------

@pytest.fixture
def completion():
    """A Completion with every field, and its raw depth and color."""
    rng = np.random.default_rng(0)
    depth = (1.5 + rng.random((H, W)) * 0.5).astype(np.float32)
    n = rng.normal(size=(H, W, 3)).astype(np.float32)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    n[..., 2] = -np.abs(n[..., 2])
    probs = rng.dirichlet([1, 1, 1], size=(H, W)).astype(np.float32)
    weight = rng.random((H, W)).astype(np.float32)
    conf = rng.random((H, W)).astype(np.float32)
    under = np.zeros((H, W), bool)
    under[:3, :3] = True
    conf[under] = 0
    res = Completion(depth=depth, intrinsics=K, method="ours", normals=n, boundary_probs=probs, weight=weight,
                     confidence=conf, underconstrained=under, timings={"total": 0.1})
    raw = holed(depth)
    color = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    return res, raw, color


def _all_paths(d):
    return {"depth": d / "o.png", "normals": d / "n.png", "boundaries": d / "b.png", "weight": d / "w.png",
            "confidence": d / "c.png", "panel": d / "p.png", "ply": d / "x.ply", "json": d / "r.json"}


def test_write_outputs_writes_every_kind(tmp_path, completion):
    from depthfill.io import read_normals_png, read_occlusion_weight
    from depthfill.io.ply import read_ply

    res, raw, color = completion
    paths = _all_paths(tmp_path / "sub")  # missing folders are created
    assert set(paths) == set(WRITERS) == set(OUTPUT_SUFFIXES)
    write_outputs(res, paths, color=color, raw=raw, depth_scale=4000)
    np.testing.assert_allclose(read_depth(paths["depth"], scale=4000), res.depth, atol=0.5 / 4000)
    np.testing.assert_allclose(read_normals_png(paths["normals"]), res.normals, atol=1e-3)
    import cv2

    b = cv2.imread(str(paths["boundaries"]), cv2.IMREAD_UNCHANGED)[..., ::-1]  # 16-bit RGB (cv2 reads BGR)
    np.testing.assert_array_equal(b, np.rint(res.boundary_probs * 65535).astype(np.uint16))
    np.testing.assert_allclose(read_occlusion_weight(paths["weight"]), res.weight, atol=1e-3)
    c = cv2.imread(str(paths["confidence"]), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(c, np.rint(res.confidence * 65535).astype(np.uint16))
    assert read_color(paths["panel"]).shape[0] >= H
    pts, cols = read_ply(paths["ply"])
    assert pts.shape == (H * W, 3)
    np.testing.assert_array_equal(cols, color.reshape(-1, 3))
    rec = json.loads(paths["json"].read_text())
    assert rec["method"] == "ours" and rec["hole_fraction"] == pytest.approx(15 * 20 / (H * W))
    assert rec["underconstrained_pixels"] == 9


def test_write_outputs_depth_formats_and_scales(tmp_path, completion):
    res, raw, color = completion
    write_outputs(res, {"depth": tmp_path / "o.npy"}, color=color, raw=raw, depth_scale=5000)
    np.testing.assert_array_equal(np.load(tmp_path / "o.npy"), res.depth)  # float formats hold metres
    write_outputs(res, {"depth": tmp_path / "o.png"}, color=color, raw=raw)  # None = 1000 per metre
    np.testing.assert_allclose(read_depth(tmp_path / "o.png", scale=1000), res.depth, atol=0.5e-3)


def test_write_outputs_ply_min_confidence_drops_points(tmp_path, completion):
    from depthfill.io.ply import read_ply

    res, raw, color = completion
    write_outputs(res, {"ply": tmp_path / "x.ply"}, color=color, raw=raw, ply_min_confidence=0.5)
    pts, _ = read_ply(tmp_path / "x.ply")
    assert len(pts) == int((res.confidence >= 0.5).sum())
    for bad in (1.5, -1, float("nan")):  # above 1 every point would go: an empty cloud without a word
        with pytest.raises(InputError, match="ply_min_confidence"):
            write_outputs(res, {"ply": tmp_path / "y.ply"}, color=color, raw=raw, ply_min_confidence=bad)
    assert not (tmp_path / "y.ply").exists()


def test_write_outputs_resamples_a_color_of_another_size(tmp_path, completion):
    import cv2

    from depthfill.io.ply import read_ply

    res, raw, _ = completion
    yy, xx = np.mgrid[0:2 * H, 0:2 * W]
    big = np.stack([xx * 255 // (2 * W), yy * 255 // (2 * H), (xx + yy) % 256], -1).astype(np.uint8)
    write_outputs(res, {"panel": tmp_path / "p.png", "ply": tmp_path / "x.ply"}, color=big, raw=raw)
    assert (tmp_path / "p.png").is_file()
    pts, cols = read_ply(tmp_path / "x.ply")
    K = res.intrinsics                                 # each point's pixel, from its position
    u = np.rint(K.fx * pts[:, 0] / pts[:, 2] + K.cx).astype(int)
    v = np.rint(K.fy * pts[:, 1] / pts[:, 2] + K.cy).astype(int)
    small = cv2.resize(big, (W, H), interpolation=cv2.INTER_AREA)   # the color resampled to the depth's size
    np.testing.assert_array_equal(cols, small[v, u])


def test_write_outputs_unknown_kind_writes_nothing(tmp_path, completion):
    res, raw, color = completion
    with pytest.raises(InputError, match=r"unknown output kind\(s\) \['mesh'\]"):
        write_outputs(res, {"depth": tmp_path / "o.png", "mesh": tmp_path / "m.obj"}, color=color, raw=raw)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("kind, field, match", [("normals", "normals", "predicts no normals"),
                                                ("boundaries", "boundary_probs", "predicts no boundaries"),
                                                ("weight", "weight", "used no occlusion weight"),
                                                ("confidence", "confidence", "has no confidence map")])
def test_write_outputs_a_method_does_not_produce_writes_nothing(tmp_path, completion, kind, field, match):
    import dataclasses

    res, raw, color = completion
    res = dataclasses.replace(res, method="smooth", **{field: None})
    paths = {"depth": tmp_path / "o.png", kind: tmp_path / f"{kind}.png"}
    with pytest.raises(InputError, match=f"{kind} output: method 'smooth' {match}"):
        write_outputs(res, paths, color=color, raw=raw)
    assert not any(tmp_path.iterdir())


def test_write_outputs_failure_removes_the_outputs_already_written(tmp_path, completion):
    res, raw, color = completion
    (tmp_path / "afile").write_text("not a folder")
    paths = {"depth": tmp_path / "o.png", "normals": tmp_path / "n.png", "json": tmp_path / "afile" / "r.json"}
    with pytest.raises(InputError, match="is a file, not a folder"):
        write_outputs(res, paths, color=color, raw=raw)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # o.png and n.png were written, then removed


def test_write_outputs_failure_of_a_writer_removes_the_others(tmp_path, completion, monkeypatch):
    import dataclasses

    import depthfill.frame_io as fio

    def broken(path, frame):
        raise RuntimeError("disk on fire")
    monkeypatch.setitem(fio.WRITERS, "ply", dataclasses.replace(fio.WRITERS["ply"], write=broken))
    res, raw, color = completion
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_outputs(res, _all_paths(tmp_path), color=color, raw=raw)
    assert not any(tmp_path.iterdir())


def test_write_outputs_failure_keeps_the_files_an_earlier_run_left(tmp_path, completion, monkeypatch):
    """A frame redone (a --save kind added) whose new write fails kept none of its complete earlier files: each
    was replaced first, then removed with the new set. Now the new set is staged and renamed only when whole."""
    import dataclasses

    import depthfill.frame_io as fio

    res, raw, color = completion
    paths = {"depth": tmp_path / "f.depth.png", "json": tmp_path / "f.json"}
    write_outputs(res, paths, color=color, raw=raw)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def broken(path, frame):
        raise RuntimeError("disk on fire")
    monkeypatch.setitem(fio.WRITERS, "ply", dataclasses.replace(fio.WRITERS["ply"], write=broken))
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_outputs(res, {**paths, "ply": tmp_path / "f.ply"}, color=color, raw=raw, depth_scale=5000)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # as they were, no temporary left


def test_frame_outputs_and_check_outputs(tmp_path):
    out = frame_outputs(tmp_path / "f0", ["normals", "ply"], ".npy")
    assert out == {"depth": tmp_path / "f0.depth.npy", "normals": tmp_path / "f0.normals.png",
                   "ply": tmp_path / "f0.ply"}
    assert set(SAVE_SUFFIXES) == set(WRITERS) - {"depth"}
    with pytest.raises(InputError, match=r"unknown output\(s\) \['mesh'\]"):
        frame_outputs(tmp_path / "f0", ["mesh"])
    check_outputs(out, inputs=[tmp_path / "in.png"])
    with pytest.raises(InputError, match="is also an input"):
        check_outputs({"depth": tmp_path / "in.png"}, inputs=[tmp_path / "in.png"])
    with pytest.raises(InputError, match=r"depth and panel are one path \(.*a.png\)"):
        check_outputs({"depth": tmp_path / "a.png", "panel": tmp_path / "a.png"})
    with pytest.raises(InputError, match=r"-o and --panel are one path"):
        check_outputs({"depth": tmp_path / "a.png", "panel": tmp_path / "a.png"}, labels={"depth": "-o",
                                                                                          "panel": "--panel"})
    assert frame_outputs(tmp_path / "f0", "panel, json") == frame_outputs(tmp_path / "f0", ["panel", "json"])
    with pytest.raises(InputError, match=r"-o .*o.txt: unknown format"):
        check_outputs({"depth": tmp_path / "o.txt"}, labels={"depth": "-o"})
    with pytest.raises(InputError, match="unknown output kind"):
        check_outputs({"mesh": tmp_path / "m.obj"})


def test_panel_titles_too_wide_for_their_tile_go_on_two_lines():
    from depthfill.viz import panel

    tiles = [np.zeros((160, 120, 3), np.uint8), np.zeros((160, 120, 3), np.uint8)]  # (no magnification)
    assert panel(tiles, ["a", "b"]).shape[0] == 160 + 22  # short titles: one line
    wide = panel(tiles, ["a", "confidence (866 underconstrained: red)"])
    assert wide.shape[0] == 160 + 36  # a second line instead of a cut title
    strip = wide[:36, 124:244]  # the second tile's title strip: ink on both lines
    assert (strip[:18] < 128).any() and (strip[18:] < 128).any()


def test_a_high_resolution_color_is_registered_at_the_depths_resolution_with_resize(tmp_path):
    """A 1280x960 color with the 7-Scenes rig: the depth was registered into the full 1280x960 grid (76% of its
    pixels without a sample, 8x the solve); with resize=True it is registered at 640x480 and the color resampled
    to it, the holes those of 640x480."""
    import cv2

    from depthfill.samples import SAMPLES

    s = SAMPLES / "7scenes"
    big = cv2.resize(cv2.imread(str(s / "color.jpg")), (1280, 960), interpolation=cv2.INTER_CUBIC)
    cv2.imwrite(str(tmp_path / "big.png"), big)
    _, native = read_frame(s / "color.jpg", s / "depth.png", depth_scale=1000, rig="7scenes")
    color, depth = read_frame(tmp_path / "big.png", s / "depth.png", depth_scale=1000, rig="7scenes", resize=True)
    assert color.shape == (480, 640, 3) and depth.shape == (480, 640)
    assert abs(float((depth == 0).mean()) - float((native == 0).mean())) < 0.01
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, full = read_frame(tmp_path / "big.png", s / "depth.png", depth_scale=1000, rig="7scenes")
    assert full.shape == (960, 1280) and (full == 0).mean() > 0.5  # without resize: as before
