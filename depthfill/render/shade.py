"""A numpy shader for procedural scenes: procedural solid textures, Lambert + Blinn-Phong specular from point
lights with cast shadows (shadow rays), ambient light, auto-exposure, gamma, sensor noise. float32 throughout;
the shadow rays of all lights go to Embree in one call."""
from __future__ import annotations

import numpy as np

from .raycast import MeshRaycaster, RenderedView
from .scene import TEX_CHECKER, TEX_NOISE, TEX_PLANKS, TEX_STRIPES, Scene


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


def _hash_noise(x: np.ndarray, y: np.ndarray, z: np.ndarray, obj: np.ndarray) -> np.ndarray:
    """Cheap smooth 3D pseudo-noise in [0, 1] (sum of sines with object-dependent phases) at points (x, y, z),
    each (N,) float32."""
    ph = (obj.astype(np.float32) * np.float32(1.618)) % np.float32(6.283)
    n = (np.sin(x * 1.7 + ph) * np.sin(y * 2.3 - ph) * np.sin(z * 1.9 + 2 * ph)
         + 0.5 * np.sin(x * 5.1 + y * 3.7 + ph) * np.sin(z * 4.3 - x * 2.1)
         + 0.25 * np.sin(y * 11.3 + z * 9.1 - ph) * np.sin(x * 13.7))
    return np.clip(0.5 + n / 3.5, 0.0, 1.0)


def _texture_weight(x, y, z, obj: np.ndarray, mats: dict) -> np.ndarray:
    """(N,) float32 in [0, 1]: how much of ``albedo2`` the procedural texture puts at world points (x, y, z)."""
    tex = mats["texture"][obj]
    inv_s = 1.0 / np.maximum(mats["scale"][obj], np.float32(1e-3))
    w = np.zeros(len(obj), np.float32)
    for kind in (TEX_STRIPES, TEX_CHECKER, TEX_NOISE, TEX_PLANKS):
        m = np.flatnonzero(tex == kind)
        if not len(m):
            continue
        qx, qy, qz = x[m] * inv_s[m], y[m] * inv_s[m], z[m] * inv_s[m]
        if kind == TEX_STRIPES:
            w[m] = np.floor(qx + qy + qz) % 2
        elif kind == TEX_CHECKER:
            w[m] = (np.floor(qx) + np.floor(qy) + np.floor(qz)) % 2
        elif kind == TEX_NOISE:
            w[m] = _hash_noise(qx * 2, qy * 2, qz * 2, obj[m])
        else:  # planks
            plank = np.floor(qy * 2.0)
            grain = 0.5 + 0.5 * np.sin(qx * 12.0 + plank * 3.1 + 4 * np.sin(qy * 2.0))
            seam = ((qy * 2.0) % 1.0) < 0.04
            w[m] = np.where(seam, np.float32(1.0), 0.6 * grain * ((plank % 3) / 3.0 + 0.3))
    return np.clip(w, 0, 1, out=w)


def texture_albedo(points: np.ndarray, obj: np.ndarray, mats: dict) -> np.ndarray:
    """(N, 3) float32 albedo of (N, 3) world points (metres) on objects ``obj`` (N,) from the procedural
    textures."""
    P = np.asarray(points, np.float32)
    w = _texture_weight(P[:, 0], P[:, 1], P[:, 2], obj, mats)[:, None]
    a1 = mats["albedo"][obj]
    return a1 + (mats["albedo2"][obj] - a1) * w


