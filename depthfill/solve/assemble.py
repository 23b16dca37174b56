"""Assembly of the depth2depth normal equations (A^T A) x = A^T b, vectorised over pixels.

Notes
-----
Unknowns are the depths of all H x W pixels in row-major order: index = v * W + u (row v, column u).
Every term is a residual r, and the energy is E = sum r^2; a weight multiplies the residual, so it enters
the energy squared (as in the original depth2depth). With D0 the raw depth, n the normals in the OpenCV
frame, ray(p) = ((u - cx) / fx, (v - cy) / fy, 1) and W the occlusion weight:

- data:       r = w_D (D(p) - D0(p))                   for every p with D0(p) > 0
- smoothness: r = w_S (D(p) - D(q))                    for every p and each of its 4 neighbours q
              (each neighbouring pair therefore counts twice)
- tangent:    r = w_N f_x W(p) <X(q) - X(p), n(p)>     for every p with a camera-facing normal
              (n_z < 0) and each 4-neighbour q, X = D ray: linear in D(p), D(q). The f_x factor is
              depth2depth's; ``scale_tangent_by_fx=False`` drops it.
- derivative: r = w_DD (D(p) - D(p + o_k) - g_k(p))   for the 8 offsets o_k of OFFSETS8 where g_k is finite
              (the paper's "DD" representation).

Because every residual couples at most two pixels that are 4-neighbours (8-neighbours with derivatives),
A^T A has a fixed 5-point (9-point) pattern whatever the data; the pattern is built once per image size and
values are scattered into it, so a solver can reuse its symbolic analysis across images of one size.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import scipy.sparse as sp

from .._checks import as_depth, as_normals, as_weight
from ..errors import InputError
from ..types import SOLVE_DEFAULTS as _D
from ..types import as_intrinsics
from . import _kernels

#: (dv, du) offsets of the 8 depth-derivative directions: g_k(p) = D(p) - D(p + o_k).
OFFSETS8 = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))

# Undirected edge families of the stencils: (dv, du) from p to its partner q.
_EDGES5 = ((0, 1), (1, 0))
_EDGES9 = ((0, 1), (1, 0), (1, 1), (1, -1))


@dataclasses.dataclass(frozen=True)
class Pattern:
    """Fixed CSC sparsity pattern of a 5- or 9-point stencil on an H x W grid.

    ``perm`` maps CSC storage positions to positions in the canonical value vector
    [diag (H*W), edge family 0 (lower then upper copy), edge family 1, ...].
    """

    height: int
    width: int
    edges: tuple
    indptr: np.ndarray
    indices: np.ndarray
    perm: np.ndarray

    @property
    def key(self) -> tuple:
        return (self.height, self.width, self.edges)

    @property
    def n(self) -> int:
        return self.height * self.width

    def edge_slices(self, dv: int, du: int) -> tuple[tuple[slice, slice], tuple[slice, slice]]:
        """(slices of p, slices of q = p + (dv, du)) over the (H, W) grid where both exist."""
        H, W = self.height, self.width
        pv = slice(0, H - dv) if dv >= 0 else slice(-dv, H)
        qv = slice(dv, H) if dv >= 0 else slice(0, H + dv)
        pu = slice(0, W - du) if du >= 0 else slice(-du, W)
        qu = slice(du, W) if du >= 0 else slice(0, W + du)
        return (pv, pu), (qv, qu)

    @functools.cached_property
    def _slots(self) -> list[np.ndarray]:
        """CSC storage positions of each block of the canonical value vector (the inverse of ``perm``, split)."""
        inv = np.empty_like(self.perm)
        inv[self.perm] = np.arange(self.perm.size)
        sizes = [self.n]
        for dv, du in self.edges:
            m = (self.height - dv) * (self.width - abs(du))
            sizes += [m, m]
        return np.split(inv, np.cumsum(sizes)[:-1])

    def matrix(self, diag: np.ndarray, edge_values: list[np.ndarray]) -> sp.csc_matrix:
        """Symmetric CSC matrix from the diagonal (H, W) and one off-diagonal array per edge family
        (shape of that family's p-slice)."""
        data = np.empty(self.perm.size)
        if _kernels.HAVE_NUMBA and self.edges == _EDGES5:  # one sequential pass (6 -> 1 ms at 640x480)
            _kernels.stencil5_csc_data(np.ascontiguousarray(diag, dtype=np.float64),
                                       np.ascontiguousarray(edge_values[0], dtype=np.float64),
                                       np.ascontiguousarray(edge_values[1], dtype=np.float64), data)
            return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))
        slots = self._slots
        data[slots[0]] = diag.ravel()
        for k, e in enumerate(edge_values):
            v = e.ravel()
            data[slots[1 + 2 * k]] = v
            data[slots[2 + 2 * k]] = v
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))


