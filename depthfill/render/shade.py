"""A numpy shader for procedural scenes: procedural solid textures, Lambert + Blinn-Phong specular from point
lights with cast shadows (shadow rays), ambient light, auto-exposure, gamma, sensor noise."""
from __future__ import annotations

import numpy as np

from .raycast import MeshRaycaster, RenderedView
from .scene import TEX_CHECKER, TEX_NOISE, TEX_PLAIN, TEX_PLANKS, TEX_STRIPES, Scene


def material_table(scene: Scene) -> dict[str, np.ndarray]:
    """Per-object material arrays (index = object id)."""
    M = scene.materials
    return {
        "albedo": np.array([m.albedo for m in M], np.float32),
        "albedo2": np.array([m.albedo2 for m in M], np.float32),
        "texture": np.array([m.texture for m in M], np.int64),
        "scale": np.array([m.texture_scale for m in M], np.float32),
        "specular": np.array([m.specular for m in M], np.float32),
        "shininess": np.array([m.shininess for m in M], np.float32),
        "ir_albedo": np.array([m.ir_albedo for m in M], np.float32),
        "transparent": np.array([m.transparent for m in M], bool),
        "emissive": np.array([m.emissive for m in M], bool),
    }


def _hash_noise(p: np.ndarray, obj: np.ndarray) -> np.ndarray:
    """Cheap smooth 3D pseudo-noise in [0, 1] (sum of sines with object-dependent phases)."""
    ph = (obj.astype(np.float32) * 1.618) % 6.283
    n = (np.sin(p[:, 0] * 1.7 + ph) * np.sin(p[:, 1] * 2.3 - ph) * np.sin(p[:, 2] * 1.9 + 2 * ph)
         + 0.5 * np.sin(p[:, 0] * 5.1 + p[:, 1] * 3.7 + ph) * np.sin(p[:, 2] * 4.3 - p[:, 0] * 2.1)
         + 0.25 * np.sin(p[:, 1] * 11.3 + p[:, 2] * 9.1 - ph) * np.sin(p[:, 0] * 13.7))
    return np.clip(0.5 + n / 3.5, 0.0, 1.0)


def texture_albedo(points: np.ndarray, obj: np.ndarray, mats: dict) -> np.ndarray:
    """(N, 3) albedo of (N, 3) world points on objects ``obj`` (N,) from the procedural textures."""
    a1 = mats["albedo"][obj]
    a2 = mats["albedo2"][obj]
    tex = mats["texture"][obj]
    s = np.maximum(mats["scale"][obj], 1e-3)[:, None]
    q = points / s
    w = np.zeros(len(obj), np.float32)
    m = tex == TEX_STRIPES
    if m.any():
        w[m] = (np.floor(q[m, 0] + q[m, 1] + q[m, 2]) % 2).astype(np.float32)
    m = tex == TEX_CHECKER
    if m.any():
        w[m] = ((np.floor(q[m, 0]) + np.floor(q[m, 1]) + np.floor(q[m, 2])) % 2).astype(np.float32)
    m = tex == TEX_NOISE
    if m.any():
        w[m] = _hash_noise(q[m] * 2.0, obj[m])
    m = tex == TEX_PLANKS
    if m.any():
        plank = np.floor(q[m, 1] * 2.0)
        grain = 0.5 + 0.5 * np.sin(q[m, 0] * 12.0 + plank * 3.1 + 4 * np.sin(q[m, 1] * 2.0))
        seam = ((q[m, 1] * 2.0) % 1.0) < 0.04
        w[m] = np.where(seam, 1.0, 0.6 * grain * ((plank % 3) / 3.0 + 0.3))
    w = np.clip(w, 0, 1)[:, None]
    return a1 * (1 - w) + a2 * w


