"""Depth-to-color registration: exact warps on tiny planes, the z-buffer, rig files, and rig estimation."""
import numpy as np
import pytest

from depthfill.errors import InputError
from depthfill.geometry.register import (Rig, drop_show_through, edge_alignment_score, estimate_rig, identity_rig,
                                         load_rig, read_rig_json, register_depth, rig_presets, rotation_z,
                                         undistort_color, undistort_depth, write_rig_json)
from depthfill.types import Intrinsics

K = Intrinsics(100.0, 100.0, 31.5, 23.5, 64, 48)


def _shift_rig(tx, K_color=K):
    T = np.eye(4)
    T[0, 3] = tx
    return Rig(K, K_color, T, "test")


def test_identity_rig_returns_the_same_depth():
    d = np.random.default_rng(0).uniform(0.5, 3.0, (48, 64)).astype(np.float32)
    d[::3, ::5] = 0
    np.testing.assert_array_equal(register_depth(d, identity_rig(K)), d)


@pytest.mark.parametrize("backend", ["opencv", "numpy"])
def test_translation_shifts_a_plane_by_f_t_over_z(backend):
    d = np.full((48, 64), 2.0, np.float32)
    out = register_depth(d, _shift_rig(0.1), backend=backend)  # u_c = u + fx * tx / Z = u + 5
    assert np.all(out[:, :5] == 0)
    np.testing.assert_allclose(out[:, 5:], 2.0)


@pytest.mark.parametrize("backend", ["opencv", "numpy"])
def test_nearest_surface_wins_and_the_parallax_shadow_is_on_the_far_side(backend):
    d = np.full((48, 64), 2.0, np.float32)
    d[10:30, 20:40] = 1.0
    out = register_depth(d, _shift_rig(0.1), backend=backend)
    # the square moves by 10 px, the background by 5: square at columns 30..49, shadow at columns 25..29
    np.testing.assert_allclose(out[12:28, 30:50], 1.0)
    assert np.all(out[12:28, 25:30] == 0)
    np.testing.assert_allclose(out[12:28, 50:], 2.0)
    np.testing.assert_allclose(out[12:28, 5:25], 2.0)


def test_color_pose_agrees_with_the_rig_transform():
    rng = np.random.default_rng(1)
    T = np.eye(4)
    T[:3, :3] = rotation_z(0.02)
    T[:3, 3] = (-0.025, 0.003, 0.001)
    Kc = Intrinsics(90.0, 91.0, 32.0, 24.5, 64, 48)
    rig = Rig(K, Kc, T)
    pose_d = np.eye(4)
    pose_d[:3, 3] = (0.3, -0.2, 1.0)
    X = rng.uniform(-1, 1, (20, 3)) + (0, 0, 3)  # world points in front of both cameras
    X_d = (np.linalg.inv(pose_d) @ np.c_[X, np.ones(20)].T).T[:, :3]
    X_c_rig = (T @ np.c_[X_d, np.ones(20)].T).T[:, :3]
    X_c_pose = (np.linalg.inv(rig.color_pose(pose_d)) @ np.c_[X, np.ones(20)].T).T[:, :3]
    np.testing.assert_allclose(X_c_pose, X_c_rig, atol=1e-12)


def test_rig_json_round_trip_and_bad_rigs(tmp_path):
    T = np.eye(4)
    T[:3, :3] = rotation_z(0.01)
    T[0, 3] = -0.025
    rig = Rig(K, Intrinsics(90.0, 91.0, 32.0, 24.5, 64, 48), T, "x")
    write_rig_json(tmp_path / "r.json", rig)
    back = read_rig_json(tmp_path / "r.json")
    assert back.color == rig.color and back.depth == rig.depth and back.name == "x"
    np.testing.assert_allclose(back.color_from_depth, T, atol=1e-9)
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(InputError, match="rigid"):
        Rig(K, K, bad)
    with pytest.raises(InputError, match="size"):
        Rig(Intrinsics(100.0, 100.0, 31.5, 23.5), K, np.eye(4))
    with pytest.raises(InputError, match="unknown rig"):
        load_rig("no-such-rig")


