"""The "TGV" baseline: anisotropic TGV^2 depth inpainting guided by color (Ferstl et al., ICCV 2013),
solved with the first-order primal-dual algorithm of Chambolle & Pock (2011)."""
from __future__ import annotations

import numpy as np
import scipy.ndimage as ndi

from ..errors import InputError
from ._common import check_inputs, gray01, positive


def _dx(a):
    out = np.zeros_like(a)
    out[:, :-1] = a[:, 1:] - a[:, :-1]
    return out


def _dy(a):
    out = np.zeros_like(a)
    out[:-1] = a[1:] - a[:-1]
    return out


def _dxT_neg(p):
    """-dx^T p (the backward-difference divergence along u, matching _dx's Neumann boundary)."""
    out = np.empty_like(p)
    out[:, 0] = p[:, 0]
    out[:, 1:-1] = p[:, 1:-1] - p[:, :-2]
    out[:, -1] = -p[:, -2]
    return out


def _dyT_neg(p):
    out = np.empty_like(p)
    out[0] = p[0]
    out[1:-1] = p[1:-1] - p[:-2]
    out[-1] = -p[-2]
    return out


def diffusion_tensor(gray: np.ndarray, *, beta: float = 9.0, gamma: float = 0.85) -> tuple[np.ndarray, ...]:
    """Ferstl's anisotropic diffusion tensor T^(1/2) = exp(-beta |grad I|^gamma) n n^T + n_perp n_perp^T.

    Args:
        gray: (H, W) float guide intensity in [0, 1].
        beta, gamma: edge sharpness and exponent.

    Returns:
        (a, b, c): (H, W) entries of the symmetric 2x2 tensor [[a, c], [c, b]] acting on (d/du, d/dv)
        vectors; the identity where the guide is flat.
    """
    gx, gy = _dx(gray), _dy(gray)
    mag = np.hypot(gx, gy)
    safe = np.where(mag > 0, mag, 1.0)
    nx, ny = np.where(mag > 0, gx / safe, 1.0), np.where(mag > 0, gy / safe, 0.0)
    s = np.exp(-beta * mag ** gamma)
    return s * nx * nx + ny * ny, s * ny * ny + nx * nx, (s - 1.0) * nx * ny


