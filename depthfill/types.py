"""Typed, frozen records shared across depthfill.

Conventions
-----------
- Depth is in metres, (H, W) float32, 0 = missing.
- Pixel (row v, column u) has its centre at image coordinate (u, v): the OpenCV convention, so a point
  (X, Y, Z) in the OpenCV camera frame (x right, y down, z forward) projects to
  ``u = fx X / Z + cx``, ``v = fy Y / Z + cy``.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import InputError


@dataclasses.dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels (OpenCV convention, pixel centres at integer coordinates).

    Attributes:
        fx, fy: focal lengths, pixels.
        cx, cy: principal point, pixels (column, row).
        width, height: image size in pixels the intrinsics belong to; 0 = not stated.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = 0
    height: int = 0

    def __post_init__(self) -> None:
        # stored as Python float / int (numpy scalars would not serialise to JSON)
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(float(value)):
                raise InputError(f"intrinsics: {name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name in ("width", "height"):
            value = getattr(self, name)
            ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.integer, np.floating))
            if not ok or not math.isfinite(float(value)) or float(value) != int(value):
                raise InputError(f"intrinsics: {name} must be a whole number of pixels (0 = not stated), got {value!r}")
            object.__setattr__(self, name, int(value))
        if self.fx <= 0 or self.fy <= 0:
            raise InputError(f"intrinsics: focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if self.width < 0 or self.height < 0:
            raise InputError(f"intrinsics: negative image size {self.width}x{self.height}")

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, K: Any, width: int = 0, height: int = 0) -> "Intrinsics":
        """Build from a (3, 3) camera matrix."""
        try:
            K = np.asarray(K, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"intrinsics: camera matrix must be 3x3 numbers ({exc})") from None
        if K.shape != (3, 3):
            raise InputError(f"intrinsics: camera matrix must be 3x3, got shape {K.shape}")
        if not np.all(np.isfinite(K)):
            raise InputError("intrinsics: the camera matrix has non-finite entries")
        if np.any(np.abs(K[2] - (0.0, 0.0, 1.0)) > 1e-6) or abs(K[1, 0]) > 1e-6:
            hint = (" (it looks transposed: the principal point is in the bottom row)"
                    if abs(K[2, 2] - 1) <= 1e-6 and (K[2, 0] or K[2, 1]) and not (K[0, 2] or K[1, 2]) else "")
            raise InputError("intrinsics: a camera matrix is [[fx, s, cx], [0, fy, cy], [0, 0, 1]]; got "
                             f"{[[float(f'{v:.6g}') for v in row] for row in K.tolist()]}{hint}")
        if abs(K[0, 1]) > 1e-6 * abs(K[0, 0]):
            raise InputError(f"intrinsics: the camera matrix has skew K[0, 1] = {K[0, 1]:g}, which the pinhole model "
                             "here does not have; set it to 0 if it is negligible")
        return cls(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), int(width), int(height))

    def with_size(self, width: int, height: int) -> "Intrinsics":
        """The same intrinsics, with the image size stated (no rescaling)."""
        return dataclasses.replace(self, width=int(width), height=int(height))

    def check_image(self, shape: tuple[int, ...], *, name: str = "image") -> None:
        """Raise InputError if the stated size disagrees with an image of ``shape`` (H, W, ...)."""
        h, w = int(shape[0]), int(shape[1])
        if (self.width and self.width != w) or (self.height and self.height != h):
            raise InputError(
                f"{name} is {w}x{h} but the intrinsics are for {self.width}x{self.height}; "
                "rescale them with depthfill.geometry.resize_with_intrinsics")

    def principal_point_inside(self, width: int, height: int) -> bool:
        """True when (cx, cy) lies inside a width x height image."""
        return -0.5 <= self.cx <= width - 0.5 and -0.5 <= self.cy <= height - 0.5

    def check_principal_point(self, width: int, height: int) -> None:
        """InputError unless (cx, cy) lies inside a width x height image (else: wrong intrinsics, or another
        resolution's)."""
        if not self.principal_point_inside(width, height):
            raise InputError(f"the principal point ({self.cx:g}, {self.cy:g}) lies outside the {width}x{height} "
                             "image: wrong intrinsics (or intrinsics of another resolution: "
                             "depthfill.geometry.fit_intrinsics rescales them)")


def as_intrinsics(value: Any, *, name: str = "intrinsics") -> Intrinsics:
    """Coerce an Intrinsics, a (3, 3) matrix, a (fx, fy, cx, cy) sequence or a mapping to Intrinsics (pixels).

    >>> as_intrinsics((525, 525, 319.5, 239.5))
    Intrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=0, height=0)
    >>> as_intrinsics({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}).K[0]
    array([525. ,   0. , 319.5])
    """
    if isinstance(value, Intrinsics):
        return value
    if isinstance(value, Mapping):
        try:
            return Intrinsics(float(value["fx"]), float(value["fy"]), float(value["cx"]), float(value["cy"]),
                              int(value.get("width", 0)), int(value.get("height", 0)))
        except KeyError as exc:
            raise InputError(f"{name}: mapping lacks key {exc}") from None
        except (TypeError, ValueError, OverflowError) as exc:
            raise InputError(f"{name}: mapping values must be numbers ({exc})") from None
    expected = "expected depthfill.Intrinsics, a 3x3 camera matrix or (fx, fy, cx, cy) numbers"
    if isinstance(value, (str, bytes)) or value is None:
        raise InputError(f"{name}: {expected}, got {value!r}")
    if type(value).__module__.startswith("torch"):  # a tensor K, on any device, with or without grad
        from ._checks import as_array

        value = as_array(value)
    try:
        if np.asarray(value).dtype == np.bool_:  # True / False are not focal lengths
            raise TypeError("booleans are not numbers of pixels")
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        kind = type(value).__module__ + "." + type(value).__qualname__
        hint = ""
        if hasattr(value, "intrinsic_matrix"):  # e.g. open3d.camera.PinholeCameraIntrinsic
            hint = (" (for an Open3D PinholeCameraIntrinsic pass "
                    "depthfill.Intrinsics.from_matrix(o3d_K.intrinsic_matrix, o3d_K.width, o3d_K.height))")
        raise InputError(f"{name}: {expected}, got {kind} ({exc}){hint}") from None
    if arr.shape == (3, 3):
        return Intrinsics.from_matrix(arr)
    if arr.shape == (4,):
        fx, fy, cx, cy = (float(v) for v in arr)
        return Intrinsics(fx, fy, cx, cy)
    raise InputError(f"{name}: {expected}, got shape {arr.shape}")


#: What functions taking ``intrinsics`` accept (see :func:`as_intrinsics`): Intrinsics, (fx, fy, cx, cy), a (3, 3)
#: camera matrix or a mapping with fx, fy, cx, cy (and optionally width, height); pixels.
IntrinsicsLike = Intrinsics | Sequence[float] | np.ndarray | Mapping[str, Any]


@dataclasses.dataclass(frozen=True)
class SolverInfo:
    """What a depth solve did.

    Attributes:
        backend: name of the linear solver used ("cholmod", "superlu", "spsolve", ...).
        n_unknowns: number of depth unknowns (pixels).
        n_observed: pixels with a data term.
        n_tangent: tangent (normal) residuals in the energy.
        assemble_s, factor_s, solve_s, total_s: wall times in seconds.
        residual: relative residual ||A x - b|| / ||b|| of the normal equations.
        energy: value of the energy sum r^2 at the solution (metres^2 times squared weights), computed as
            x'Ax - 2 b'x + c: its rounding is about 1e-16 c (c = lambda_D^2 sum D0^2), so the near-zero energy
            of an exactly consistent far scene reads as noise there, possibly slightly negative.
        symbolic_reused: True when a cached symbolic factorisation was used.
        iterations: conjugate-gradient iterations (the "schur" backend; 0 for direct solves).
        n_nonpositive: pixels whose solved depth is at or below 0 m (the unbounded minimiser; see solve_depth).
        fallback: why "auto" left the Schur path for the direct solve it names in ``backend`` (e.g. CG did not
            converge), else None.
        factorizer: the "schur" backend's factorisation of the missing pixels' block: "cholmod" (the fast extra)
            or "superlu" (about 2x slower), "+redblack" where the compiled kernels ran the red-black split
            (docs/solver.md); None for the other backends.
        kernels: whether the compiled solve kernels ran (numba, the jit extra), None where not recorded.
    """

    backend: str
    n_unknowns: int
    n_observed: int
    n_tangent: int
    assemble_s: float
    factor_s: float
    solve_s: float
    total_s: float
    residual: float
    energy: float
    symbolic_reused: bool = False
    iterations: int = 0
    n_nonpositive: int = 0
    fallback: str | None = None
    factorizer: str | None = None
    kernels: bool | None = None

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class SolveOptions:
    """The depth2depth energy's weights and the linear solver's settings: the one place their defaults live.

    Attributes:
        data_weight: lambda_D, multiplies the data residuals D(p) - D0(p) (the paper's 1000).
        smoothness_weight: lambda_S, multiplies the 4-neighbour smoothness residuals (the paper's 0.001).
        tangent_weight: lambda_N, multiplies the tangent (normal) residuals (the paper's 1).
        derivative_weight: multiplies the depth-derivative residuals (the "DD" representation).
        scale_tangent_by_fx: multiply the tangent residuals by fx (depth2depth's default).
        backend: linear solver, one of depthfill.solve.BACKENDS ("auto" chooses).
        reuse_symbolic: cache the symbolic factorisation per image size (direct backends).
        rtol: CG tolerance of the "schur" backend, in (0, 1).
        depth_tol: metres; the "schur" backend's CG also stops once its estimate of the largest remaining
            depth change is at most this (2.5e-6 m: the answer within 0.005 mm of a direct solve; 0 = rtol alone).

    Every weight multiplies its residuals, so it enters the energy squared (as in the original depth2depth).

    >>> SolveOptions().data_weight, SolveOptions().smoothness_weight, SolveOptions().tangent_weight
    (1000.0, 0.001, 1.0)
    >>> SolveOptions(backend="superlu").solve_kwargs()["backend"]
    'superlu'
    """

    data_weight: float = 1000.0
    smoothness_weight: float = 0.001
    tangent_weight: float = 1.0
    derivative_weight: float = 1.0
    scale_tangent_by_fx: bool = True
    backend: str = "auto"
    reuse_symbolic: bool = True
    rtol: float = 1e-8
    depth_tol: float = 2.5e-6

    def solve_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`depthfill.solve.solve_depth` these options stand for."""
        return dataclasses.asdict(self)


#: The defaults, for signatures that spell the options out (``data_weight: float = SOLVE_DEFAULTS.data_weight``).
SOLVE_DEFAULTS = SolveOptions()

#: Scene adaptation's defaults (complete(adapt=True), depthfill.model.adapt.adapt_predictor): Adam steps per frame
#: and learning rate.
ADAPT_STEPS = 20
ADAPT_LR = 3e-4
#: Adaptation runs only where the network's normals are on median more than this many degrees from the raw depth's
#: (:func:`depthfill.model.adapt.raw_normal_disagreement`): on median 14-24 degrees in the rooms a network was trained
#: on, where adapting costs (kitchen val Rel -63% -> -55%), 31-39 in the rooms it never saw, where it gains
#: (docs/model.md, "Which frames are adapted"). 0 = always.
ADAPT_THRESHOLD_DEG = 27.0
#: Adam steps (4 frames each) of sequence adaptation (``Completer.adapt_to_sequence``, ``--adapt-sequence``):
#: 6-11 min on one bf16 core here, whatever the sequence's length (docs/model.md: its gain and cost).
SEQUENCE_ADAPT_STEPS = 600


@dataclasses.dataclass(frozen=True)
class Cues:
    """What a method knows about a frame besides its raw depth; :func:`depthfill.pipeline.complete_from_cues`
    turns it into depth. Every field is optional; all are at the raw depth's resolution (H, W).

    Attributes:
        normals: (H, W, 3) float32 unit surface normals, OpenCV camera frame (camera-facing: n_z < 0); the
            tangent term of the solve ("N").
        boundary_probs: (H, W, 3) float32 (none, occlusion, crease) probabilities; the occlusion weight
            W = (1 - P_occlusion)^3 of the tangent (and derivative) residuals.
        depth_derivatives: (H, W, 8) float64 D(p) - D(p + o_k), metres, for the offsets
            ``depthfill.solve.OFFSETS8``, NaN = unknown; the derivative term of the solve ("DD").
        depth: (H, W) float32 metres: a method's own depth (the FCN, a baseline), used directly without a
            solve; the other fields are then ignored.
    """

    normals: np.ndarray | None = None
    boundary_probs: np.ndarray | None = None
    depth_derivatives: np.ndarray | None = None
    depth: np.ndarray | None = None