def test_bundled_7scenes_rig_is_a_kinect_v1():
    assert "7scenes" in rig_presets()
    rig = load_rig("7scenes")
    assert rig.depth.fx == 585.0 and (rig.color.width, rig.color.height) == (640, 480)
    assert 515 < rig.color.fx < 535                           # the Kinect v1 color camera, fx ~ 525
    assert 0.02 < -rig.color_from_depth[0, 3] < 0.03          # ~2.5 cm baseline along x


def _scene_depth(Kd, rects, z_bg=3.0):
    """Depth of fronto-parallel rectangles (x0, x1, y0, y1, z) in front of a plane, seen by camera Kd."""
    H, W = Kd.height, Kd.width
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    d = np.full((H, W), z_bg)
    for x0, x1, y0, y1, z in sorted(rects, key=lambda r: -r[4]):
        X, Y = (u - Kd.cx) / Kd.fx * z, (v - Kd.cy) / Kd.fy * z
        d[(X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)] = z
    return d.astype(np.float32)


def _scene_color(rig, rects, z_bg=3.0):
    """What the rig's color camera sees: each rectangle its own grey level, the wall another."""
    Kc = rig.color
    Tinv = np.linalg.inv(rig.color_from_depth)
    u, v = np.meshgrid(np.arange(Kc.width), np.arange(Kc.height))
    ray = np.stack([(u - Kc.cx) / Kc.fx, (v - Kc.cy) / Kc.fy, np.ones_like(u, float)], -1)
    o, r = Tinv[:3, 3], ray @ Tinv[:3, :3].T           # color-camera rays in the depth frame
    img = np.full(u.shape, 60.0)
    best = np.full(u.shape, (z_bg - o[2]) / 1.0 * 10)
    for k, (x0, x1, y0, y1, z) in enumerate(rects):
        t = (z - o[2]) / r[..., 2]
        X, Y = o[0] + t * r[..., 0], o[1] + t * r[..., 1]
        hit = (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1) & (t < best)
        img[hit] = 120 + 40 * k
        best[hit] = t[hit]
    return np.repeat(np.clip(img, 0, 255).astype(np.uint8)[..., None], 3, axis=-1)


def test_estimate_rig_recovers_a_known_rig_from_synthetic_views():
    Kd = Intrinsics(150.0, 150.0, 79.5, 59.5, 160, 120)
    T = np.eye(4)
    T[:3, :3] = rotation_z(0.01)
    T[:3, 3] = (-0.025, 0.002, 0.0)
    true = Rig(Kd, Intrinsics(135.0, 136.0, 81.0, 58.0, 160, 120), T)
    rng = np.random.default_rng(7)
    frames = []
    for _ in range(6):
        rects = []
        for _ in range(5):
            z = rng.uniform(0.8, 2.2)
            x0, y0 = rng.uniform(-0.5, 0.3, 2) * z
            rects.append((x0, x0 + rng.uniform(0.15, 0.4) * z, y0, y0 + rng.uniform(0.15, 0.4) * z, z))
        frames.append((_scene_color(true, rects), _scene_depth(Kd, rects)))
    rig, info = estimate_rig(frames, Kd, color_size=(160, 120))
    assert info["score"] > 1.5 * info["score_identity"]
    assert abs(rig.color.fx - 135.0) < 1.5 and abs(rig.color.fy - 136.0) < 1.5
    assert abs(rig.color.cx - 81.0) < 1.0 and abs(rig.color.cy - 58.0) < 1.0
    assert abs(rig.color_from_depth[0, 3] + 0.025) < 0.006
    # and the estimate registers the depth to within a pixel of the true rig where both see the scene
    d = frames[0][1]
    a, b = register_depth(d, rig), register_depth(d, true)
    both = (a > 0) & (b > 0)
    assert np.mean(np.abs(a[both] - b[both]) < 1e-3) > 0.97


