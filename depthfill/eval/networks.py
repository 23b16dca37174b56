"""Network-based methods of the benchmark: any depthfill checkpoint, completed according to its heads.

A checkpoint's :class:`depthfill.model.ModelConfig` says what the network reads (``inputs``: color, depth or
both) and what it predicts (``outputs``). The *representation* (the paper's Table 2) says how a prediction
becomes depth:

- ``N``: predicted normals -> the global solve of :func:`depthfill.pipeline.complete` (the paper's method);
- ``DD``: predicted depth derivatives -> the solve with ``depth_derivatives=`` and no tangent term;
- ``N+DD``: both terms in one solve;
- ``D``: the network's depth head, used directly (no solve; the FCN depth->depth baseline is this with a
  depth-input network).

``auto`` picks N+DD when the network has normal and derivative heads, else N, else DD, else D. The occlusion
weight W = (1 - P_occlusion)^3 comes from the network's boundary head (or from a second network,
``boundary_predictor``); without one, or with ``occlusion_weighting=False``, B = 1.

Every method returns a :class:`MethodOutput` (depth, and normals when the network predicts them). The raw
depth given to the method is passed to the network when it reads depth.
"""
from __future__ import annotations

import dataclasses
import enum

import numpy as np

from .._threads import one_blas_thread
from ..errors import InputError
from ..pipeline import Method, anchored, complete, complete_from_cues
from ..solve.refill import BOUND_MARGIN
from ..types import Cues, SolveOptions, as_intrinsics


class Representation(enum.StrEnum):
    """How a network's prediction becomes depth (the paper's Table 2; see the module docstring)."""

    AUTO = "auto"
    N = "N"
    DD = "DD"
    N_DD = "N+DD"
    D = "D"


REPRESENTATIONS = tuple(r.value for r in Representation)
#: The heads each representation needs.
_NEEDS = {Representation.N: {"normals"}, Representation.DD: {"derivatives"},
          Representation.N_DD: {"normals", "derivatives"}, Representation.D: {"depth"}}


@dataclasses.dataclass(frozen=True)
class MethodOutput:
    """What a benchmark method returns for one frame.

    Attributes:
        depth: (H, W) float32 metres at every pixel.
        normals: (H, W, 3) float32 unit normals, OpenCV camera frame, or None when the method predicts none.
    """

    depth: np.ndarray
    normals: np.ndarray | None = None


def resolve_representation(outputs, requested: str = "auto") -> Representation:
    """The representation for a network with heads ``outputs`` (see the module docstring).

    Raises InputError when the requested representation needs a head the network does not have."""
    outputs = set(outputs)
    if requested not in REPRESENTATIONS:
        raise InputError(f"representation must be one of {', '.join(REPRESENTATIONS)}, got {requested!r}")
    requested = Representation(requested)
    if requested is Representation.AUTO:
        for r in (Representation.N_DD, Representation.N, Representation.DD, Representation.D):
            if _NEEDS[r] <= outputs:
                return r
        raise InputError(f"the network predicts {sorted(outputs)}: none of normals, derivatives or depth, so "
                         "it cannot complete depth")
    need = _NEEDS[requested]
    if not need <= outputs:
        raise InputError(f"representation {requested} needs the head(s) {sorted(need - outputs)}, but the network "
                         f"predicts only {sorted(outputs)}")
    return requested


class _Heads:
    """A predictor whose boundary probabilities optionally come from a second network."""

    def __init__(self, predictor, boundary_predictor=None):
        self.predictor, self.boundary_predictor = predictor, boundary_predictor

    @property
    def outputs(self) -> set[str]:
        out = set(self.predictor.config.outputs)
        if self.boundary_predictor is not None:
            out.add("boundaries")
        return out

    @property
    def config(self):
        return self.predictor.config

    def predict(self, color, depth=None, **kw) -> dict:
        pred = dict(self.predictor.predict(color, depth, **kw))
        if self.boundary_predictor is not None:
            pred["boundary_probs"] = self.boundary_predictor.predict(color, depth, **kw)["boundary_probs"]
        return pred


_COMPLETE_OPTIONS = ("preserve_observed", "max_range", "bound_margin", "data_weight", "smoothness_weight",
                     "tangent_weight", "backend", "hole_tangent_scale", "border_band")
_DD_OPTIONS = _COMPLETE_OPTIONS + ("derivative_weight",)
#: The paper's energy, for every representation with a tangent term (N, N+DD) alike: the tangent weight at missing
#: pixels unscaled, no image-border band (complete()'s defaults are 0.1 and 0.05).
PAPER_HOLE_RULES = {"hole_tangent_scale": 1.0, "border_band": 0.0}


