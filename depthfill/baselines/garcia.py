"""Garcia's DCT-based penalised least squares inpainting (inpaintn, Garcia 2010 / Wang et al. 2012)."""
from __future__ import annotations

import numpy as np
import scipy.fft
import scipy.ndimage as ndi

from ..errors import InputError
from ._common import check_inputs, positive


def fill_garcia(color, raw_depth, intrinsics=None, *, n_iter: int = 100, s_start: float = 3.0,
                s_end: float = -6.0, order: int = 2, relaxation: float = 2.0) -> np.ndarray:
    """Fill holes with Damien Garcia's ``inpaintn`` (DCT penalised least squares, weights = observed mask).

    Args:
        color: ignored (may be None); accepted for the common baseline signature.
        raw_depth: (H, W) float metres, 0 = missing; at least one observed pixel.
        intrinsics: ignored.
        n_iter: iterations (inpaintn's ``n``, default 100).
        s_start, s_end: log10 of the smoothing parameter s at the first and last iteration; s decreases
            log-uniformly (inpaintn: 10^3 -> 10^-6 with the nearest-neighbour initial guess).
        order: m, the power of the DCT Laplacian eigenvalues (inpaintn's default 2: a bi-Laplacian prior).
        relaxation: over-relaxation factor RF (inpaintn: 2).

    Returns:
        (H, W) float32 metres; observed pixels are returned unchanged (inpaintn's final ``y(W) = x(W)``).

    Notes:
        Each iteration: ``y <- RF * idctn(Gamma * dctn(W * (x - y) + y)) + (1 - RF) * y`` with
        ``Gamma = 1 / (1 + s * Lambda^m)``, ``Lambda = 2 (2 - cos(pi i / H) - cos(pi j / W))`` (eigenvalues
        of the Neumann Laplacian, which the orthonormal DCT-II diagonalises), W = 1 on observed pixels.
        The initial guess is the nearest observed value (inpaintn uses bwdist). Linear in the depth, so
        the result is independent of the depth unit; a constant is preserved exactly.
        Reference: D. Garcia, "Robust smoothing of gridded data in one and higher dimensions with missing
        values", CSDA 2010; inpaintn.m (MATLAB File Exchange #27994).
    """
    if int(n_iter) != n_iter or n_iter < 1:
        raise InputError(f"n_iter must be a positive integer, got {n_iter!r}")
    positive("relaxation", relaxation)
    for name, v in (("s_start", s_start), ("s_end", s_end)):  # log10 of s: any finite number
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v):
            raise InputError(f"{name} must be a finite number (log10 of the smoothing parameter), got {v!r}")
    if int(order) != order or order < 1:
        raise InputError(f"order must be a positive integer, got {order!r}")
    _, d = check_inputs(color, raw_depth, needs_color=False)
    H, W = d.shape
    Wm = d > 0
    if Wm.all():
        return d.astype(np.float32)
    # nearest-neighbour initial guess
    idx = ndi.distance_transform_edt(~Wm, return_distances=False, return_indices=True)
    y = d[idx[0], idx[1]]
    lam = 2.0 * (2.0 - np.cos(np.pi * np.arange(H) / H)[:, None] - np.cos(np.pi * np.arange(W) / W)[None, :])
    lam = lam ** int(order)
    x = np.where(Wm, d, 0.0)
    Wf = Wm.astype(np.float64)
    for s in np.logspace(s_start, s_end, int(n_iter)):
        gamma = 1.0 / (1.0 + s * lam)
        z = scipy.fft.idctn(gamma * scipy.fft.dctn(Wf * (x - y) + y, norm="ortho"), norm="ortho")
        y = relaxation * z + (1.0 - relaxation) * y
    y[Wm] = d[Wm]
    return y.astype(np.float32)
