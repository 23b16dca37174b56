"""Sparse symmetric positive-definite solvers for the depth system, each returning (x, info).

- "cholmod": CHOLMOD supernodal Cholesky (scikit-sparse), METIS/AMD ordering; the symbolic analysis is
  cached per sparsity pattern (one per image size), so later images of that size only refactorise.
- "superlu": scipy's SuperLU in symmetric mode (MMD on A^T + A, diagonal pivoting): pure pip fallback
  (factorised from scratch every time: SuperLU cannot reuse a symbolic analysis).
- "spsolve": plain ``scipy.sparse.linalg.spsolve`` (the reference the benchmark compares against).
- "schur": the missing pixels eliminated by sparse Cholesky (CHOLMOD, else SuperLU), conjugate gradients on
  the observed pixels' Schur complement (depthfill.solve.schur); needs ``split`` (the missing pixels).
- "auto": "schur" when ``split`` is given and holds under 85% of the unknowns (SCHUR_MAX_MISSING), else cholmod when
  scikit-sparse imports, else superlu; if the Schur path fails it falls back to the direct solve.
"""
from __future__ import annotations

import collections
import threading
import time
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._threads import with_one_blas_thread
from ..errors import InputError, SolverError
from ._cholmod import HAVE_CHOLMOD
from ._cholmod import cholmod as _cholmod
from .schur import schur_cg_solve

BACKENDS = ("auto", "schur", "cholmod", "superlu", "spsolve")


class _LRU(collections.OrderedDict):
    def __init__(self, size: int = 8):
        super().__init__()
        self.size = size

    def get_or(self, key, make):
        if key in self:
            self.move_to_end(key)
            return self[key], True
        value = make()
        self[key] = value
        if len(self) > self.size:
            self.popitem(last=False)
        return value, False


_CHOLMOD_CACHE = _LRU()
#: Held while a CHOLMOD factor is refactored and solved with: a cached Factor (one per pattern) is shared by every
#: caller, so two threads solving frames of one size would overwrite each other's numbers between
#: ``cholesky_inplace`` and the solve (wrong depths by metres, no error). scikit-sparse keeps the GIL during both,
#: so the lock costs no parallelism.
_CHOLMOD_LOCK = threading.Lock()

#: "auto" takes the Schur path below this fraction of missing pixels. Measured on the reference frame with its holes
#: grown (320x256 and 640x480, CHOLMOD's whole-system analysis cached): Schur 2x faster at 80% missing, even at 90%
#: (143 vs 233 ms, 897 vs 917 ms), the whole-system Cholesky faster from 95% at 640x480 (docs/solver.md).
SCHUR_MAX_MISSING = 0.85


def available_backends() -> list[str]:
    """Names of the solvers usable in this environment."""
    return [b for b in BACKENDS if b != "cholmod" or HAVE_CHOLMOD]


def resolve_backend(name: str, split_fraction: float | None = None) -> str:
    if name not in BACKENDS:
        raise InputError(f"solver backend must be one of {BACKENDS}, got {name!r}")
    if name == "auto":
        if split_fraction is not None and split_fraction < SCHUR_MAX_MISSING:
            return "schur"
        return "cholmod" if HAVE_CHOLMOD else "superlu"
    if name == "cholmod" and not HAVE_CHOLMOD:
        raise InputError("backend 'cholmod' needs scikit-sparse (and SuiteSparse): pip install 'depthfill[fast]' "
                         "(Debian: apt-get install libsuitesparse-dev first); or use 'superlu' or 'auto'")
    return name


def clear_caches() -> None:
    """Forget cached symbolic factorisations (e.g. to time a solve on a fresh pattern)."""
    _CHOLMOD_CACHE.clear()


