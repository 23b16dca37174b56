"""The "Fast bilateral solver" baseline (Barron & Poole, ECCV 2016), in numpy/scipy.

OpenCV contrib's ``cv2.ximgproc.fastBilateralSolverFilter`` is the intended implementation, but the pip
wheels (opencv-contrib-python-headless 5.0) are built without Eigen and the call raises "needs to be
compiled with EIGEN". :func:`fill_fast_bilateral` uses OpenCV's function when it works (``backend="opencv"``
or ``"auto"``) and otherwise this module's implementation of the same algorithm (the simplified bilateral
grid of the paper and of OpenCV: nearest-vertex splat/slice, bistochastisation, Jacobi-preconditioned CG),
with OpenCV's default parameters.
"""
from __future__ import annotations

import numpy as np
import scipy.ndimage as ndi
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import InputError
from ._common import check_inputs, positive

# JPEG YCbCr (0-255), as in Barron & Poole's reference notebook; OpenCV converts the guide to YCrCb.
_RGB_TO_YUV = np.array([[0.299, 0.587, 0.114], [-0.168736, -0.331264, 0.5], [0.5, -0.418688, -0.081312]])
_YUV_OFFSET = np.array([0.0, 128.0, 128.0])


def bilateral_grid(color: np.ndarray, *, sigma_spatial: float = 8.0, sigma_luma: float = 8.0,
                   sigma_chroma: float = 8.0) -> tuple[sp.csr_matrix, list[sp.csr_matrix]]:
    """Simplified bilateral grid of an RGB guide.

    Args:
        color: (H, W, 3) uint8 RGB.
        sigma_spatial: grid cell size in pixels; sigma_luma, sigma_chroma: cell sizes in Y and in Cb/Cr
            (0-255 units).

    Returns:
        (S, blurs): S is the (n_vertices, H*W) 0/1 splat matrix (each pixel to its cell, pixels row-major);
        blurs holds one symmetric (n_vertices, n_vertices) 0/1 matrix per grid dimension (5) linking each
        vertex to its existing neighbours at +-1 along that dimension.
    """
    H, W = color.shape[:2]
    yuv = color.reshape(-1, 3).astype(np.float64) @ _RGB_TO_YUV.T + _YUV_OFFSET
    v, u = np.divmod(np.arange(H * W), W)
    coords = np.stack([(u / sigma_spatial).astype(np.int64), (v / sigma_spatial).astype(np.int64),
                       (yuv[:, 0] / sigma_luma).astype(np.int64), (yuv[:, 1] / sigma_chroma).astype(np.int64),
                       (yuv[:, 2] / sigma_chroma).astype(np.int64)], axis=1)
    coords -= coords.min(axis=0)
    base = int(coords.max()) + 3
    weights = base ** np.arange(5, dtype=np.int64)
    keys = (coords + 1) @ weights          # +1: a neighbour at -1 stays >= 0
    uniq, inverse = np.unique(keys, return_inverse=True)
    nv = uniq.size
    S = sp.csr_matrix((np.ones(H * W), (inverse.ravel(), np.arange(H * W))), shape=(nv, H * W))
    blurs = []
    for dim in range(5):
        nb = uniq + weights[dim]
        pos = np.minimum(np.searchsorted(uniq, nb), nv - 1)
        ok = uniq[pos] == nb
        i, j = np.flatnonzero(ok), pos[ok]
        B = sp.csr_matrix((np.ones(i.size), (i, j)), shape=(nv, nv))
        blurs.append(B + B.T)
    return S, blurs


def _fbs_numpy(color, target, confidence, init, *, sigma_spatial, sigma_luma, sigma_chroma, lam, num_iter,
               max_tol, bistochastize_iter=10):
    S, blurs = bilateral_grid(color, sigma_spatial=sigma_spatial, sigma_luma=sigma_luma,
                              sigma_chroma=sigma_chroma)
    nv = S.shape[0]
    B = 2.0 * len(blurs) * sp.identity(nv, format="csr") + sum(blurs)   # the grid's [1 2 1] blur
    m = np.asarray(S.sum(axis=1)).ravel()                               # pixels per vertex
    n = np.ones(nv)
    for _ in range(bistochastize_iter):
        n = np.sqrt(n * m / (B @ n))
    # A_smooth = diag(n * Bn) - Dn B Dn: the bistochastised Dm - Dn B Dn with Dm replaced by its
    # converged value n * Bn, so that rows sum to zero exactly and constants are preserved.
    Dn = sp.diags(n)
    A_smooth = sp.diags(n * (B @ n)) - Dn @ B @ Dn
    c = confidence.ravel()
    w = S @ c
    A = (lam * A_smooth + sp.diags(w)).tocsr()
    b = S @ (c * target.ravel())
    y0 = (S @ init.ravel()) / m
    M = sp.diags(1.0 / np.maximum(A.diagonal(), 1e-5))
    y, _ = spla.cg(A, b, x0=y0, rtol=max_tol, maxiter=num_iter, M=M)
    return (S.T @ y).reshape(target.shape)


