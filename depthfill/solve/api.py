"""One-call depth solve: assemble the depth2depth energy, solve it, return depth and a SolverInfo."""
from __future__ import annotations

import time

import numpy as np

from .._checks import as_depth, check_fits_in_memory, check_number
from ..errors import InputError, SolverError
from ..types import SOLVE_DEFAULTS as _D
from ..types import IntrinsicsLike, SolverInfo, as_intrinsics
from . import _kernels
from .assemble import assemble_system
from .backends import solve_spd
from .refill import underconstrained_regions
from .schur import schur_cg_solve


def solve_depth(raw_depth: np.ndarray, normals: np.ndarray | None = None, occlusion_weight: np.ndarray | None = None,
                intrinsics: IntrinsicsLike | None = None, *,
                data_weight: float = _D.data_weight, smoothness_weight: float = _D.smoothness_weight,
                tangent_weight: float = _D.tangent_weight, derivative_weight: float = _D.derivative_weight,
                depth_derivatives: np.ndarray | None = None, derivative_pixel_weight: np.ndarray | None = None,
                scale_tangent_by_fx: bool = _D.scale_tangent_by_fx, backend: str = _D.backend,
                reuse_symbolic: bool = _D.reuse_symbolic, rtol: float = _D.rtol,
                depth_tol: float = _D.depth_tol) -> tuple[np.ndarray, SolverInfo]:
    """Complete a depth map by the paper's global optimisation (depth2depth).

    Args:
        raw_depth: (H, W) float metres, 0 (or NaN) = missing; at least 2x2 pixels, at least one observed.
        normals: (H, W, 3) unit surface normals in the OpenCV camera frame (x right, y down, z forward;
            camera-facing normals have n_z < 0). None = no tangent term (the "Smooth" baseline, or the
            "DD" representation together with ``depth_derivatives``).
        occlusion_weight: (H, W) in [0, 1] multiplying each pixel's tangent residuals, typically
            (1 - P_occlusion)^3; None = 1 (no boundary weighting).
        intrinsics: Intrinsics or (fx, fy, cx, cy) in pixels for this image size (needed with normals).
        data_weight, smoothness_weight, tangent_weight: lambda_D, lambda_S, lambda_N (residual weights,
            squared in the energy; the defaults, the paper's 1000, 0.001, 1, are those of
            :class:`depthfill.types.SolveOptions`).
        derivative_weight: weight of the depth-derivative residuals.
        depth_derivatives: optional (H, W, 8) predicted D(p) - D(p + o_k) in metres for the offsets
            ``depthfill.solve.OFFSETS8``; NaN = unknown.
        derivative_pixel_weight: optional (H, W) in [0, 1] multiplying the derivative residuals of each pixel
            (pass the occlusion weight for the paper's "DD / N+DD with boundaries"); None = 1.
        scale_tangent_by_fx: multiply tangent residuals by fx (depth2depth's default).
        backend: "auto", "schur", "cholmod", "superlu" or "spsolve" (see depthfill.solve.backends).
            "auto" uses "schur" (direct elimination of the missing pixels + CG on the observed ones, exact to
            ``rtol`` / ``depth_tol``) when under 85% of the pixels are missing, else a direct Cholesky of the
            whole system.
        reuse_symbolic: cache the symbolic factorisation per image size for the direct backends.
        rtol: CG tolerance of the "schur" backend (relative residual), in (0, 1).
        depth_tol: metres, >= 0: the "schur" backend's CG also stops once its estimate of the largest remaining
            depth change is at most this (default 2.5e-6: measured within 0.005 mm of a direct solve at 320x256 and
            640x480; 0 = ``rtol`` alone, 1e-8: below 1e-3 mm).

    Raises:
        InputError: bad arguments (shapes, inf, non-unit normals, weights out of range, a size that does not
            fit in memory; NaN in raw_depth is missing); SolverError: the solve produced non-finite depth.
        InputWarning: a principal point outside the image with intrinsics that do not state this image's size
            (likely another resolution's; a crop's, with its size stated, is used silently).

    Returns:
        (depth, info): (H, W) float32 metres for every pixel, and a SolverInfo.

    Notes:
        Unknowns are ordered row-major (index = v * W + u); see depthfill.solve.assemble for the exact
        residuals. The result is the energy's minimiser, without bounds, as depth2depth's is before it writes
        its PNG: (1) a region that zero occlusion weights cut off from every observed pixel is tied to them
        only by the tiny smoothness term, and the tangent residuals (homogeneous in D) pull it towards 0 m
        unless its normals fit one surface exactly; (2) a normal with n_z < 0 that still faces away along its
        pixel's ray (grazing normals) can give negative or far depths. ``info.n_nonpositive`` counts the
        pixels at or below 0 m. :func:`depthfill.complete` refills such regions by the smoothness term and
        bounds every depth (its ``underconstrained`` map and ``n_clamped``).

    Examples:
        Without normals the energy is data + smoothness (the "Smooth" baseline): a hole between 1 m and 3 m
        is filled by the harmonic interpolant.

        >>> import numpy as np
        >>> raw = np.array([[1.0, 0.0, 3.0], [1.0, 0.0, 3.0]], np.float32)  # metres, 0 = missing
        >>> depth, info = solve_depth(raw)
        >>> np.round(depth, 4)
        array([[1., 2., 3.],
               [1., 2., 3.]], dtype=float32)
    """
    t0 = time.perf_counter()
    check_number(data_weight, "data_weight", low=0, low_open=True)
    for value, name in ((smoothness_weight, "smoothness_weight"), (tangent_weight, "tangent_weight"),
                        (derivative_weight, "derivative_weight")):
        check_number(value, name, low=0)
    check_number(rtol, "rtol", low=0, high=1, low_open=True, high_open=True)
    check_number(depth_tol, "depth_tol", low=0)
    d0 = as_depth(raw_depth, name="raw_depth")
    check_fits_in_memory(d0.shape[1], d0.shape[0], what="the solve")
    if intrinsics is not None:
        intrinsics = as_intrinsics(intrinsics)
        H, W = d0.shape
        if not intrinsics.principal_point_inside(W, H) and (intrinsics.width, intrinsics.height) != (W, H):
            # a crop or tile of a larger image has it outside (crop_with_intrinsics states the size: no warning)
            from ..errors import warn_input

            warn_input(f"the principal point ({intrinsics.cx:g}, {intrinsics.cy:g}) lies outside the {W}x{H} "
                       "image: intrinsics of another resolution? (depthfill.geometry.fit_intrinsics rescales "
                       "them; for a crop or tile of a larger image, state its size, Intrinsics(..., width, "
                       "height), and this is not warned)")
    if not isinstance(scale_tangent_by_fx, (bool, np.bool_)):
        raise InputError(f"scale_tangent_by_fx must be True or False, got {scale_tangent_by_fx!r}")
    if not np.any(d0 > 0):
        fixes = "up to scale (the tangent term)" if normals is not None else "up to a constant (smoothness alone)"
        raise InputError(f"raw_depth has no observed pixel (all zeros): the system is singular, because the energy "
                         f"fixes depth only {fixes}; give at least one observed depth, or use the depth-estimation "
                         "mode of depthfill.complete (anchor_depth=, the CLI's --anchor-depth)")
    system = assemble_system(d0, normals, occlusion_weight, intrinsics, data_weight=data_weight,
                             smoothness_weight=smoothness_weight, tangent_weight=tangent_weight,
                             scale_tangent_by_fx=scale_tangent_by_fx, depth_derivatives=depth_derivatives,
                             derivative_weight=derivative_weight, derivative_pixel_weight=derivative_pixel_weight)
    t1 = time.perf_counter()
    try:
        x, sinfo = solve_spd(system.A, system.b, backend=backend,
                             pattern_key=system.pattern.key if reuse_symbolic else None,
                             split=(d0 == 0).ravel(), x0=d0.ravel(), rtol=rtol, depth_tol=depth_tol,
                             stencil=system.stencil)
    except SolverError as exc:
        if smoothness_weight == 0:
            raise SolverError(f"{exc}: with smoothness_weight = 0 a missing pixel without a tangent term (no normal, "
                              "or an occlusion weight of 0) is not constrained at all; give smoothness_weight > 0 "
                              "(the paper's 0.001)") from None
        raise
    depth = x.reshape(d0.shape).astype(np.float32)
    if not np.all(np.isfinite(depth)):  # after the cast: depths beyond float32's range are no answer either
        raise SolverError(f"the {sinfo['backend']} solve returned {int((~np.isfinite(depth)).sum())} non-finite "
                          "depths (a singular or badly scaled system); try backend='spsolve'")
    bnorm = float(np.linalg.norm(system.b))
    Ax = system.matvec(x)  # one product for both the residual and the energy
    residual = float(np.linalg.norm(Ax - system.b)) / max(bnorm, 1e-300)
    energy = float(x @ Ax - 2.0 * system.b @ x + system.c)
    info = SolverInfo(backend=sinfo["backend"], n_unknowns=int(x.size), n_observed=system.n_observed,
                      n_tangent=system.n_tangent, assemble_s=t1 - t0, factor_s=sinfo["factor_s"],
                      solve_s=sinfo["solve_s"], total_s=time.perf_counter() - t0, residual=residual,
                      energy=energy, symbolic_reused=sinfo["symbolic_reused"],
                      iterations=int(sinfo.get("iterations", 0)), n_nonpositive=int(np.count_nonzero(depth <= 0)),
                      fallback=sinfo.get("fallback"), factorizer=sinfo.get("block_factorizer"),
                      kernels=_kernels_on())
    return depth, info


def _kernels_on() -> bool:
    """Whether the compiled solve kernels are in use (numba installed and not switched off)."""
    from . import _kernels

    return bool(_kernels.HAVE_NUMBA)


def warm_up_kernels() -> bool:
    """Compile (or load from numba's cache) every compiled solve kernel on a tiny system, so that the first real
    solve does not pay for it (~2 s once per installation; scripts/setup.sh calls this). Returns whether the
    kernels are on (False: numba missing or switched off, nothing done)."""
    if not _kernels.HAVE_NUMBA:
        return False
    raw = np.zeros((4, 5))
    raw[:, :2] = 1.0
    normals = np.zeros((4, 5, 3))
    normals[...] = (0.6, 0.0, -0.8)  # tilted against the flat raw depth: CG has to iterate
    system = assemble_system(raw, normals, None, (5.0, 5.0, 2.0, 1.5))
    for stencil in (None, system.stencil):  # the sparse blocks' CG and the grid's
        schur_cg_solve(system.A, system.b, (raw == 0).ravel(), x0=raw.ravel(), rtol=1e-12, stencil=stencil)
    system.matvec(raw)
    underconstrained_regions(raw, normals, None)
    return True