def fill_tgv(color, raw_depth, intrinsics=None, *, alpha1: float = 0.005, alpha0: float = 0.01,
             data_weight: float = 100.0, beta: float = 9.0, gamma: float = 0.85, n_iter: int = 300,
             init: str = "smooth") -> np.ndarray:
    """Fill holes by anisotropic TGV^2 regularisation guided by the color image (Ferstl et al. 2013).

    Args:
        color: (H, W, 3) uint8 RGB guide, registered with the depth.
        raw_depth: (H, W) float metres, 0 = missing; at least one observed pixel.
        intrinsics: ignored.
        alpha1: weight of the first-order term |T^(1/2) (grad u - v)|.
        alpha0: weight of the second-order term |eps(v)| (symmetrised gradient); alpha0 / alpha1 sets how
            strongly piecewise-affine (rather than piecewise-constant) the fill is.
        data_weight: lambda of the data term lambda * sum_obs (u - D0)^2 (depth divided by the largest
            observed depth, so every parameter is unit-free).
        beta, gamma: tensor parameters (Ferstl's 9 and 0.85), guide = Matlab rgb2gray of the color in [0, 1].
        n_iter: primal-dual iterations (about 2 ms each at 320x240). From the Laplace initial guess 300 are
            enough for the held-out error to settle; from "nearest", holes tens of pixels wide need ~1000.
        init: initial u, "smooth" (the Laplace fill of fill_pde, method 0: one sparse solve, ~0.1 s) or
            "nearest" (nearest observed depth).

    Returns:
        (H, W) float32 metres at every pixel; observed pixels are smoothed slightly (the data term is soft).

    Notes:
        Energy: ``min_{u, v} alpha1 |T^(1/2)(grad u - v)|_1 + alpha0 |eps(v)|_1 + data_weight |w (u - D0)|^2``
        with w = observed mask, forward differences with Neumann boundaries, isotropic (2-norm) coupling
        per pixel. Chambolle-Pock with tau = sigma = 1/sqrt(12) (||K||^2 <= 12 since |T^(1/2)| <= 1) and
        theta = 1, u and v over-relaxed. A constant depth is a fixed point. The defaults were set by a
        held-out-pixel check on a 7-Scenes frame (docs/baselines.md); Ferstl et al. tuned theirs for
        upsampling, not for hole filling. alpha0 / alpha1 = 2 as is usual for TGV^2; alpha1 small against
        data_weight keeps observed pixels within ~0.1 mm RMS of the input.
    """
    for name, val in (("alpha1", alpha1), ("alpha0", alpha0), ("data_weight", data_weight),
                      ("beta", beta), ("gamma", gamma)):
        positive(name, val, allow_zero=name in ("beta",))
    if int(n_iter) != n_iter or n_iter < 1:
        raise InputError(f"n_iter must be a positive integer, got {n_iter!r}")
    if init not in ("nearest", "smooth"):
        raise InputError(f"init must be 'nearest' or 'smooth', got {init!r}")
    c, d = check_inputs(color, raw_depth, needs_color=True)
    if min(d.shape) < 2:
        raise InputError(f"tgv needs an image of at least 2x2 pixels (its gradients and tensor), got "
                         f"{d.shape[1]}x{d.shape[0]}")
    scale = float(d.max())
    obs = d > 0
    f = d / scale
    if init == "nearest":
        idx = ndi.distance_transform_edt(~obs, return_distances=False, return_indices=True)
        u = f[idx[0], idx[1]].copy()
    else:
        from .pde import fill_pde

        u = fill_pde(None, d).astype(np.float64) / scale
    # float32 iterations: twice as fast, and ample for a fill scored at ~1e-3 relative
    u = u.astype(np.float32)
    f = f.astype(np.float32)
    a, b, cc = (t.astype(np.float32) for t in diffusion_tensor(gray01(c), beta=beta, gamma=gamma))
    tau = sigma = np.float32(1.0 / np.sqrt(12.0))
    lw = (data_weight * obs).astype(np.float32)
    vx, vy = np.zeros_like(u), np.zeros_like(u)
    px, py = np.zeros_like(u), np.zeros_like(u)
    q1, q2, q3 = np.zeros_like(u), np.zeros_like(u), np.zeros_like(u)
    ub, vbx, vby = u.copy(), vx.copy(), vy.copy()
    denom = 1.0 + 2.0 * tau * lw
    for _ in range(int(n_iter)):
        # dual ascent, then projection on the alpha balls
        rx, ry = _dx(ub) - vbx, _dy(ub) - vby
        px += sigma * (a * rx + cc * ry)
        py += sigma * (cc * rx + b * ry)
        np.divide(1.0, np.maximum(1.0, np.hypot(px, py) / alpha1), out=rx)
        px *= rx
        py *= rx
        q1 += sigma * _dx(vbx)
        q2 += sigma * _dy(vby)
        q3 += sigma * 0.5 * (_dy(vbx) + _dx(vby))
        nq = np.maximum(1.0, np.sqrt(q1 * q1 + q2 * q2 + 2.0 * q3 * q3) / alpha0)
        q1 /= nq
        q2 /= nq
        q3 /= nq
        # primal descent, data-term prox, over-relaxation
        tpx, tpy = a * px + cc * py, cc * px + b * py
        u_old, vx_old, vy_old = u, vx, vy
        u = (u + tau * (_dxT_neg(tpx) + _dyT_neg(tpy)) + 2.0 * tau * lw * f) / denom
        vx = vx + tau * (tpx + _dxT_neg(q1) + _dyT_neg(q3))
        vy = vy + tau * (tpy + _dyT_neg(q2) + _dxT_neg(q3))
        ub = 2.0 * u - u_old
        vbx = 2.0 * vx - vx_old
        vby = 2.0 * vy - vy_old
    return (u.astype(np.float64) * scale).astype(np.float32)