def fill_fast_bilateral(color, raw_depth, intrinsics=None, *, sigma_spatial: float = 8.0,
                        sigma_luma: float = 8.0, sigma_chroma: float = 8.0, lam: float = 128.0,
                        num_iter: int = 25, max_tol: float = 1e-5, backend: str = "auto") -> np.ndarray:
    """Fill holes with the fast bilateral solver, confidence = observed mask.

    Args:
        color: (H, W, 3) uint8 RGB guide, registered with the depth.
        raw_depth: (H, W) float metres, 0 = missing; at least one observed pixel.
        intrinsics: ignored.
        sigma_spatial, sigma_luma, sigma_chroma: bilateral grid cell sizes (pixels; 0-255 grey levels);
            defaults are OpenCV's (8, 8, 8).
        lam: smoothness strength lambda (OpenCV's default 128).
        num_iter, max_tol: conjugate-gradient iterations and relative tolerance (OpenCV's 25, 1e-5).
        backend: "auto" (OpenCV when it is built with Eigen, else numpy), "opencv" or "numpy".

    Returns:
        (H, W) float32 metres at every pixel; observed pixels are smoothed too (the output is sliced from
        the grid's vertices, so it is constant within a grid cell).

    Notes:
        numpy backend: minimise ``lam * y^T A_smooth y + sum_p c_p (S^T y - t)_p^2`` over grid vertices y
        (``A_smooth`` the bistochastised bilateral-space Laplacian), by CG from an initial guess that splats
        the nearest-observed fill; vertices cut off from every observed one keep that initial value. It
        differs from OpenCV in two details: OpenCV initialises with its fast global smoother, and we
        replace ``Dm`` by ``diag(n * B n)`` after bistochastisation so that constants are preserved exactly.
    """
    if backend not in ("auto", "opencv", "numpy"):
        raise InputError(f"backend must be 'auto', 'opencv' or 'numpy', got {backend!r}")
    for name, val in (("sigma_spatial", sigma_spatial), ("sigma_luma", sigma_luma),
                      ("sigma_chroma", sigma_chroma), ("lam", lam), ("max_tol", max_tol)):
        positive(name, val)
    if int(num_iter) != num_iter or num_iter < 1:
        raise InputError(f"num_iter must be a positive integer, got {num_iter!r}")
    c, d = check_inputs(color, raw_depth, needs_color=True)
    conf = (d > 0).astype(np.float64)
    if backend in ("auto", "opencv"):
        import cv2

        try:
            out = cv2.ximgproc.fastBilateralSolverFilter(
                np.ascontiguousarray(c[..., ::-1]), d.astype(np.float32), conf.astype(np.float32),
                sigma_spatial=float(sigma_spatial), sigma_luma=float(sigma_luma),
                sigma_chroma=float(sigma_chroma), lambda_=float(lam), num_iter=int(num_iter),
                max_tol=float(max_tol))
            return np.asarray(out, dtype=np.float32)
        except cv2.error as exc:
            if backend == "opencv":
                raise InputError(f"OpenCV's fastBilateralSolverFilter is unavailable here ({exc}); "
                                 "use backend='numpy'") from None
    idx = ndi.distance_transform_edt(d == 0, return_distances=False, return_indices=True)
    init = d[idx[0], idx[1]]
    out = _fbs_numpy(c, d, conf, init, sigma_spatial=float(sigma_spatial), sigma_luma=float(sigma_luma),
                     sigma_chroma=float(sigma_chroma), lam=float(lam), num_iter=int(num_iter),
                     max_tol=float(max_tol))
    return out.astype(np.float32)
