"""depthfill.geometry.camera_roll_deg: the camera roll it reads from a pose, and that depthfill.data.augment.roll by it
turns a frame upright (what benchmarks/roll_error.py and the training sources' ``upright`` rely on)."""
import numpy as np
import pytest

from depthfill.errors import InputError
from depthfill.geometry import camera_roll_deg, up_vector


def rolled_camera(theta_deg):
    """Camera-to-world of a camera looking along world +y with world z up, rolled by theta about its axis."""
    upright = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # columns: camera x, y (down), z in the world
    t = np.radians(theta_deg)
    rz = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = upright @ rz
    return T


@pytest.mark.parametrize("theta", [0.0, 25.0, -70.0, 120.0])
def test_roll_read_from_the_pose_and_undone_by_roll(theta):
    from depthfill.data.augment import roll

    T = rolled_camera(theta)
    roll_deg = camera_roll_deg(T, "z")
    assert abs(abs(roll_deg) - abs(theta)) < 1e-9
    assert camera_roll_deg(T, [0, 0, 2.0]) == pytest.approx(roll_deg)  # any length of up
    up_cam = T[:3, :3].T @ np.array([0.0, 0, 1])  # the world's up as the rolled camera sees it
    H, W = 8, 10
    f = {"color": np.zeros((H, W, 3), np.uint8), "raw_depth": np.ones((H, W), np.float32),
         "depth": np.ones((H, W), np.float32), "boundaries": np.zeros((H, W), np.uint8),
         "normals": np.broadcast_to(up_cam.astype(np.float32), (H, W, 3)).copy()}
    g, _ = roll(f, None, roll_deg)
    np.testing.assert_allclose(g["normals"][H // 2, W // 2], [0, -1, 0], atol=1e-6)  # up is the image's up again


def test_a_camera_looking_along_up_has_no_roll_and_bad_up_axes_are_refused():
    T = np.eye(4)  # OpenCV camera = world: looking along world z
    assert camera_roll_deg(T, "z") == 0.0
    assert camera_roll_deg(T, "-y") == 0.0  # world -y is the image's up
    assert camera_roll_deg(T, "x") == pytest.approx(90.0)  # up points to the image's right
    with pytest.raises(InputError, match="up axis"):
        up_vector("up")
    with pytest.raises(InputError, match="non-zero 3-vector"):
        up_vector([0, 0, 0])
    with pytest.raises(InputError, match="non-zero 3-vector"):
        up_vector([1, 0])


def test_the_roll_benchmark_loads_and_uses_the_library_roll():
    """benchmarks/roll_error.py imports (its dependencies exist) and reads the roll with this function."""
    from tests.conftest import load_benchmark

    pytest.importorskip("torch")
    mod = load_benchmark("roll_error")
    assert mod.camera_roll_deg is camera_roll_deg and mod.up_vector is up_vector