def shade_view(scene: Scene, caster: MeshRaycaster, view: RenderedView, cam_to_world: np.ndarray, *,
               rng: np.random.Generator, mats: dict | None = None, ambient: float = 0.12,
               shadows: bool = True, noise_std: float = 0.01) -> np.ndarray:
    """Shade a rendered view.

    Args:
        scene: the scene (materials, lights).
        caster: its MeshRaycaster (for shadow rays).
        view: the RenderedView to shade (world points, camera-frame normals, object ids).
        cam_to_world: (4, 4) pose the view was rendered from.
        rng: for the sensor noise of the color image and the exposure jitter.
        ambient: ambient light as a fraction of the mean light intensity.
        shadows: cast shadow rays (one per light per pixel).
        noise_std: std of additive Gaussian noise on the 8-bit image, in [0, 1] units.

    Returns:
        (H, W, 3) uint8 sRGB-like image (gamma 2.2, auto-exposed).
    """
    mats = mats or material_table(scene)
    H, W = view.depth.shape
    ok = (view.depth > 0).reshape(-1)
    idx = np.flatnonzero(ok)
    P = view.points.reshape(-1, 3)[idx]
    obj = view.object_ids.reshape(-1)[idx]
    R = np.asarray(cam_to_world, np.float32)[:3, :3]
    eye = np.asarray(cam_to_world, np.float32)[:3, 3]
    n = view.normals.reshape(-1, 3)[idx] @ R.T  # world frame, facing the camera
    albedo = texture_albedo(P, obj, mats).astype(np.float32)
    V = eye - P
    V /= np.maximum(np.sqrt(np.einsum("ij,ij->i", V, V)), 1e-9)[:, None]
    mean_I = float(np.mean(scene.light_colors))
    rad = albedo * np.float32(ambient * mean_I)
    ks = mats["specular"][obj]
    shin = mats["shininess"][obj]
    glossy = np.flatnonzero(ks > 0.03)
    origin = P + n * np.float32(2e-3)
    for Lp, Lc in zip(scene.lights.astype(np.float32), scene.light_colors.astype(np.float32)):
        Ld = Lp - P
        dist2 = np.maximum(np.einsum("ij,ij->i", Ld, Ld), 1e-4)
        Ldir = Ld / np.sqrt(dist2)[:, None]
        ndl = np.einsum("ij,ij->i", n, Ldir)
        lit = ndl > 0
        if shadows and lit.any():
            li = np.flatnonzero(lit)
            occ = caster.occluded(origin[li], Lp - origin[li], tfar=0.999)
            lit[li[occ]] = False
        w = np.where(lit, np.maximum(ndl, 0) / dist2, 0).astype(np.float32)
        rad += albedo * ((1 - ks) * w)[:, None] * Lc
        if len(glossy):
            g = glossy[lit[glossy]]
            Hv = Ldir[g] + V[g]
            Hv /= np.maximum(np.sqrt(np.einsum("ij,ij->i", Hv, Hv)), 1e-9)[:, None]
            sp = np.power(np.clip(np.einsum("ij,ij->i", n[g], Hv), 0, 1), shin[g])
            rad[g] += (ks[g] * sp / dist2[g])[:, None] * Lc
    em = mats["emissive"][obj]
    rad[em] = albedo[em] * 1.5 * max(mean_I, 1e-3)
    tr = mats["transparent"][obj]
    rad[tr] = rad[tr] * 0.5 + 0.35 * mean_I  # glass: washed out, bright
    img = np.zeros((H * W, 3), np.float32)
    img[idx] = rad
    # auto-exposure: put the 90th percentile of luminance near 0.8 (with a little jitter)
    lum = img[idx].mean(axis=1) if len(idx) else np.ones(1)
    scale = 0.8 / max(float(np.percentile(lum, 90)), 1e-6) * float(rng.uniform(0.8, 1.15))
    img = np.clip(img * scale, 0, 1) ** (1 / 2.2)
    img += rng.normal(0, noise_std, img.shape).astype(np.float32)
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8).reshape(H, W, 3)