@functools.lru_cache(maxsize=16)
def grid_pattern(height: int, width: int, *, diagonals: bool = False) -> Pattern:
    """The CSC pattern of a symmetric 5-point (or 9-point with ``diagonals``) stencil, cached per size."""
    edges = _EDGES9 if diagonals else _EDGES5
    idx = np.arange(height * width, dtype=np.int64).reshape(height, width)
    rows = [idx.ravel()]
    cols = [idx.ravel()]
    tmp = Pattern(height, width, edges, np.empty(0), np.empty(0), np.empty(0))
    for dv, du in edges:
        ps, qs = tmp.edge_slices(dv, du)
        p, q = idx[ps].ravel(), idx[qs].ravel()
        rows += [p, q]
        cols += [q, p]
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    order = np.arange(rows.size, dtype=np.float64)
    coo = sp.coo_matrix((order + 1.0, (rows, cols)), shape=(height * width,) * 2).tocsc()
    coo.sort_indices()
    perm = (coo.data - 1.0).astype(np.int64)
    return Pattern(height, width, edges, coo.indptr.astype(np.int32), coo.indices.astype(np.int32), perm)


@dataclasses.dataclass(frozen=True)
class DepthSystem:
    """Normal equations A x = b of the depth energy; E(x) = x^T A x - 2 b^T x + c.

    Attributes:
        A: (n, n) symmetric positive (semi-)definite CSC matrix, n = H * W, row-major pixel order.
        b: (n,) right-hand side.
        c: constant of the energy.
        pattern: the fixed sparsity pattern A uses (for cached symbolic factorisations).
        n_observed, n_tangent, n_derivative: counts of data, tangent and derivative residuals.
        stencil: for the 5-point pattern, A as (diag (H, W), er (H, W-1), ed (H-1, W)) float64: its diagonal and
            the entries A[p, p + (0, 1)], A[p, p + (1, 0)] (what the grid solver reads); None for 9 points.
    """

    A: sp.csc_matrix
    b: np.ndarray
    c: float
    pattern: Pattern
    n_observed: int
    n_tangent: int
    n_derivative: int
    stencil: tuple | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return (self.pattern.height, self.pattern.width)

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """A x for x (n,): the stencil's compiled pass where there is one, else the sparse product."""
        x = np.asarray(x, dtype=np.float64).ravel()
        if self.stencil is not None and _kernels.HAVE_NUMBA:
            y = np.empty(self.shape)
            _kernels.grid_matvec(*self.stencil, np.ascontiguousarray(x.reshape(self.shape)), y)
            return y.reshape(-1)
        return self.A @ x

    def energy(self, x: np.ndarray) -> float:
        x = np.asarray(x, dtype=np.float64).ravel()
        return float(x @ self.matvec(x) - 2.0 * self.b @ x + self.c)


