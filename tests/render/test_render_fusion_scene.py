"""TSDF fusion recovers a known box; procedural scenes and shading are deterministic and plausible."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("open3d")

from depthfill.render.fusion import TSDFFusion  # noqa: E402
from depthfill.render.raycast import MeshRaycaster, look_at  # noqa: E402
from depthfill.render.scene import box_mesh, generate_room, sample_camera_poses  # noqa: E402
from depthfill.render.shade import shade_view  # noqa: E402
from depthfill.types import Intrinsics  # noqa: E402

K = Intrinsics(120.0, 120.0, 79.5, 59.5, 160, 120)


def box_on_floor():
    """A 0.6 x 0.8 x 1.0 m box standing in a 3 x 3 x 2.5 m room (inward walls)."""
    Vr, Fr, Nr = box_mesh((3.0, 3.0, 2.5), center=(0.0, 0.0, 1.25), inward=True)
    Vb, Fb, Nb = box_mesh((0.6, 0.8, 1.0), center=(0.2, 0.1, 0.5))
    return MeshRaycaster(np.vstack([Vr, Vb]), np.vstack([Fr, Fb + len(Vr)]),
                         corner_normals=np.concatenate([Nr, Nb]))


def test_fusing_three_views_recovers_depth_under_1cm():
    truth = box_on_floor()
    target = [0.2, 0.1, 0.5]
    poses = [look_at([1.2, -1.1, 1.4], target), look_at([1.3, 0.9, 1.5], target), look_at([-0.6, -1.3, 1.2], target)]
    fusion = TSDFFusion(voxel_size=0.01, depth_max=4.0)
    for T in poses:
        fusion.integrate(truth.render(K, T).depth, K, T)
    mesh = fusion.extract_mesh()
    assert mesh.n_frames == 3 and len(mesh.triangles) > 1000
    back = MeshRaycaster(mesh.vertices, mesh.triangles, corner_normals=mesh.corner_normals())
    for T in poses:
        d_true = truth.render(K, T).depth
        d = back.render(K, T).depth
        both = (d > 0) & (d_true > 0)
        assert both.mean() > 0.95
        err = np.abs(d - d_true)[both]
        assert np.median(err) < 0.003, np.median(err)
        assert np.percentile(err, 90) < 0.01, np.percentile(err, 90)


def test_fusion_without_half_pixel_shift_would_be_worse():
    """Regression: Open3D integrates with pixel centres at u + 0.5; TSDFFusion shifts cx, cy to match depthfill's
    integer centres. Feeding the shifted intrinsics (the mismatch) must give a clearly worse reconstruction."""
    truth = box_on_floor()
    T = look_at([1.2, -1.1, 1.4], [0.2, 0.1, 0.5])
    d_true = truth.render(K, T).depth
    errs = []
    for Kin in (K, Intrinsics(K.fx, K.fy, K.cx - 0.5, K.cy - 0.5, K.width, K.height)):
        f = TSDFFusion(voxel_size=0.01)
        f.integrate(d_true, Kin, T)
        m = f.extract_mesh()
        d = MeshRaycaster(m.vertices, m.triangles).render(K, T).depth
        both = (d > 0) & (d_true > 0)
        errs.append(np.median(np.abs(d - d_true)[both]))
    assert errs[0] < 0.5 * errs[1], errs


def test_fusion_rejects_empty_and_bad_input():
    from depthfill.errors import InputError

    f = TSDFFusion(voxel_size=0.02, block_count=100)
    with pytest.raises(InputError, match="no frames"):
        f.extract_mesh()
    with pytest.raises(InputError, match="depth"):
        f.integrate(np.full((4, 4), np.nan), K, np.eye(4))


def test_generate_room_deterministic_and_furnished():
    a = generate_room(np.random.default_rng(7))
    b = generate_room(np.random.default_rng(7))
    c = generate_room(np.random.default_rng(8))
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.object_ids, b.object_ids)
    assert a.vertices.shape != c.vertices.shape or not np.array_equal(a.vertices, c.vertices)
    names = a.object_names
    assert {"floor", "ceiling", "wall", "outdoor", "light"} <= set(names)
    furniture = [n for n in names if n not in ("floor", "ceiling", "wall", "outdoor", "light", "window frame",
                                               "door", "handle", "books", "cushion", "lampshade")]
    assert 5 <= len(furniture) <= 40
    assert 1 <= len(a.lights) <= 3
    W, D, H = a.room
    assert np.all(a.lights[:, 2] < H) and np.all(a.lights[:, 2] > 0)
    # corner normals are unit vectors
    np.testing.assert_allclose(np.linalg.norm(a.corner_normals, axis=-1), 1.0, atol=1e-5)


def test_cameras_see_the_room_and_shading_has_cast_shadows():
    scene = generate_room(np.random.default_rng(3))
    caster = MeshRaycaster(scene.vertices, scene.triangles, object_ids=scene.object_ids,
                           corner_normals=scene.corner_normals)
    Ks = Intrinsics(60.0, 60.0, 31.5, 23.5, 64, 48)
    poses = sample_camera_poses(scene, np.random.default_rng(4), 3, caster=caster, intrinsics=Ks)
    for T in poses:
        W, D, H = scene.room
        assert 0 < T[0, 3] < W and 0 < T[1, 3] < D and 0.9 < T[2, 3] < H
        view = caster.render(Ks, T)
        assert np.all(view.depth > 0)  # closed room + outdoor box: every ray hits something
        lit = shade_view(scene, caster, view, T, rng=np.random.default_rng(0), noise_std=0.0)
        dark = shade_view(scene, caster, view, T, rng=np.random.default_rng(0), noise_std=0.0, shadows=False)
        assert lit.dtype == np.uint8 and lit.shape == (48, 64, 3)
        # shadows only remove light: the shadowed image is nowhere brighter before exposure; after the same
        # auto-exposure it differs somewhere
        assert not np.array_equal(lit, dark)


def test_a_volume_large_enough_to_crash_extraction_is_warned_first(monkeypatch):
    """Open3D's marching cubes died with a segmentation fault (no message) on ~35k blocks: the user is told
    before it runs."""
    pytest.importorskip("open3d")
    import depthfill.render.fusion as fusion
    from depthfill.errors import InputWarning

    t = fusion.TSDFFusion(voxel_size=0.02)
    t.integrate(np.full((48, 64), 1.5, np.float32), (50, 50, 31.5, 23.5), np.eye(4))
    monkeypatch.setattr(fusion, "LARGE_VOLUME_BLOCKS", 10)
    with pytest.warns(InputWarning, match="Open3D's mesh extraction has crashed"):
        assert len(t.extract_mesh().triangles) > 0
