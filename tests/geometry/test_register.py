"""Depth-to-color registration: exact warps on tiny planes, the z-buffer, rig files, and rig estimation."""
import numpy as np
import pytest

from depthfill.errors import InputError
from depthfill.geometry.register import (Rig, estimate_rig, identity_rig, load_rig, read_rig_json, register_depth,
                                         rig_presets, rotation_z, write_rig_json)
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


def test_points_behind_the_color_camera_are_dropped_with_either_backend():
    T = np.eye(4)
    T[2, 3] = -3.0  # the color camera 3 m in front of the depth camera
    rig = Rig(K, K, T, "ahead")
    d = np.full((48, 64), 2.0, np.float32)
    d[:, 32:] = 5.0  # the right half 2 m in front of the color camera, the left half 1 m behind it
    for backend in ("auto", "numpy"):
        out = register_depth(d, rig, backend=backend)
        assert np.all(out[:, :32] == 0) and np.any(out > 0)
        np.testing.assert_allclose(out[out > 0], 2.0, atol=1e-6)
    with pytest.raises(InputError, match="behind the color camera"):
        register_depth(d, rig, backend="opencv")
    with pytest.raises(InputError, match="backend"):
        register_depth(d, rig, backend="cuda")