# BLAS (numpy's and SuiteSparse's OpenBLAS) on one thread during a solve: on 2 cores its spinning worker
# threads slowed the CG loop and the network that runs next more than they sped CHOLMOD up.
@with_one_blas_thread
def solve_spd(A: sp.csc_matrix, b: np.ndarray, *, backend: str = "auto", pattern_key=None,
              ordering: str = "metis", split: np.ndarray | None = None, x0: np.ndarray | None = None,
              rtol: float = 1e-8, depth_tol: float = 0.0, stencil=None) -> tuple[np.ndarray, dict]:
    """Solve A x = b for symmetric positive-definite sparse A (BLAS limited to one thread).

    Args:
        A: (n, n) symmetric CSC matrix (both triangles stored).
        b: (n,) right-hand side.
        backend: one of BACKENDS.
        pattern_key: hashable identifying A's sparsity pattern; when given, the symbolic analysis is cached
            under it and reused. Only pass it when the pattern is truly identical.
        ordering: CHOLMOD fill-reducing ordering ("metis", "amd", "nesdis", "default").
        split: (n,) bool, the unknowns the "schur" backend eliminates directly (the missing pixels).
        x0: initial guess for the "schur" backend's CG (e.g. the raw depth).
        rtol: the "schur" backend's CG tolerance (relative residual of the Schur system).
        depth_tol: the "schur" backend's second stopping rule, in the unknowns' units (see schur_cg_solve).
        stencil: A as a 5-point stencil (DepthSystem.stencil): the "schur" backend then runs on the image grid
            (schur_cg_solve's ``stencil``).

    Returns:
        (x, info) with info = {"backend", "factor_s", "solve_s", "symbolic_reused", "fallback"} ("fallback":
        why "auto" left the Schur path for the direct solve, else None; the Schur path's own info otherwise).
    """
    frac = None if split is None else float(np.mean(split))
    name = resolve_backend(backend, frac)
    b = np.asarray(b, dtype=np.float64)
    fallback = None
    if name == "schur":
        if split is None:
            raise InputError("backend 'schur' needs split= (the unknowns to eliminate directly)")
        try:
            return schur_cg_solve(A, b, split, x0=x0, rtol=rtol, depth_tol=depth_tol,
                                  block_solver="cholmod" if HAVE_CHOLMOD else "superlu", stencil=stencil)
        except SolverError as exc:
            if backend != "auto":
                raise
            name = resolve_backend("auto")  # fall back to the direct solve of the whole system
            fallback = f"schur: {exc}"
    reused = False
    t0 = time.perf_counter()
    if name == "cholmod":
        def analyse():
            return _cholmod.analyze(A, mode="supernodal", ordering_method=ordering)
        with _CHOLMOD_LOCK:
            try:
                if pattern_key is None:
                    factor = analyse()
                else:
                    factor, reused = _CHOLMOD_CACHE.get_or(("cholmod", ordering, pattern_key), analyse)
                factor.cholesky_inplace(A)
            except _cholmod.CholmodNotPositiveDefiniteError as exc:
                raise SolverError(f"the depth system is singular or not positive definite ({exc})") from None
            t1 = time.perf_counter()
            x = factor(b)
    elif name == "superlu":
        opts = dict(SymmetricMode=True)
        try:
            lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=opts)
        except RuntimeError as exc:
            raise SolverError(f"the depth system is singular ({exc})") from None
        t1 = time.perf_counter()
        x = lu.solve(b)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("error", spla.MatrixRankWarning)
            try:
                x = spla.spsolve(A, b)
            except spla.MatrixRankWarning as exc:
                raise SolverError(f"the depth system is singular ({exc})") from None
        t1 = time.perf_counter()
    t2 = time.perf_counter()
    x = np.asarray(x, dtype=np.float64).ravel()
    if not np.all(np.isfinite(x)):
        raise SolverError("the solve produced non-finite depths: the system is singular")
    return x, {"backend": name, "factor_s": t1 - t0, "solve_s": t2 - t1, "symbolic_reused": reused,
               "fallback": fallback}