def test_in_depth_view_marks_the_border_the_depth_camera_cannot_see():
    from depthfill.geometry.register import in_depth_view

    wide = Intrinsics(50.0, 50.0, 31.5, 23.5, 64, 48)  # the color camera sees more than the depth camera
    rig = Rig(K, wide, np.eye(4))
    view = in_depth_view(np.full((48, 64), 2.0, np.float32), rig)
    # color column u sees depth column 31.5 + (u - 31.5) * 100 / 50: inside for u in [16, 47]; rows 12-35
    assert view[12:36, 16:48].all() and view.sum() == 24 * 32
    # where the registered raw depth exists, the depth camera saw the pixel
    reg = register_depth(np.full((48, 64), 2.0, np.float32), rig)
    assert view[reg > 0].all()
    assert not in_depth_view(np.zeros((48, 64), np.float32), rig).any()


def test_opencv_and_numpy_backends_agree_on_a_kinect_rig():
    """The bundled 7-Scenes rig at 640x480 on a scene of slanted planes, steps and holes: OpenCV's registerDepth
    and the numpy warp keep the same pixels and depths but for ties at a pixel's edge (float32 vs float64)."""
    rig = load_rig("7scenes")
    rng = np.random.default_rng(3)
    v, u = np.mgrid[0:480, 0:640]
    d = (1.5 + 0.002 * u + 0.001 * v).astype(np.float32)
    d[100:300, 200:380] = 0.8  # a box in front: parallax shadows and occlusions
    d[rng.random(d.shape) < 0.2] = 0  # sensor dropouts
    d[350:, :100] = 0
    a = register_depth(d, rig, backend="opencv")
    b = register_depth(d, rig, backend="numpy")
    assert a.dtype == b.dtype == np.float32 and a.shape == b.shape == (480, 640)
    assert np.count_nonzero((a > 0) != (b > 0)) <= 0.0001 * a.size
    both = (a > 0) & (b > 0)
    assert both.sum() > 0.5 * a.size
    assert np.count_nonzero(np.abs(a[both] - b[both]) > 1e-5) <= 0.0001 * a.size
    np.testing.assert_array_equal(register_depth(d, rig), a)  # "auto" is OpenCV here


def test_output_smaller_than_the_depth_image_does_not_use_opencv():
    """OpenCV's registerDepth overruns a buffer when the output grid is narrower or shorter than the depth image
    (opencv_contrib issue 3761: a segfault at 320x240 from 640x480): "auto" takes the numpy warp there and
    "opencv" is refused. Run in this process, the old code crashed the test run."""
    rig = load_rig("7scenes")
    v, u = np.mgrid[0:480, 0:640]
    d = (1.5 + 0.002 * u + 0.001 * v).astype(np.float32)
    d[100:300, 200:380] = 0.8
    for size in ((320, 240), (600, 450), (639, 479)):
        out = register_depth(d, rig, size=size)
        np.testing.assert_array_equal(out, register_depth(d, rig, size=size, backend="numpy"))
        assert out.shape == (size[1], size[0]) and np.count_nonzero(out) > 0.5 * out.size
        with pytest.raises(InputError, match="smaller than the depth image"):
            register_depth(d, rig, size=size, backend="opencv")


def test_points_behind_the_color_camera_are_dropped_with_either_backend():
    T = np.eye(4)
    T[2, 3] = -0.08  # the color camera 8 cm in front of the depth camera
    rig = Rig(K, K, T, "ahead")
    d = np.full((48, 64), 0.05, np.float32)
    d[:, 32:] = 2.08  # the right half 2 m in front of the color camera, the left half 3 cm behind it
    for backend in ("auto", "numpy"):
        out = register_depth(d, rig, backend=backend)
        assert np.all(out[:, :32] == 0) and np.any(out > 0)
        np.testing.assert_allclose(out[out > 0], 2.0, atol=1e-6)
    with pytest.raises(InputError, match="behind the color camera"):
        register_depth(d, rig, backend="opencv")
    with pytest.raises(InputError, match="backend"):
        register_depth(d, rig, backend="cuda")


