"""Ray casting and boundary labels on scenes with exact answers."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("open3d")

from depthfill.render.boundaries import CREASE, NONE, OCCLUSION, boundary_labels  # noqa: E402
from depthfill.render.raycast import MeshRaycaster, look_at  # noqa: E402
from depthfill.render.scene import box_mesh, quad_mesh  # noqa: E402
from depthfill.types import Intrinsics  # noqa: E402

# 40x40 pixels, pixel centres at integers, principal point between pixels 19 and 20
K = Intrinsics(50.0, 50.0, 19.5, 19.5, 40, 40)


def cube_scene():
    """A unit cube centred 3 m ahead of the identity camera and a wall at z = 5 m facing the camera."""
    Vc, Fc, Nc = box_mesh((1.0, 1.0, 1.0), center=(0.0, 0.0, 3.0))
    Vw, Fw, Nw = quad_mesh((-10, -10, 5.0), (20, 0, 0), (0, 20, 0), (0, 0, -1))
    V = np.vstack([Vc, Vw])
    F = np.vstack([Fc, Fw + len(Vc)])
    obj = np.r_[np.zeros(len(Fc), int), np.ones(len(Fw), int)]
    return MeshRaycaster(V, F, object_ids=obj, corner_normals=np.concatenate([Nc, Nw]))


def test_frontal_cube_depth_normals_ids():
    view = cube_scene().render(K, np.eye(4))
    # the front face z = 2.5 spans x in [-0.5, 0.5]: u = 19.5 +- 50 * 0.5 / 2.5 = 9.5 .. 29.5 -> pixels 10..29
    inside = np.zeros((40, 40), bool)
    inside[10:30, 10:30] = True
    np.testing.assert_allclose(view.depth[inside], 2.5, atol=1e-6)
    np.testing.assert_allclose(view.depth[~inside], 5.0, atol=1e-5)  # z-depth of a fronto-parallel plane
    np.testing.assert_allclose(view.normals.reshape(-1, 3), np.tile([0, 0, -1.0], (1600, 1)), atol=1e-6)
    assert np.all(view.object_ids[inside] == 0) and np.all(view.object_ids[~inside] == 1)
    assert np.all(view.triangle_ids >= 0)


def test_frontal_cube_boundary_labels():
    view = cube_scene().render(K, np.eye(4))
    labels = boundary_labels(view.depth, view.normals, K)
    inside = np.zeros((40, 40), bool)
    inside[10:30, 10:30] = True
    # both pixels of every 4-neighbour pair that straddles the silhouette
    expect = np.zeros((40, 40), bool)
    for axis in (0, 1):
        for shift in (1, -1):
            nb = np.roll(inside, shift, axis=axis)
            expect |= inside != nb
    expect[0, :] = expect[-1, :] = expect[:, 0] = expect[:, -1] = False  # np.roll wraps: the border is wall
    np.testing.assert_array_equal(labels == OCCLUSION, expect)
    assert not np.any(labels == CREASE)


def test_wedge_depth_normals_and_crease():
    """A box turned 45 degrees with its edge 2 m ahead: z = 2 / (1 - |x/z|) and a crease on the edge."""
    V, F, N = box_mesh((20.0, 20.0, 20.0), center=(0.0, 0.0, 2.0 + 10.0 * np.sqrt(2)))
    c = s = np.sqrt(0.5)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    ctr = np.array([0.0, 0.0, 2.0 + 10.0 * np.sqrt(2)])
    V = (V - ctr) @ R.T + ctr
    N = N @ R.T
    view = MeshRaycaster(V, F, corner_normals=N).render(K, np.eye(4))
    a = np.abs((np.arange(40) - K.cx) / K.fx)
    np.testing.assert_allclose(view.depth, np.tile(2.0 / (1.0 - a), (40, 1)), rtol=1e-5)
    left = view.normals[:, :20]
    right = view.normals[:, 20:]
    np.testing.assert_allclose(left.reshape(-1, 3), np.tile([-c, 0, -c], (800, 1)), atol=1e-5)
    np.testing.assert_allclose(right.reshape(-1, 3), np.tile([c, 0, -c], (800, 1)), atol=1e-5)
    labels = boundary_labels(view.depth, view.normals, K)
    expect = np.full((40, 40), NONE, np.uint8)
    expect[:, 19:21] = CREASE  # the two columns beside the edge
    np.testing.assert_array_equal(labels, expect)


def test_grazing_plane_is_not_an_occlusion():
    """A floor seen at grazing angles has large depth steps between rows but no discontinuity."""
    Vf, Ff, Nf = quad_mesh((-20, 1.0, 0.0), (40, 0, 0), (0, 0, 60), (0, -1, 0))  # y = 1 m below the camera
    view = MeshRaycaster(Vf, Ff, corner_normals=Nf).render(K, np.eye(4), max_depth=100.0)
    floor = view.depth > 0
    assert floor[21:].all() and not floor[:21].any()  # row 20 would meet it 100 m away, beyond its end
    labels = boundary_labels(view.depth, view.normals, K)
    assert not np.any(labels)


def test_render_pose_and_look_at():
    """Moving the camera is the same as moving the scene the other way."""
    T = look_at([0.0, 0.0, -1.0], [0.0, 0.0, 3.0], up=(0.0, -1.0, 0.0))
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)  # OpenCV: y down, so up = -y
    view = cube_scene().render(K, T)
    np.testing.assert_allclose(view.depth[20, 20], 3.5, atol=1e-6)
    np.testing.assert_allclose(view.points[20, 20], [(20 - K.cx) / K.fx * 3.5, (20 - K.cy) / K.fy * 3.5, 2.5],
                               atol=1e-5)


def test_bad_input_raises():
    from depthfill.errors import InputError

    with pytest.raises(InputError, match="triangles index vertex"):
        MeshRaycaster(np.zeros((3, 3)), np.array([[0, 1, 3]]))
    with pytest.raises(InputError, match="rigid"):
        cube_scene().render(K, np.diag([2.0, 1, 1, 1]))