def assemble_system(raw_depth, normals=None, occlusion_weight=None, intrinsics=None, *,
                    data_weight: float = _D.data_weight, smoothness_weight: float = _D.smoothness_weight,
                    tangent_weight: float = _D.tangent_weight, scale_tangent_by_fx: bool = _D.scale_tangent_by_fx,
                    depth_derivatives=None, derivative_weight: float = _D.derivative_weight,
                    data_mask=None, derivative_pixel_weight=None) -> DepthSystem:
    """Assemble the depth2depth energy as normal equations (see the module Notes for the terms).

    Args:
        raw_depth: (H, W) metres, 0 = missing; pixels > 0 get a data term.
        normals: (H, W, 3) unit normals, OpenCV frame (camera-facing: n_z < 0); None = no tangent term.
            Pixels whose normal is zero or faces away (n_z >= 0) get no tangent term.
        occlusion_weight: (H, W) in [0, 1], multiplies the tangent residuals of each pixel
            ((1 - P_occlusion)^3 in the paper); None = 1 everywhere (the "no boundary" variant).
        intrinsics: Intrinsics or (fx, fy, cx, cy), pixels; needed with normals.
        data_weight, smoothness_weight, tangent_weight, derivative_weight: lambda_D, lambda_S, lambda_N and
            the derivative weight; each multiplies its residuals.
        scale_tangent_by_fx: multiply tangent residuals by fx as depth2depth does.
        depth_derivatives: optional (H, W, 8) g_k(p) = D(p) - D(p + OFFSETS8[k]) in metres, NaN = unknown.
        data_mask: optional (H, W) bool restricting which observed pixels get a data term.
        derivative_pixel_weight: optional (H, W) in [0, 1] multiplying the derivative residuals that start at
            each pixel (the occlusion weight, for the "DD with boundaries" variant); None = 1 everywhere.

    Returns:
        DepthSystem.
    """
    d0 = as_depth(raw_depth, name="raw_depth")
    H, W = d0.shape
    if H < 2 or W < 2:
        raise InputError(f"raw_depth must be at least 2x2 pixels, got {W}x{H}")
    for name, value in (("data_weight", data_weight), ("smoothness_weight", smoothness_weight),
                        ("tangent_weight", tangent_weight), ("derivative_weight", derivative_weight)):
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{name} must be a finite number >= 0, got {value}")
    dd = None
    if depth_derivatives is not None:
        dd = np.asarray(depth_derivatives, dtype=np.float64)
        if dd.shape != (H, W, 8):
            raise InputError(f"depth_derivatives must be (H, W, 8) = {(H, W, 8)}, got {dd.shape}")
        if np.any(np.isinf(dd)):
            raise InputError(f"depth_derivatives has {int(np.isinf(dd).sum())} infinite values: NaN marks an "
                             "unknown derivative")
        big = np.abs(dd[np.isfinite(dd)])
        if big.size and big.max() > 1e4:
            raise InputError(f"depth_derivatives up to {big.max():g} m: metres between neighbouring pixels "
                             "(a fill value or other units?); NaN marks an unknown one")
    dpw2 = None
    if derivative_pixel_weight is not None:
        dpw = np.asarray(derivative_pixel_weight, dtype=np.float64)
        if dpw.shape != (H, W) or not np.all(np.isfinite(dpw)) or dpw.min() < 0 or dpw.max() > 1:
            raise InputError(f"derivative_pixel_weight must be (H, W) = {(H, W)} with values in [0, 1]")
        dpw2 = dpw ** 2
    pattern = grid_pattern(H, W, diagonals=dd is not None and derivative_weight > 0)
    eq = _Sums(diag=np.zeros((H, W)), edge={e: np.zeros((H - e[0], W - abs(e[1]))) for e in pattern.edges},
               b=np.zeros((H, W)))
    obs = d0 > 0
    if data_mask is not None:
        m = np.asarray(data_mask, dtype=bool)
        if m.shape != (H, W):
            raise InputError(f"data_mask must be {(H, W)}, got {m.shape}")
        obs &= m
    _add_data_term(eq, d0, obs, data_weight)
    if smoothness_weight > 0:
        _add_smoothness_term(eq, pattern, smoothness_weight)
    n_tangent = 0
    if normals is not None and tangent_weight > 0:
        if intrinsics is None:
            raise InputError("intrinsics are required with normals")
        n_tangent = _add_tangent_term(eq, pattern, normals, occlusion_weight, intrinsics, tangent_weight,
                                      scale_tangent_by_fx=scale_tangent_by_fx)
    n_derivative = 0
    if dd is not None and derivative_weight > 0:
        n_derivative = _add_derivative_term(eq, pattern, dd, derivative_weight, dpw2)
    A = pattern.matrix(eq.diag, [eq.edge[e] for e in pattern.edges])
    stencil = (eq.diag, eq.edge[(0, 1)], eq.edge[(1, 0)]) if pattern.edges == _EDGES5 else None
    return DepthSystem(A, eq.b.ravel(), eq.c, pattern, int(obs.sum()), n_tangent, n_derivative, stencil)


@dataclasses.dataclass
class _Sums:
    """The normal equations being summed, term by term: ``diag`` (H, W) the diagonal of A, ``edge`` {(dv, du):
    the off-diagonal entries A[p, p + (dv, du)] for p the upper/left end}, ``b`` (H, W), ``c`` the constant."""

    diag: np.ndarray
    edge: dict
    b: np.ndarray
    c: float = 0.0


def _add_data_term(eq: _Sums, d0: np.ndarray, obs: np.ndarray, data_weight: float) -> None:
    """r = w_D (D(p) - D0(p)) at the pixels ``obs``."""
    wd2 = data_weight ** 2
    d_obs = np.where(obs, d0, 0.0)  # whole-array arithmetic: faster than boolean indexing
    eq.diag += wd2 * obs
    eq.b += wd2 * d_obs
    eq.c += wd2 * float(np.sum(np.square(d_obs)))


