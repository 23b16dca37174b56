"""The vectorised float32 shader against a plain per-light float64 reference of the same formula."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("open3d")

from depthfill.render.raycast import MeshRaycaster  # noqa: E402
from depthfill.render.scene import generate_room, sample_camera_poses  # noqa: E402
from depthfill.render.shade import material_table, shade_view, texture_albedo  # noqa: E402
from depthfill.types import Intrinsics  # noqa: E402

Ks = Intrinsics(80.0, 80.0, 39.5, 31.5, 80, 64)


def reference_shade(scene, caster, view, T, rng, *, ambient=0.12, shadows=True):
    """Per light, one shadow-ray call each, float64 (the formula of shade_view's Notes), no sensor noise."""
    mats = material_table(scene)
    H, W = view.depth.shape
    ok = view.depth.reshape(-1) > 0
    P = view.points.reshape(-1, 3)[ok].astype(np.float64)
    obj = view.object_ids.reshape(-1)[ok]
    R, eye = T[:3, :3], T[:3, 3]
    n = view.normals.reshape(-1, 3)[ok].astype(np.float64) @ R.T
    albedo = texture_albedo(P.astype(np.float32), obj, mats).astype(np.float64)
    ks = mats["specular"][obj].astype(np.float64)
    shin = mats["shininess"][obj].astype(np.float64)
    mean_I = float(np.mean(scene.light_colors))
    rad = albedo * ambient * mean_I
    V = eye - P
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    for Lp, Lc in zip(scene.lights, scene.light_colors):
        Ld = Lp - P
        d2 = np.maximum((Ld * Ld).sum(1), 1e-4)
        Ldir = Ld / np.sqrt(d2)[:, None]
        ndl = (n * Ldir).sum(1)
        lit = ndl > 0
        if shadows:
            o = P + 2e-3 * n
            lit &= ~caster.occluded(o, Lp - o, tfar=0.999)
        rad += albedo * ((1 - ks) * np.where(lit, ndl, 0) / d2)[:, None] * Lc
        h = Ldir + V
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        sp = np.clip((n * h).sum(1), 0, 1) ** shin
        rad += (np.where(lit & (ks > 0.03), ks * sp, 0) / d2)[:, None] * Lc
    em, tr = mats["emissive"][obj], mats["transparent"][obj]
    rad[em] = albedo[em] * 1.5 * max(mean_I, 1e-3)
    rad[tr] = rad[tr] * 0.5 + 0.35 * mean_I
    scale = 0.8 / max(float(np.percentile(rad.mean(1), 90)), 1e-6) * float(rng.uniform(0.8, 1.15))
    img = np.zeros((H * W, 3))
    img[ok] = rad * scale
    return (np.clip(img, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8).reshape(H, W, 3)


@pytest.mark.parametrize("seed", [3, 11])
def test_shader_matches_per_light_reference(seed):
    scene = generate_room(np.random.default_rng(seed))
    caster = MeshRaycaster(scene.vertices, scene.triangles, object_ids=scene.object_ids,
                           corner_normals=scene.corner_normals, nthreads=1)
    poses = sample_camera_poses(scene, np.random.default_rng(seed + 1), 2, caster=caster, intrinsics=Ks)
    for T in poses:
        view = caster.render(Ks, T)
        for shadows in (True, False):
            got = shade_view(scene, caster, view, T, rng=np.random.default_rng(0), noise_std=0.0, shadows=shadows)
            want = reference_shade(scene, caster, view, T, np.random.default_rng(0), shadows=shadows)
            d = np.abs(got.astype(int) - want.astype(int))
            # float32 vs float64 rounding: at most one 8-bit level, and rarely
            assert d.max() <= 1 and (d > 0).mean() < 0.01, (d.max(), (d > 0).mean())


def test_one_shadow_call_equals_per_ray_calls():
    scene = generate_room(np.random.default_rng(5))
    caster = MeshRaycaster(scene.vertices, scene.triangles, object_ids=scene.object_ids)
    rng = np.random.default_rng(0)
    o = rng.uniform([0.3, 0.3, 0.2], [2.5, 2.5, 2.0], (500, 3)).astype(np.float32)
    d = (scene.lights[rng.integers(len(scene.lights), size=500)] - o).astype(np.float32)
    packed = caster.occluded_rays(np.concatenate([o, d], axis=1), tfar=0.999)
    np.testing.assert_array_equal(packed, caster.occluded(o, d, tfar=0.999))
    assert 0 < packed.mean() < 1  # furniture hides some of the lights from some of the points
    assert caster.occluded_rays(np.zeros((0, 6), np.float32)).shape == (0,)