class NetworkMethod:
    """A benchmark method made of a trained network: ``method(color, raw, intrinsics) -> MethodOutput``.

    Args:
        predictor: a depthfill.model.Predictor (its config says inputs and heads).
        representation: "auto", "N", "DD", "N+DD" or "D" (module docstring).
        occlusion_weighting: weight the normal (and derivative) terms by W = (1 - P_occlusion)^3 from the
            boundary head; False = B = 1. Ignored (B = 1) when no network predicts boundaries.
        boundary_predictor: optional second Predictor whose boundary head gives the weights.
        anchor_depth: metres; a frame without observed depth gets its centre pixel fixed at this depth (the
            depth-estimation setting, 3 m). Not used by representation D.
        **options: solve options: preserve_observed, max_range, bound_margin, data_weight, smoothness_weight,
            tangent_weight, backend, hole_tangent_scale, border_band (as depthfill.pipeline.complete, but the
            last two default to the paper's energy, PAPER_HOLE_RULES: 1 and 0, for N and N+DD alike); for DD and
            N+DD also derivative_weight. For D only preserve_observed and max_range.

    Notes:
        N goes through :func:`depthfill.pipeline.complete` with the paper's hole rules. DD, N+DD and D call
        complete()'s core,
        :func:`depthfill.pipeline.complete_from_cues`, with the predicted derivatives (and normals) as cues
        (the solve with ``depth_derivatives=``, then the no-drift step, preserve_observed) or, for D, the
        predicted depth (only preserve_observed and the max_range clamp). With boundary weighting the
        derivative residuals of each pixel are multiplied by its W, as the normal residuals are
        (``solve_depth(derivative_pixel_weight=W)``).
    """

    def __init__(self, predictor, *, representation: str = "auto", occlusion_weighting: bool = True,
                 boundary_predictor=None, anchor_depth: float | None = None, **options):
        self.heads = _Heads(predictor, boundary_predictor)
        self.config = predictor.config
        self.representation = resolve_representation(self.heads.outputs, representation)
        allowed = {Representation.N: _COMPLETE_OPTIONS, Representation.DD: _DD_OPTIONS,
                   Representation.N_DD: _DD_OPTIONS,
                   Representation.D: ("preserve_observed", "max_range")}[self.representation]
        bad = sorted(set(options) - set(allowed))
        if bad:
            raise InputError(f"option(s) {', '.join(bad)} do not apply to representation {self.representation} "
                             f"(valid: {', '.join(allowed)})")
        self.occlusion_weighting = bool(occlusion_weighting) and "boundaries" in self.heads.outputs
        self.anchor_depth = anchor_depth
        self.options = options
        self.hole_rules = {k: options.get(k, v) for k, v in PAPER_HOLE_RULES.items()}

    def __call__(self, color, raw, intrinsics) -> MethodOutput:
        if self.representation is Representation.N:
            c = complete(color, raw, intrinsics, method=Method.OURS, predictor=self.heads,
                         occlusion_weighting=self.occlusion_weighting, anchor_depth=self.anchor_depth,
                         **{**self.options, **self.hole_rules})
            return MethodOutput(c.depth, c.normals)
        raw = np.asarray(raw, np.float32)
        if self.representation is Representation.D:
            pred = self.heads.predict(color, raw)
            depth = np.maximum(np.asarray(pred["depth"], np.float32), 0.0)
            c = complete_from_cues(raw, Cues(depth=depth), as_intrinsics(intrinsics), method="net",
                                   preserve_observed=bool(self.options.get("preserve_observed")),
                                   max_range=self.options.get("max_range"))
            return MethodOutput(c.depth, pred.get("normals"))
        with one_blas_thread():
            return self._solve_derivatives(color, raw, intrinsics)

    def _solve_derivatives(self, color, raw, intrinsics) -> MethodOutput:
        from ..core import _tangent_factors
        from ..geometry import fit_intrinsics

        o = {k: v for k, v in self.options.items() if k not in PAPER_HOLE_RULES}
        max_range = o.pop("max_range", None)
        if max_range is not None:
            raw = np.where(raw > max_range, 0, raw).astype(np.float32)
        solve_raw = anchored(raw, self.anchor_depth)
        K = fit_intrinsics(intrinsics, raw.shape[1], raw.shape[0], what="the depth")  # complete()'s rule
        pred = self.heads.predict(color, solve_raw)
        cues = Cues(normals=pred["normals"] if self.representation is Representation.N_DD else None,
                    boundary_probs=pred.get("boundary_probs"),
                    depth_derivatives=np.array(pred["derivatives"], np.float64))
        factors = [] if cues.normals is None else _tangent_factors(  # the same hole rules as N's
            solve_raw, cues.normals, K, hole_tangent_scale=self.hole_rules["hole_tangent_scale"],
            hole_reliability=False, border_band=self.hole_rules["border_band"])
        bound_margin = o.pop("bound_margin", BOUND_MARGIN)
        preserve = o.pop("preserve_observed", False)
        c = complete_from_cues(solve_raw, cues, K, SolveOptions(**o), method="net",
                               occlusion_weighting=self.occlusion_weighting, tangent_factors=factors,
                               bound_margin=bound_margin, max_range=max_range, preserve_observed=preserve)
        return MethodOutput(c.depth, cues.normals)


def check_network(config, *, inputs=None, outputs=None, what: str = "network", path=None) -> None:
    """InputError unless a ModelConfig reads one of ``inputs`` and has all heads of ``outputs``."""
    where = f" ({path})" if path else ""
    if inputs is not None and config.inputs not in inputs:
        raise InputError(f"{what}{where} must read {' or '.join(inputs)} input, but it reads {config.inputs}")
    missing = sorted(set(outputs or ()) - set(config.outputs))
    if missing:
        raise InputError(f"{what}{where} needs the head(s) {missing}, but it predicts {list(config.outputs)}")