# ------------------------------------------------------------------------------------------- lens distortion
DIST = (-0.1, 0.39, 0.002, -0.002, -0.5)  # NYU's depth camera's coefficients, strong at the corners


def _distorted_position(K_, coeffs, u, v):
    """Where pinhole pixel (u, v) of camera K_ lies in the image recorded through the lens (OpenCV's model)."""
    import cv2

    rays = np.stack([(u - K_.cx) / K_.fx, (v - K_.cy) / K_.fy, np.ones_like(u, float)], -1).reshape(-1, 1, 3)
    pts, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K_.K, np.asarray(coeffs, float))
    return pts.reshape(u.shape + (2,))


def test_undistort_depth_takes_each_pixel_from_its_lens_position_and_never_blends():
    H, W = K.height, K.width
    vs, us = np.mgrid[0:H, 0:W]
    recorded = (1.0 + (vs * W + us) * 1e-4).astype(np.float32)  # every pixel's depth names the pixel
    recorded[::7, ::5] = 0.0
    rig = Rig(K, K, np.eye(4), "lens", depth_distortion=DIST)
    out = undistort_depth(recorded, rig)
    assert out.shape == (H, W) and out.dtype == np.float32
    got = out > 0
    src = np.rint((out[got] - 1.0) / 1e-4).astype(int)     # which recorded pixel each output pixel came from
    np.testing.assert_array_equal(np.isin(out[got], recorded[recorded > 0]), True)  # copied, never blended
    pos = _distorted_position(K, DIST, us.astype(float), vs.astype(float))[got]
    assert np.abs(pos[:, 0] - src % W).max() <= 0.5 + 1e-3 and np.abs(pos[:, 1] - src // W).max() <= 0.5 + 1e-3
    allpos = np.rint(_distorted_position(K, DIST, us.astype(float), vs.astype(float))).astype(int)
    ok = (allpos[..., 0] >= 0) & (allpos[..., 0] < W) & (allpos[..., 1] >= 0) & (allpos[..., 1] < H)
    from_hole = np.zeros_like(ok)
    from_hole[ok] = recorded[allpos[..., 1][ok], allpos[..., 0][ok]] == 0
    assert from_hole.sum() > 20 and np.all(out[from_hole] == 0)  # the recorded holes stay holes
    np.testing.assert_array_equal(undistort_depth(recorded, Rig(K, K, np.eye(4))), recorded)


def test_register_depth_undistorts_first_and_color_follows():
    rig = Rig(K, K, np.eye(4), "lens", depth_distortion=DIST, color_distortion=DIST)
    assert rig.has_distortion and not rig.is_identity
    d = np.full((48, 64), 2.0, np.float32)
    d[20:28, 30:40] = 1.0
    np.testing.assert_array_equal(register_depth(d, rig, backend="numpy"), undistort_depth(d, rig))
    gray = np.repeat(np.linspace(0, 255, 64, dtype=np.float32)[None], 48, 0).astype(np.uint8)
    color = np.repeat(gray[..., None], 3, -1)
    out = undistort_color(color, rig)
    assert out.shape == color.shape and out.dtype == np.uint8
    vs, us = np.mgrid[0:48, 0:64]
    pos = _distorted_position(K, DIST, us.astype(float), vs.astype(float))
    inside = (pos[..., 0] >= 0) & (pos[..., 0] <= 63) & (pos[..., 1] >= 0) & (pos[..., 1] <= 47)
    expect = np.interp(pos[..., 0], np.arange(64), np.linspace(0, 255, 64))  # a horizontal ramp, bilinear
    assert np.abs(out[..., 0][inside].astype(float) - expect[inside]).max() <= 2.0
    half = undistort_color(color[::2, ::2], rig)  # another size of the same aspect: the same lens
    assert half.shape == (24, 32, 3)
    assert undistort_color(color, Rig(K, K, np.eye(4))) is color


def test_distortion_in_rig_json_and_bad_coefficients(tmp_path):
    rig = Rig(K, K, np.eye(4), "lens", depth_distortion=DIST, color_distortion=[0, 0, 0, 0, 0])
    assert rig.color_distortion is None  # all zero is a pinhole
    write_rig_json(tmp_path / "r.json", rig)
    back = read_rig_json(tmp_path / "r.json")
    assert back.depth_distortion == DIST and back.color_distortion is None
    with pytest.raises(InputError, match="4, 5 or 8"):
        Rig(K, K, np.eye(4), depth_distortion=(0.1, 0.2, 0.3))
    with pytest.raises(InputError, match="finite"):
        Rig(K, K, np.eye(4), color_distortion=(np.nan, 0, 0, 0))


def test_fuse_refuses_a_rig_with_distortion():
    from types import SimpleNamespace

    from depthfill.data.build_fused import _cameras

    rig = Rig(K, K, np.eye(4), "lens", depth_distortion=DIST)
    seq = SimpleNamespace(intrinsics=K, root="seq", depth_scale=1000.0, frames=[SimpleNamespace(depth_path="d.png")],
                          depth=lambda i: np.full((K.height, K.width), 1.5, np.float32))
    with pytest.raises(InputError, match="distortion"):
        _cameras(seq, rig, None)


def test_bundled_nyu_rig_aligns_the_nyu_raw_frame():
    from PIL import Image

    from depthfill.frame_io import read_frame
    from depthfill.io import read_depth
    from tests.conftest import shared_data

    base = shared_data("rgbd-samples") / "other_formats"
    rig = load_rig("nyu")
    assert "nyu" in rig_presets() and rig.has_distortion
    assert 0.024 < -rig.color_from_depth[0, 3] < 0.026   # the toolbox's t_x, 2.5 cm
    raw = read_depth(base / "NYU_depth.pgm", encoding="nyu-raw")
    color = np.asarray(Image.open(base / "NYU_color.ppm").convert("RGB"))
    pinhole = Rig(rig.depth, rig.color, rig.color_from_depth)
    unregistered = edge_alignment_score(Rig(rig.color, rig.color, np.eye(4)), [(color, raw)])
    no_lens = edge_alignment_score(pinhole, [(color, raw)])
    with_lens = edge_alignment_score(pinhole, [(undistort_color(color, rig), undistort_depth(raw, rig))])
    assert unregistered < no_lens < with_lens  # measured 1.76 < 2.82 < 3.29
    c, d = read_frame(base / "NYU_color.ppm", base / "NYU_depth.pgm", depth_encoding="nyu-raw", rig="nyu")
    assert c.shape == (480, 640, 3) and d.shape == (480, 640)
    rows, cols = np.nonzero((d > 0).mean(1) > 0.5)[0], np.nonzero((d > 0).mean(0) > 0.5)[0]
    # the depth covers the box NYU's own registered frames are cropped to (rows 45-470, columns 41-600)
    assert abs(rows[0] - 45) <= 3 and abs(rows[-1] - 470) <= 3 and abs(cols[0] - 41) <= 3 and cols[-1] >= 598


def test_calibrate_rig_frames_auto_spreads_over_a_short_sequence():
    from depthfill.commands.calibrate_rig import MIN_GOOD_FRAMES, auto_frames

    assert auto_frames(600) == auto_frames(1000) == list(range(0, 600, 20))  # the bundled 7scenes rig's frames
    assert auto_frames(58) == list(range(58))  # TUM fr3 cabinet: all of them, not the 3 that 0:600:20 leaves
    assert 30 <= len(auto_frames(358)) <= 33 and auto_frames(358)[-1] >= 348 and len(auto_frames(58)) >= MIN_GOOD_FRAMES


def test_registering_into_a_much_finer_grid_warns_of_the_gaps():
    import warnings

    from depthfill.errors import InputWarning

    d = np.full((48, 64), 2.0, np.float32)
    fine = Intrinsics(200.0, 200.0, 63.5, 47.5, 128, 96)             # the color at twice the depth's resolution
    with pytest.warns(InputWarning, match="2.0x the depth camera's focal length"):
        out = register_depth(d, _shift_rig(0.0, K_color=fine))
    assert np.mean(out == 0) > 0.5                                    # the gaps it warns of
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        register_depth(d, _shift_rig(0.1))                            # the same resolution: silent


@pytest.mark.parametrize("edit, match", [
    (lambda r: r.update(color_from_depth=[[1, 0, 0, -24.8], [0, 1, 0, -1.0], [0, 0, 1, 0], [0, 0, 0, 1]]),
     "translation is 24.8.*millimetres"),
    (lambda r: r.update(color_from_depth=[[1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), "matrix of numbers"),
    (lambda r: r.update(common_view=["a", 28, 560, 420]), "common_view must be 4 whole numbers"),
    (lambda r: r.update(color_distortion=[0.2, "x", 0, 0, 0.5]), "color_distortion must be"),
    (lambda r: r.update(colour_distortion=[0.2, -0.5, 0, 0, 0.5]), r"colour_distortion \(did you mean color_dist"),
    (lambda r: r.pop("color"), "lacks color"),
])
def test_a_hand_written_rig_in_another_unit_or_form_is_one_clear_error(edit, match):
    """A baseline in mm loaded and then 'the depth has no observed pixel'; ragged matrices, text in common_view or
    distortion were tracebacks; a misspelt key dropped the lens model silently."""
    from depthfill.geometry.register import load_rig

    rec = load_rig("7scenes").to_dict()
    edit(rec)
    with pytest.raises(InputError, match=match):
        load_rig(rec)


def test_rig_forms_users_have():
    """A 3x4 [R | t], a rotation printed with 4 decimals (made orthonormal again), a bundled rig's name in
    register_depth; a centimetre-ish baseline of 0.2 m is warned."""
    import warnings

    from depthfill.errors import InputWarning
    from depthfill.geometry.register import load_rig

    rec = load_rig("7scenes").to_dict()
    T = np.asarray(rec["color_from_depth"])
    rig34 = load_rig({**rec, "color_from_depth": T[:3].tolist()})
    np.testing.assert_allclose(rig34.color_from_depth, T, atol=1e-12)
    R = np.array([[np.cos(0.01), -np.sin(0.01), 0], [np.sin(0.01), np.cos(0.01), 0], [0, 0, 1]])
    T4 = T.copy()
    T4[:3, :3] = np.round(R, 4)
    fixed = load_rig({**rec, "color_from_depth": T4.tolist()}).color_from_depth[:3, :3]
    np.testing.assert_allclose(fixed @ fixed.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(fixed, R, atol=1e-4)  # the nearest rotation, not any
    d = np.zeros((480, 640), np.float32)
    d[200:280, 300:340] = 1.5
    assert register_depth(d, "7scenes").shape == (480, 640)
    T2 = T.copy()
    T2[0, 3] = -0.2
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        load_rig({**rec, "color_from_depth": T2.tolist()})
    assert any(issubclass(x.category, InputWarning) and "0.200 m" in str(x.message) for x in w)


@pytest.mark.parametrize("backend", ["opencv", "numpy"])
def test_a_far_surface_does_not_show_through_a_near_one_into_a_finer_grid(backend):
    """A color camera of a longer focal length than the depth's (zoom 1.2, as RealSense and Azure Kinect have):
    one splat per depth sample leaves gaps in the near square, and the wall behind it landed in 76 of them as
    'observed' 3 m depth; now none, and the square's edges keep the wall beside them."""
    import warnings

    Kd = Intrinsics(585.0, 585.0, 320.0, 240.0, 640, 480)
    T = np.eye(4)
    T[0, 3] = -0.025
    z = np.full((480, 640), 3.0, np.float32)
    z[200:280, 300:380] = 1.0
    f = 700.0
    rig = Rig(Kd, Intrinsics(f, f, 320.0, 240.0, 640, 480), T, "zoom")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = register_depth(z, rig, backend=backend)
    c0, c1 = int(np.ceil(f * ((300 - 320) / 585 - 0.025) + 320)), int(np.floor(f * ((379 - 320) / 585 - 0.025) + 320))
    r0, r1 = int(np.ceil(f * (200 - 240) / 585 + 240)), int(np.floor(f * (279 - 240) / 585 + 240))
    inside = out[r0 + 2:r1 - 1, c0 + 2:c1 - 1]
    assert np.count_nonzero(np.abs(inside - 3.0) < 0.01) == 0 and np.count_nonzero(np.abs(inside - 1.0) < 0.01) > 5000
    beside = out[r0 + 10:r1 - 10, c0 - 4:c0 - 1]  # the wall left of the square (its parallax shadow is right)
    assert np.count_nonzero(np.abs(beside - 3.0) < 0.01) > 0.8 * beside.size  # the edge is kept
    assert np.array_equal(drop_show_through(out), out)  # nothing more to drop


def test_a_rig_that_misaligns_a_sequence_is_warned():
    """The 7scenes rig on TUM's frames, which the driver registered already: it aligns their depth edges with the
    color edges worse than no registration (it was applied without a word); on 7-Scenes' own frames it does not."""
    from depthfill.frame_io import read_frame
    from depthfill.geometry.register import rig_alignment_warning
    from tests.conftest import shared_data

    rig = load_rig("7scenes")

    def frames(seq, idx):
        root = shared_data(seq)
        return [read_frame(root / f"frame-{i:06d}.color.jpg", root / f"frame-{i:06d}.depth.png", depth_scale=1000)
                for i in idx]
    msg = rig_alignment_warning(rig, frames("tum-fr1-rpy", (0, 50, 150, 200, 300)))
    assert msg is not None and "registered already" in msg
    assert rig_alignment_warning(rig, frames("7scenes-redkitchen", (0, 100, 250, 400, 550))) is None


@pytest.mark.parametrize("zoom", [1.001, 1.05])
def test_a_real_one_pixel_opening_is_kept_into_a_finer_grid(zoom):
    """A wall seen through a 1-px slit between two boards has a nearer sample on both sides in the color grid too:
    the show-through rule dropped all 180 of its pixels at zoom 1.001 (kept at 0.999). A sample that was such a gap
    in the depth image already is kept."""
    Kd = Intrinsics(100.0, 100.0, 59.5, 59.5, 120, 120)
    d = np.full((120, 120), 1.0, np.float32)
    d[:, 60] = 3.0
    d[30:90, 20] = 3.0
    Kc = Intrinsics(100.0 * zoom, 100.0 * zoom, 59.5, 59.5, 120, 120)
    out = register_depth(d, Rig(Kd, Kc, np.eye(4)), backend="numpy")
    assert np.count_nonzero(out > 2) >= 0.95 * np.count_nonzero(d > 2)


def test_a_rig_with_informational_keys_reads_back_with_a_warning(tmp_path):
    """write_rig_json(extra=...) wrote keys its own reader then refused; only a near miss of a rig key is refused."""
    import warnings

    from depthfill.errors import InputWarning

    write_rig_json(tmp_path / "r.json", load_rig("7scenes"), extra={"date": "2024-05-01", "rms_px": 0.3})
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        rig = read_rig_json(tmp_path / "r.json")
    assert rig.name == "7scenes" and any(issubclass(x.category, InputWarning) and "date, rms_px" in str(x.message)
                                          for x in w)


def test_the_common_view_box_of_the_bundled_rig():
    """The box a rig's common_view states, from the rig alone: for the bundled 7scenes rig its stated 560x420, within
    2 px of its stated corner."""
    from depthfill.geometry.register import common_view_box

    rig = load_rig("7scenes")
    x0, y0, w, h = common_view_box(rig)
    assert (w, h) == (560, 420) and abs(x0 - rig.common_view[0]) <= 2 and abs(y0 - rig.common_view[1]) <= 2
    T = np.eye(4)
    T[0, 3] = -8.0  # (built in Python, not read from a record: no baseline check) a color camera 8 m to the side
    with pytest.raises(InputError, match="sees no part of the color image"):
        common_view_box(Rig(rig.depth, rig.color, T, "away"))