def _gamma_u8(linear: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
    """uint8 of ``255 * clip(clip(linear, 0, 1) ** (1 / 2.2) + noise, 0, 1)``, rounded (float32, in place)."""
    g = np.clip(linear, 0, 1, out=linear)
    np.power(g, np.float32(1 / 2.2), out=g)
    if noise is not None:
        g += noise
        np.clip(g, 0, 1, out=g)
    g *= np.float32(255)
    g += np.float32(0.5)
    return g.astype(np.uint8)


def shade_view(scene: Scene, caster: MeshRaycaster, view: RenderedView, cam_to_world: np.ndarray, *,
               rng: np.random.Generator, mats: dict | None = None, ambient: float = 0.12,
               shadows: bool = True, noise_std: float = 0.01, photos: np.ndarray | None = None) -> np.ndarray:
    """Shade a rendered view.

    Args:
        scene: the scene (materials, lights).
        caster: its MeshRaycaster (for shadow rays).
        view: the RenderedView to shade (world points, camera-frame normals, object ids).
        cam_to_world: (4, 4) pose the view was rendered from.
        rng: for the sensor noise of the color image and the exposure jitter.
        mats: :func:`material_table` of the scene (computed when not given).
        ambient: ambient light as a fraction of the mean light intensity.
        shadows: cast shadow rays (one per light and lit pixel; all lights in one Embree call).
        noise_std: std of additive Gaussian noise on the 8-bit image, in [0, 1] units.
        photos: (P, S, S, 3) float32 linear-albedo photo patches (depthfill.render.photo); objects whose
            ``mats["photo"]`` entry is >= 0 wear that patch (tri-planar, ``mats["photo_scale"]`` metres per
            patch) instead of their procedural texture.

    Returns:
        (H, W, 3) uint8 sRGB-like image (gamma 2.2, auto-exposed).

    Notes:
        Radiance of a pixel with albedo a, specular weight ks, world normal n and view direction v, from
        lights l of intensity c_l at distance r_l in direction l_l, visible (v_l = 1) or shadowed (0)::

            a * (ambient * mean(c) + (1 - ks) * sum_l v_l max(n.l_l, 0) / r_l^2 c_l)
              + ks * sum_l v_l (n.h_l)^shininess / r_l^2 c_l,      h_l = normalise(l_l + v)

        Computed in float32 on one contiguous array per coordinate (x, y, z) of the visible pixels.
    """
    mats = mats or material_table(scene)
    H, W = view.depth.shape
    idx = np.flatnonzero(view.depth.reshape(-1) > 0)
    N = len(idx)
    obj = view.object_ids.reshape(-1)[idx]
    T = np.asarray(cam_to_world, np.float32)
    R, eye = T[:3, :3], T[:3, 3]
    Pt = np.ascontiguousarray(view.points.reshape(-1, 3)[idx].T)  # (3, N) world points
    nt = R @ view.normals.reshape(-1, 3)[idx].T  # (3, N) world normals, facing the camera
    px, py, pz = Pt
    nx, ny, nz = nt
    a1 = mats["albedo"][obj].T
    albedo = a1 + (mats["albedo2"][obj].T - a1) * _texture_weight(px, py, pz, obj, mats)  # (3, N)
    if photos is not None and "photo" in mats:
        from .photo import photo_albedo

        m = np.flatnonzero(mats["photo"][obj] >= 0)
        if len(m):
            albedo[:, m] = photo_albedo(Pt[:, m].T, nt[:, m].T, mats["photo"][obj[m]], mats["photo_scale"][obj[m]],
                                        photos).T
    lights = np.asarray(scene.lights, np.float32).reshape(-1, 3)
    colors = np.asarray(scene.light_colors, np.float32).reshape(-1, 3)
    L = len(lights)
    mean_I = float(np.mean(scene.light_colors)) if L else 0.0
    ks = mats["specular"][obj]
    # per light: cosine n.l and 1/r of every pixel
    cosl = np.empty((L, N), np.float32)
    inv_r = np.empty((L, N), np.float32)
    for k, (lx, ly, lz) in enumerate(lights):
        dx, dy, dz = lx - px, ly - py, lz - pz
        r = dx * dx
        r += dy * dy
        r += dz * dz
        np.maximum(r, np.float32(1e-4), out=r)
        np.sqrt(r, out=r)
        np.divide(np.float32(1), r, out=inv_r[k])
        c = nx * dx
        c += ny * dy
        c += nz * dz
        np.multiply(c, inv_r[k], out=cosl[k])
    em = mats["emissive"][obj]
    lit = (cosl > 0) & ~em  # (L, N); emissive surfaces are not shaded
    if shadows and L and N:
        # one shadow ray per lit (light, pixel) pair, light-major (coherent), from just above the surface
        pair = np.flatnonzero(lit)
        k_of = pair // N
        i_of = pair - k_of * N
        rays = np.empty((len(pair), 6), np.float32)
        o = np.ascontiguousarray((Pt + nt * np.float32(2e-3)).T)  # (N, 3)
        rays[:, :3] = o[i_of]
        np.subtract(lights[k_of], rays[:, :3], out=rays[:, 3:])
        occ = caster.occluded_rays(rays, tfar=0.999)
        lit.reshape(-1)[pair[occ]] = False
    inv_r2 = inv_r * inv_r
    wdiff = np.where(lit, cosl * inv_r2, np.float32(0))  # (L, N)
    irr = colors.T @ wdiff  # (3, N)
    irr *= 1 - ks
    irr += np.float32(ambient * mean_I)
    rad = albedo * irr  # (3, N)
    glossy = np.flatnonzero((ks > 0.03) & lit.any(axis=0))
    if len(glossy):
        gx, gy, gz = Pt[:, glossy]
        mx, my, mz = nt[:, glossy]
        vx, vy, vz = eye[0] - gx, eye[1] - gy, eye[2] - gz
        inv_v = 1.0 / np.maximum(np.sqrt(vx * vx + vy * vy + vz * vz), np.float32(1e-9))
        vx *= inv_v
        vy *= inv_v
        vz *= inv_v
        shin = mats["shininess"][obj[glossy]]
        spec = np.zeros((L, len(glossy)), np.float32)
        for k, (lx, ly, lz) in enumerate(lights):
            ir = inv_r[k, glossy]
            hx, hy, hz = (lx - gx) * ir + vx, (ly - gy) * ir + vy, (lz - gz) * ir + vz
            ndh = (mx * hx + my * hy + mz * hz) / np.maximum(np.sqrt(hx * hx + hy * hy + hz * hz), np.float32(1e-9))
            np.clip(ndh, 0, 1, out=ndh)
            spec[k] = np.where(lit[k, glossy], np.power(ndh, shin) * (ir * ir), np.float32(0))
        rad[:, glossy] += (colors.T @ spec) * ks[glossy]
    rad[:, em] = albedo[:, em] * np.float32(1.5 * max(mean_I, 1e-3))
    tr = mats["transparent"][obj]
    rad[:, tr] = rad[:, tr] * np.float32(0.5) + np.float32(0.35 * mean_I)  # glass: washed out, bright
    # auto-exposure: put the 90th percentile of luminance near 0.8 (with a little jitter)
    p90 = float(np.percentile(rad.sum(axis=0) / 3, 90)) if N else 1.0
    scale = 0.8 / max(p90, 1e-6) * float(rng.uniform(0.8, 1.15))
    img = np.zeros((H * W, 3), np.float32)
    img[idx] = rad.T * np.float32(scale)
    noise = rng.standard_normal((H * W, 3), dtype=np.float32) * np.float32(noise_std) if noise_std > 0 else None
    return _gamma_u8(img, noise).reshape(H, W, 3)