def _add_smoothness_term(eq: _Sums, pattern: Pattern, smoothness_weight: float) -> None:
    """r = w_S (D(p) - D(q)) for every pixel and each 4-neighbour: each pair twice."""
    ws2 = 2.0 * smoothness_weight ** 2
    for dv, du in _EDGES5:
        ps, qs = pattern.edge_slices(dv, du)
        eq.diag[ps] += ws2
        eq.diag[qs] += ws2
        eq.edge[(dv, du)] -= ws2


def _add_tangent_term(eq: _Sums, pattern: Pattern, normals, occlusion_weight, intrinsics, tangent_weight: float, *,
                      scale_tangent_by_fx: bool) -> int:
    """r = w_N f_x W(p) <X(q) - X(p), n(p)> for every camera-facing normal and each 4-neighbour; returns the
    number of residuals."""
    H, W = eq.diag.shape
    K = as_intrinsics(intrinsics)
    K.check_image((H, W), name="raw_depth")
    n = as_normals(normals, (H, W))
    w = np.full((H, W), tangent_weight * (K.fx if scale_tangent_by_fx else 1.0))
    if occlusion_weight is not None:
        w = w * as_weight(occlusion_weight, (H, W))
    if _kernels.HAVE_NUMBA:  # one compiled pass: the same sums, added in pixel order
        return int(_kernels.tangent_term(np.ascontiguousarray(n, dtype=np.float64), np.ascontiguousarray(w),
                                         float(K.fx), float(K.fy), float(K.cx), float(K.cy), eq.diag,
                                         eq.edge[(0, 1)], eq.edge[(1, 0)]))
    has = (n[..., 2] < 0) & (w != 0)
    w2 = np.where(has, w * w, 0.0)
    u = (np.arange(W) - K.cx) / K.fx
    v = (np.arange(H) - K.cy) / K.fy
    s = n[..., 0] * u[None, :] + n[..., 1] * v[:, None] + n[..., 2]  # n(p) . ray(p)
    w2s = w2 * s
    w2ss = w2s * s
    steps = {(0, 1): n[..., 0] / K.fx, (1, 0): n[..., 1] / K.fy}
    count = 0
    for (dv, du), delta in steps.items():
        ps, qs = pattern.edge_slices(dv, du)
        e = eq.edge[(dv, du)]
        # p -> q = p + (dv, du): r = w_p (a_q D_q - s_p D_p), a_q = s_p + delta_p
        aq = s[ps] + delta[ps]
        eq.diag[ps] += w2ss[ps]
        eq.diag[qs] += w2[ps] * aq * aq
        e -= w2s[ps] * aq
        # q -> p = q - (dv, du): r = w_q (a_p D_p - s_q D_q), a_p = s_q - delta_q
        ap = s[qs] - delta[qs]
        eq.diag[qs] += w2ss[qs]
        eq.diag[ps] += w2[qs] * ap * ap
        e -= w2s[qs] * ap
        count += int(np.count_nonzero(has[ps])) + int(np.count_nonzero(has[qs]))
    return count


def _add_derivative_term(eq: _Sums, pattern: Pattern, dd: np.ndarray, derivative_weight: float,
                         dpw2: np.ndarray | None) -> int:
    """r = w_DD (D(p) - D(p + o_k) - g_k(p)) for the 8 offsets where g_k(p) is finite, times the squared pixel
    weight ``dpw2`` of the residual's own pixel; returns the number of residuals."""
    wdd2 = derivative_weight ** 2
    count = 0
    for k, (dv, du) in enumerate(OFFSETS8):
        # canonical undirected edge e = (|..|) with p the upper/left end
        g = dd[..., k]
        if (dv, du) in eq.edge:
            ps, qs = pattern.edge_slices(dv, du)
            gp, sign = g[ps], 1.0  # residual from p: D_p - D_q - g
            fam = (dv, du)
        else:
            fam = (-dv, -du)
            ps, qs = pattern.edge_slices(*fam)
            gp = g[qs]  # residual from q (lower end): D_q - D_p - g  ->  D_p - D_q + g
            sign = -1.0
        ok = np.isfinite(gp)
        gz = np.where(ok, gp, 0.0)
        cw = np.where(ok, wdd2, 0.0)
        if dpw2 is not None:  # the residual's own pixel: p when sign > 0, else q
            cw = cw * (dpw2[ps] if sign > 0 else dpw2[qs])
        eq.diag[ps] += cw
        eq.diag[qs] += cw
        eq.edge[fam] -= cw
        eq.b[ps] += sign * cw * gz
        eq.b[qs] -= sign * cw * gz
        eq.c += float(np.sum(cw * gz * gz))
        count += int(ok.sum())
    return count
