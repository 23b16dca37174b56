"""The completion core: one frame's checked inputs -> cues (network, given, or a method's own depth) -> solve ->
refill-and-bound -> preserve-observed -> confidence -> Completion.

:func:`complete_frame` is one frame, numpy in, Completion out; :class:`depthfill.Completer` calls it frame after
frame and :func:`depthfill.complete` builds a Completer for one call. :func:`complete_from_cues` is the part every
method shares (ours, the oracle, the network variants of the benchmark, the FCN and the baselines).

The inference path: imports depthfill.model (never depthfill.train) and only when the network is needed.
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ._checks import as_depth, check_fits_in_memory, check_number, float_color_error
from .errors import InputError
from .geometry import fit_intrinsics, resize_with_intrinsics, warn_unlikely_inputs
from .solve import occlusion_weight_from_probabilities, solve_depth
from .solve.refill import BOUND_MARGIN, confidence_map, refill_and_bound
from .types import SOLVE_DEFAULTS as _D
from .types import ADAPT_LR, ADAPT_STEPS, ADAPT_THRESHOLD_DEG, Cues, Intrinsics, SolveOptions, SolverInfo
from .types import SEQUENCE_ADAPT_STEPS as SEQUENCE_ADAPT_STEPS  # Completer.adapt_to_sequence's default


class Method(enum.StrEnum):
    """The methods of :func:`depthfill.complete` that are not classical baselines (those:
    depthfill.baselines.BASELINES)."""

    OURS = "ours"
    """The network's normals and boundaries -> the global solve (the paper's method)."""
    FCN = "fcn"
    """The FCN depth->depth baseline: a network that reads raw depth and outputs completed depth directly."""


#: The methods that run the normal/boundary network.
METHODS_NETWORK = (Method.OURS,)
#: Adam steps of scene adaptation for ``complete(adapt=True)`` (docs/model.md: its gain and cost).
DEFAULT_ADAPT_STEPS = ADAPT_STEPS
#: Scene adaptation's steps see the frame at this fraction of the network's width (224 of the bundled networks'
#: 320 px): half the time per frame, and within 0-3 points of the completion at 320 px in the rooms the network
#: never saw (320 / 224 px: office desk -37% / -36% vs Smooth, cabinet +8% / +8%, the kitchen -31% / -28%;
#: docs/model.md). The adapted network still predicts at its native width.
ADAPT_WIDTH_FRACTION = 0.7
#: Weight of the adaptation's boundary term (raw depth jumps = occlusion, flat observed pixels = none).
ADAPT_BOUNDARY_WEIGHT = 0.1
#: At most this many frames of a sequence (evenly spaced) are held in memory for sequence adaptation.
SEQUENCE_ADAPT_MAX_FRAMES = 200
#: Default factor on the tangent term's weight at missing pixels: 0.1 completes rooms the network never saw
#: better (tum-fr1-rpy held out: Rel -18% -> -25% vs Smooth) at no cost in the training room (kitchen val:
#: 0.0120 vs 0.0121); 1.0 is the paper's energy. docs/model.md, "The solve's hole rule".
HOLE_TANGENT_SCALE = 0.1
#: Default width of the image-border band (fraction of the image width; 16 px at 320) whose missing pixels get no
#: tangent term: border strips are extrapolated from one rim, where the smoothness term's flat continuation
#: beats the network's normals (held-out cabinet Rel +31% -> -1% vs Smooth, office desk -25% -> -27%, kitchen
#: val 0.0121 -> 0.0122). docs/model.md, "The solve's hole rules".
BORDER_BAND = 0.05
#: The band with scene adaptation (``adapt``): the adapted normals hold at the border in the office desk, where
#: 0.05 would cost -39% -> -32%; 0.03 costs 1 point there and takes the cabinet from +15% to +7%.
BORDER_BAND_ADAPTED = 0.03
FCN_CHECKPOINT = Path(__file__).resolve().parent / "assets" / "models" / "fcn_depth.pt"


@dataclasses.dataclass(frozen=True)
class Completion:
    """A completed depth map and what produced it.

    Attributes:
        depth: (H, W) float32 metres at every pixel (H, W = the output resolution).
        intrinsics: Intrinsics of the output resolution.
        method: "ours" or a baseline name.
        normals: (H, W, 3) float32 predicted unit normals, OpenCV frame; None for baselines.
        boundary_probs: (H, W, 3) float32 (none, occlusion, crease) probabilities; None for baselines.
        weight: (H, W) float32 weight of the tangent term in the solve (1 = full weight): the occlusion weight
            (1 - P_occlusion)^3 times the hole rules' factors (``hole_tangent_scale`` at missing pixels, 0 in the
            image-border band); None if unused. The occlusion weight alone:
            ``depthfill.solve.occlusion_weight_from_probabilities(boundary_probs)``.
        confidence: (H, W) float32 in [0, 1]: 1 on observed pixels, decaying with the distance to the nearest
            observed pixel inside holes, 0 where the solve is underconstrained. A heuristic, not a probability.
        underconstrained: (H, W) bool: missing pixels in regions that occlusion boundaries cut off from every
            observed depth; their depth is a harmonic fill from the pixels around them and is unreliable.
        n_clamped: pixels whose solved depth fell outside the bounds and was clamped.
        timings: seconds per stage ("network", "solve", "total", ...).
        solver: the SolverInfo of the main solve (None for baselines without a solve record).
        network: what predicted the cues: Predictor.describe() plus "adapted" (bool) and "adapt_steps"; None
            for the baselines and for cues passed in.
    """

    depth: np.ndarray
    intrinsics: Intrinsics
    method: str
    normals: np.ndarray | None = None
    boundary_probs: np.ndarray | None = None
    weight: np.ndarray | None = None
    confidence: np.ndarray | None = None
    underconstrained: np.ndarray | None = None
    n_clamped: int = 0
    timings: dict = dataclasses.field(default_factory=dict)
    solver: SolverInfo | None = None
    network: dict | None = None

    def record(self) -> dict:
        """JSON-serialisable summary (no arrays)."""
        return {"method": self.method, "size": [int(self.depth.shape[1]), int(self.depth.shape[0])],
                "intrinsics": dataclasses.asdict(self.intrinsics),
                "underconstrained_pixels": int(self.underconstrained.sum()) if self.underconstrained is not None else 0,
                "clamped_pixels": int(self.n_clamped), "timings_s": dict(self.timings),
                "solver": self.solver.to_dict() if self.solver is not None else None, "network": self.network}


def network_runtime(runtime: str, *, method: str, adapt) -> str:
    """The runtime that loads a method's network: ``runtime`` as asked, but torch where the network trains
    (``adapt``) and for the FCN baseline (no exported graph)."""
    return "torch" if adapt or method == Method.FCN else runtime


@functools.lru_cache(maxsize=4)
def _default_predictor(path, device: str, runtime: str):
    from .model.ort import OrtPredictor, choose_runtime

    chosen, onnx_path = choose_runtime(runtime, device=device, checkpoint=path)
    if chosen == "onnx" and onnx_path is not None:  # the graph was found beside its checkpoint: X.onnx for X.pt
        return OrtPredictor(onnx_path, checkpoint=onnx_path.with_suffix(".pt"))
    from .model.device import resolve_device
    from .model.predictor import Predictor

    return Predictor.load(path, device=str(resolve_device(device)))


def load_predictor(path=None, *, device: str = "cpu", runtime: str = "torch"):
    """The network (cached per path, device and runtime): ``path=None`` = the default model bundled with the
    package; ``runtime`` "torch", "onnx" or "auto" (depthfill.model.ort.choose_runtime: ONNX Runtime on CPUs
    without bf16 where the checkpoint has its exported graph); ``device`` "auto", "cpu" or "cuda[:N]"."""
    return _default_predictor(None if path is None else str(path), str(device), runtime)


def check_options(options) -> dict:
    """The keyword options of :func:`complete_frame` (any subset of them, as ``complete()`` and
    :class:`depthfill.Completer` take them), checked before anything is computed: InputError naming the option.
    Returns the options with ``output_size`` as a (width, height) tuple of ints."""
    from .baselines import BASELINES
    from .solve.backends import BACKENDS

    o = dict(options)
    if "method" in o:
        methods = tuple(m.value for m in Method) + tuple(BASELINES)
        if not isinstance(o["method"], str) or o["method"] not in methods:
            raise InputError(f"method must be one of {', '.join(methods)}, got {o['method']!r}")
    if o.get("output_size") is not None:
        size = o["output_size"]
        try:
            w, h = size
            ok = all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in (w, h))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise InputError(f"output_size must be (width, height) integers, got {size!r}")
        if w < 16 or h < 16:
            raise InputError(f"output_size must be at least 16x16, got {w}x{h}")
        o["output_size"] = (int(w), int(h))
    numbers = {  # name: (label, low, low_open, high, allow_none)
        "max_range": ("max_range (metres)", 0, True, None, True),
        "anchor_depth": ("anchor_depth (metres)", 0, True, None, True),
        "bound_margin": ("bound_margin", 0, False, None, True),
        "data_weight": ("data_weight", 0, True, None, False),
        "smoothness_weight": ("smoothness_weight", 0, True, None, False),  # 0: a singular system off the data
        "tangent_weight": ("tangent_weight", 0, False, None, False),
        "adapt_lr": ("adapt_lr", 0, True, None, False),
        "adapt_threshold": ("adapt_threshold (degrees)", 0, False, 180, False),
        "hole_tangent_scale": ("hole_tangent_scale (a factor on the tangent weight)", 0, False, 1, False),
    }
    for name, (label, low, low_open, high, allow_none) in numbers.items():
        if name in o:
            check_number(o[name], label, low=low, low_open=low_open, high=high, allow_none=allow_none)
    if "border_band" in o:
        check_number(o["border_band"], "border_band (a fraction of the image width)", low=0, high=0.5,
                     high_open=True, allow_none=True)
    if "adapt" in o:
        adapt = o["adapt"]
        if not (isinstance(adapt, (bool, np.bool_, int, np.integer)) and int(adapt) >= 0):
            raise InputError(f"adapt must be True/False or a whole number of steps >= 0, got {adapt!r}")
    for name in ("occlusion_weighting", "preserve_observed", "hole_reliability"):
        if name in o and not isinstance(o[name], (bool, np.bool_)):
            raise InputError(f"{name} must be True or False, got {o[name]!r}")
    if "backend" in o and o["backend"] not in BACKENDS:
        raise InputError(f"backend must be one of {', '.join(BACKENDS)}, got {o['backend']!r}")
    if o.get("method_options") is not None and not isinstance(o["method_options"], dict):
        raise InputError("method_options must be a dict of keyword arguments, got "
                         f"{type(o['method_options']).__name__}")
    if "method" in o:
        _check_method_options(o)
    return o


#: complete()'s options that only method "ours" uses (its network, its solve): given to another method they would
#: change nothing.
OURS_ONLY_OPTIONS = ("occlusion_weighting", "bound_margin", "data_weight", "smoothness_weight", "tangent_weight",
                     "backend", "adapt", "adapt_lr", "adapt_threshold", "hole_tangent_scale", "hole_reliability",
                     "border_band")


def _check_method_options(o: dict) -> None:
    """InputError for an option the chosen method would ignore: one of :data:`OURS_ONLY_OPTIONS` away from its
    default with a baseline or the FCN, ``method_options`` with "ours" / "fcn", or a ``method_options`` key the
    baseline does not take (listing those it does)."""
    import inspect

    method, extra = o["method"], o.get("method_options") or {}
    if method in (Method.OURS.value, Method.FCN.value):
        if extra:
            raise InputError(f"method_options are a baseline's own options; method {method!r} takes none (got "
                             f"{sorted(extra)}): give complete()'s keywords instead")
        if method == Method.OURS.value:
            return
    defaults = {k: p.default for k, p in inspect.signature(complete_frame).parameters.items()}
    changed = [k for k in OURS_ONLY_OPTIONS if k in o and not _same(o[k], defaults[k])]
    if method == Method.FCN.value:
        if changed:
            raise InputError(f"{', '.join(changed)}: method 'fcn' predicts the depth directly (no normals, no "
                             "solve), so it uses none of them")
        return
    from .baselines import get_baseline

    takes = [k for k, p in inspect.signature(get_baseline(method)).parameters.items()
             if p.kind is inspect.Parameter.KEYWORD_ONLY]
    if changed:
        hint = [k for k in changed if k in takes]
        raise InputError(f"{', '.join(changed)}: {'options' if len(changed) > 1 else 'an option'} of method 'ours' "
                         f"(its network and solve), unused by method {method!r}"
                         + (f"; give its own {', '.join(hint)} in method_options={{...}}" if hint else "")
                         + f" (method {method!r} takes {', '.join(takes) or 'no options'})")
    unknown = sorted(set(extra) - set(takes))
    if unknown:
        raise InputError(f"method_options {unknown}: method {method!r} takes {', '.join(takes) or 'no options'}")


def _same(a, b) -> bool:
    try:
        return bool(a == b) or (a is None and b is None)
    except Exception:  # noqa: BLE001 - arrays and other odd values: not the default
        return False


def channel_first_error(shape) -> InputError:
    """The error for a numpy color given channel-first ((3, H, W) or (B, 3, H, W))."""
    return InputError(f"color has shape {tuple(shape)}, channel-first: numpy colors are (H, W, 3) (or "
                      "(B, H, W, 3)): give np.moveaxis(color, -3, -1); torch tensors (B, 3, H, W) in [0, 1] are read "
                      "as such by Completer.complete_batch")


def _check_color(color) -> np.ndarray:
    c = np.asarray(color)
    if c.ndim == 3 and c.shape[0] == 3 and c.shape[2] != 3:
        raise channel_first_error(c.shape)
    if c.ndim != 3 or c.shape[2] != 3:
        raise InputError(f"color must be (H, W, 3) RGB, got shape {c.shape}")
    if c.dtype != np.uint8:
        raise float_color_error(c.dtype)
    return c



def anchored(raw_depth: np.ndarray, anchor_depth: float | None) -> np.ndarray:
    """The depth-estimation mode's input: ``raw_depth`` itself when it has an observed pixel; else zeros with
    the centre pixel (H // 2, W // 2) at ``anchor_depth`` metres (the paper uses 3 m).

    Args:
        raw_depth: (H, W) float metres, 0 = missing.
        anchor_depth: metres, > 0; None is an InputError for a depth map without an observed pixel.

    Returns:
        (H, W) float32 metres.

    >>> anchored(np.zeros((3, 4), np.float32), 3.0)
    array([[0., 0., 0., 0.],
           [0., 0., 3., 0.],
           [0., 0., 0., 0.]], dtype=float32)
    """
    raw = np.asarray(raw_depth, np.float32)
    if np.any(raw > 0):
        return raw
    if anchor_depth is None:
        raise InputError("the depth has no observed pixel: give anchor_depth (CLI --anchor-depth, e.g. 3.0) "
                         "to solve up to scale from the predicted normals (the depth-estimation mode)")
    if not anchor_depth > 0:
        raise InputError(f"anchor_depth must be > 0, got {anchor_depth}")
    out = np.zeros_like(raw)
    out[raw.shape[0] // 2, raw.shape[1] // 2] = anchor_depth
    return out


def _load_fcn(predictor):
    """The FCN depth->depth network: ``predictor`` or the bundled FCN_CHECKPOINT; InputError unless it reads depth
    and has a depth head."""
    if predictor is None:
        predictor = load_predictor(FCN_CHECKPOINT)
    cfg = predictor.config
    if "depth" not in cfg.outputs or cfg.inputs == "color":
        raise InputError(f"method 'fcn' needs a network that reads depth and has a depth head; this one reads "
                         f"{cfg.inputs!r} and predicts {', '.join(cfg.outputs)}")
    return predictor


def _resample(image: np.ndarray, K: Intrinsics, output_size, interpolation: str) -> np.ndarray:
    return resize_with_intrinsics(image, K, output_size, interpolation=interpolation)[0]


def complete_from_cues(raw_depth: np.ndarray, cues: Cues, intrinsics: Intrinsics,
                       options: SolveOptions = _D, *, method: str = "ours",
                       occlusion_weighting: bool = True, tangent_factors: Sequence[np.ndarray] = (),
                       output_size: tuple[int, int] | None = None, bound_margin: float | None = BOUND_MARGIN,
                       max_range: float | None = None, preserve_observed: bool = False,
                       timings: dict[str, float] | None = None, t0: float | None = None) -> Completion:
    """The completion core every method shares: cues -> solve -> refill-and-bound -> preserve-observed ->
    confidence (or, for a method's own depth, only the last three).

    Args:
        raw_depth: (H, W) float32 metres, 0 = missing, already cut at ``max_range`` and anchored (see
            :func:`anchored`): what the solve is given.
        cues: what the method knows besides the raw depth (all at (H, W)). ``cues.depth`` set: that depth is
            used directly (no solve; FCN, baselines). Else normals and/or depth derivatives go to the solve.
        intrinsics: Intrinsics of the (H, W) images, pixels.
        options: the energy's weights and the solver's settings.
        method: the Completion's method name.
        occlusion_weighting: weight the tangent (and derivative) residuals by W = (1 - P_occlusion)^3 from
            ``cues.boundary_probs``; False (or no boundary probabilities) = B = 1.
        tangent_factors: (H, W) factors in [0, 1] multiplied into the tangent weight, in order (the hole
            rules of :func:`depthfill.complete`); the occlusion weight alone decides the underconstrained regions.
        output_size: (width, height) of the solve and the output; None = (W, H). Depth is resampled nearest,
            normals, weights and probabilities bilinearly, the intrinsics with them.
        bound_margin: the observed-range bound of :func:`refill_and_bound` (None = none).
        max_range: metres; the output is clamped to it.
        preserve_observed: copy the observed depths to the output exactly.
        timings: dict the stage times (seconds) are added to; t0: perf_counter() at the start ("total").

    Returns:
        Completion at the output resolution.
    """
    timings = {} if timings is None else timings
    t0 = time.perf_counter() if t0 is None else t0
    raw, K = raw_depth, intrinsics
    H, W = raw.shape
    resize = output_size is not None and tuple(output_size) != (W, H)
    size: tuple[int, int] = output_size if output_size is not None else (W, H)
    if cues.depth is not None:
        depth, out_K, raw_o = cues.depth, K, raw
        if resize:
            depth, out_K = resize_with_intrinsics(depth, K, size, interpolation="bilinear")
            raw_o = _resample(raw, K, size, "nearest")
        if preserve_observed:
            depth = np.where(raw_o > 0, raw_o, depth)
        if max_range is not None:
            depth = np.minimum(depth, max_range)
        timings["total"] = time.perf_counter() - t0
        none = np.zeros(depth.shape, bool)
        return Completion(depth=depth.astype(np.float32), intrinsics=out_K, method=method,
                          confidence=confidence_map(raw_o, none), underconstrained=none, timings=timings)

    t = time.perf_counter()
    normals, probs, derivs = cues.normals, cues.boundary_probs, cues.depth_derivatives
    weight = occlusion_weight_from_probabilities(probs) if (occlusion_weighting and probs is not None) else None
    solve_weight = weight
    for factor in tangent_factors:
        solve_weight = factor if solve_weight is None else solve_weight * factor
    out_K = K
    raw_s, normals_s, weight_s, solve_weight_s = raw, normals, weight, solve_weight
    if resize:
        raw_s, out_K = resize_with_intrinsics(raw, K, size, interpolation="nearest")
        if normals is not None:
            normals_s = _resample(normals, K, size, "bilinear")
            normals_s = normals_s / np.maximum(np.linalg.norm(normals_s, axis=-1, keepdims=True), 1e-6)
        if weight is not None:
            weight_s = np.clip(_resample(weight, K, size, "bilinear"), 0, 1)
        if solve_weight is not None:
            solve_weight_s = np.clip(_resample(solve_weight, K, size, "bilinear"), 0, 1)
        if derivs is not None:
            raise InputError("depth derivatives are per pixel of the input: output_size must be the input size")
    timings["resample"] = timings.get("resample", 0.0) + time.perf_counter() - t

    t = time.perf_counter()
    depth, info = solve_depth(raw_s, normals_s, solve_weight_s, out_K, depth_derivatives=derivs,
                              derivative_pixel_weight=weight_s if derivs is not None else None,
                              **options.solve_kwargs())
    timings["solve"] = time.perf_counter() - t

    # no drift: regions cut off from all observed depth are refilled harmonically from the depth around
    # them (the solve only knows them up to scale), then everything is bounded. The occlusion weight alone
    # decides what is cut off: a hole whose tangent term the reliability rule switched off is held by the
    # smoothness term and its rim, as in the Smooth baseline, and is not underconstrained.
    t = time.perf_counter()
    depth, under, n_clamped = refill_and_bound(depth, raw_s, normals_s, weight_s, bound_margin=bound_margin,
                                               max_range=max_range)
    if n_clamped > 0.5 * depth.size:
        from .errors import warn_input

        warn_input(f"{n_clamped} of {depth.size} pixels were clamped to the observed depth range: the solve is "
                   "degenerate (weights far from the defaults, e.g. a tangent_weight that outweighs the data term?)")
    if preserve_observed:
        depth = np.where(raw_s > 0, raw_s, depth)
    confidence = confidence_map(raw_s, under)
    timings["checks"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    if resize and probs is not None:
        probs = _resample(probs, K, size, "bilinear")
    return Completion(depth=depth.astype(np.float32), intrinsics=out_K, method=method, normals=normals_s,
                      boundary_probs=probs, weight=solve_weight_s, confidence=confidence, underconstrained=under,
                      n_clamped=n_clamped, timings=timings, solver=info)


def complete_frame(color, raw_depth, intrinsics, *, method: str = "ours", predictor=None,
                   output_size: tuple[int, int] | None = None, occlusion_weighting: bool = True,
                   preserve_observed: bool = False, max_range: float | None = None, anchor_depth: float | None = None,
                   bound_margin: float | None = BOUND_MARGIN, data_weight: float = _D.data_weight,
                   smoothness_weight: float = _D.smoothness_weight, tangent_weight: float = _D.tangent_weight,
                   backend: str = _D.backend, method_options: dict | None = None,
                   adapt: bool | int = False, adapt_lr: float = ADAPT_LR, adapt_threshold: float = ADAPT_THRESHOLD_DEG,
                   hole_tangent_scale: float = HOLE_TANGENT_SCALE,
                   hole_reliability: bool = False, border_band: float | None = None,
                   cues: Cues | None = None) -> Completion:
    """One frame, numpy in, Completion out: the core that :class:`depthfill.Completer` calls. ``color`` (H, W, 3)
    uint8, ``raw_depth`` (H, W) float metres (0 = missing), ``intrinsics`` anything :func:`as_intrinsics` takes;
    every keyword is documented on :func:`depthfill.complete`, except ``cues``: the frame's normals and boundary
    probabilities when they are known already (the oracle), in place of the network's."""
    t0 = time.perf_counter()
    output_size = check_options(dict(
        method=method, output_size=output_size, occlusion_weighting=occlusion_weighting,
        preserve_observed=preserve_observed, max_range=max_range, anchor_depth=anchor_depth,
        bound_margin=bound_margin, data_weight=data_weight, smoothness_weight=smoothness_weight,
        tangent_weight=tangent_weight, backend=backend, method_options=method_options, adapt=adapt,
        adapt_lr=adapt_lr, adapt_threshold=adapt_threshold, hole_tangent_scale=hole_tangent_scale,
        hole_reliability=hole_reliability, border_band=border_band))["output_size"]
    raw, K, bound_margin, anchor_only = _frame_inputs(color, raw_depth, intrinsics, output_size=output_size,
                                                      max_range=max_range, anchor_depth=anchor_depth,
                                                      bound_margin=bound_margin)
    color = np.asarray(color)
    timings: dict[str, float] = {}

    def direct(depth: np.ndarray, name: str) -> Completion:
        return complete_from_cues(raw, Cues(depth=depth), K, method=name, output_size=output_size,
                                  preserve_observed=preserve_observed, max_range=max_range, timings=timings, t0=t0)

    if method == Method.FCN:
        t = time.perf_counter()
        fcn = _load_fcn(predictor)
        depth = np.maximum(fcn.predict(color, raw)["depth"], 0).astype(np.float32)
        timings["network"] = time.perf_counter() - t
        return dataclasses.replace(direct(depth, Method.FCN.value), network=_network_record(fcn, 0))
    if method != Method.OURS:
        from .baselines import get_baseline

        fill = get_baseline(method)
        t = time.perf_counter()
        depth = fill(color, raw, K, **(method_options or {}))
        timings["solve"] = time.perf_counter() - t
        return direct(depth, method)
    adapting = False
    network = None  # cues passed in: no network's
    if cues is not None:
        _check_cues(cues, raw.shape)
    else:
        cues, adapting, network = _network_cues(color, raw, K, predictor=predictor, adapt=adapt, adapt_lr=adapt_lr,
                                                adapt_threshold=adapt_threshold, timings=timings)
    if border_band is None:
        border_band = BORDER_BAND_ADAPTED if adapting else BORDER_BAND
    if cues.normals is None:
        raise InputError("the network has no normal head; method 'ours' needs normals")
    t = time.perf_counter()
    factors = _tangent_factors(raw, cues.normals, K, hole_tangent_scale=hole_tangent_scale,
                               hole_reliability=hole_reliability, border_band=border_band)
    timings["resample"] = time.perf_counter() - t  # the weight stage: complete_from_cues adds its own part
    opts = SolveOptions(data_weight=data_weight, smoothness_weight=smoothness_weight,
                        tangent_weight=tangent_weight, backend=backend)
    result = complete_from_cues(raw, cues, K, opts, method=Method.OURS.value, occlusion_weighting=occlusion_weighting,
                                tangent_factors=factors, output_size=output_size, bound_margin=bound_margin,
                                max_range=max_range, preserve_observed=preserve_observed, timings=timings, t0=t0)
    if anchor_only and result.confidence is not None:  # no pixel was observed: the made-up anchor is not one
        result = dataclasses.replace(result, confidence=np.zeros_like(result.confidence))
    return result if network is None else dataclasses.replace(result, network=network)


def adapt_width(config, fraction: float = ADAPT_WIDTH_FRACTION) -> int:
    """The width (pixels, a multiple of 2**levels, at least one such multiple) that scene adaptation's steps
    run at for a network of ``config`` (a ModelConfig): ``fraction`` of its native width, rounded."""
    m = config.multiple
    return max(m, int(round(config.native_width * fraction / m)) * m)


def _network_record(predictor, adapt_steps: int) -> dict:
    """Completion.network: the predictor's describe() (a stand-in without one: its class name) + adaptation."""
    describe = getattr(predictor, "describe", None)
    rec = describe() if callable(describe) else {"arch": type(predictor).__name__}
    return {**rec, "adapted": adapt_steps > 0, "adapt_steps": int(adapt_steps)}


def _frame_inputs(color, raw_depth, intrinsics, *, output_size, max_range, anchor_depth, bound_margin
                  ) -> tuple[np.ndarray, Intrinsics, float | None, bool]:
    """The checked inputs of one frame: (raw (H, W) float32 metres cut at max_range and anchored, the
    Intrinsics with the size stated, the bound margin: None in the anchored depth-estimation mode, whether the
    depth was only the anchor)."""
    color = _check_color(color)
    raw = as_depth(raw_depth, name="raw_depth").astype(np.float32)
    if color.shape[:2] != raw.shape:
        raise InputError(f"color is {color.shape[1]}x{color.shape[0]} but depth is {raw.shape[1]}x{raw.shape[0]}: "
                         "they must be registered at the same size (read_frame(resize=True), the CLI's --resize, "
                         "resamples the color)")
    H, W = raw.shape
    if H < 2 or W < 2:  # before the network runs (the solve needs a 2x2 grid)
        raise InputError(f"raw_depth must be at least 2x2 pixels, got {W}x{H}")
    check_fits_in_memory(*(output_size or (W, H)), what="completing the depth")
    K = fit_intrinsics(intrinsics, W, H, what="the depth")  # rescaled when stated for another size, same aspect
    K.check_principal_point(W, H)
    warn_unlikely_inputs(raw, K)
    if max_range is not None:
        if anchor_depth is not None and anchor_depth > max_range:
            raise InputError(f"anchor_depth ({anchor_depth:g} m) lies beyond max_range ({max_range:g} m): every "
                             "pixel would be clamped to max_range; give an anchor within it (the CLI's "
                             "--anchor-depth, --max-range)")
        uncut = raw
        raw = np.where(raw > max_range, 0, raw).astype(np.float32)
        if np.any(uncut > 0) and not np.any(raw > 0):
            raise InputError(f"max_range = {max_range:g} m drops every observed pixel (the nearest is "
                             f"{float(uncut[uncut > 0].min()):.3g} m away; the CLI's --max-range)")
    anchor_only = not np.any(raw > 0)
    if anchor_only:
        raw = anchored(raw, anchor_depth)
        bound_margin = None  # one anchor pixel says nothing about the scene's depth range
    return raw, K, bound_margin, anchor_only


def _network_cues(color, raw, K, *, predictor, adapt, adapt_lr, adapt_threshold, timings
                  ) -> tuple[Cues, bool, dict]:
    """The network stage of "ours" (at its native size inside the predictor; outputs at the input size), whether
    the network was adapted to the frame (asked for, and its normals disagree with the raw depth's by more than
    ``adapt_threshold`` degrees; then ``timings`` has "adapt"), and Completion.network's record."""
    from .model.encoding import predict_frame

    t = time.perf_counter()
    if predictor is None:
        predictor = load_predictor()
    steps = DEFAULT_ADAPT_STEPS if adapt is True else int(adapt or 0)  # checked by check_options
    pred = predict_frame(predictor, color, raw, K)
    _check_finite_predictions(pred, "the network")
    adapted = False
    if steps and pred.get("normals") is not None:
        from .model.adapt import adapt_predictor, raw_normal_disagreement

        if not hasattr(predictor, "model"):
            raise InputError("scene adaptation trains the network: it needs a torch Predictor, not "
                             f"{type(predictor).__name__} (runtime 'torch')")

        # a network that already agrees with the frame's depth knows the room: adapting it would cost
        if adapt_threshold <= 0 or raw_normal_disagreement(pred["normals"], raw, K) > adapt_threshold:
            # the adapted copy predicts both heads: normals trained on the raw depth's normals, boundaries on its
            # depth jumps (without that term the boundary head erodes: occlusion recall 0.08 -> 0.01 on a held-out
            # room; with it 0.08 -> 0.71)
            model, _ = adapt_predictor(predictor, color, raw, K, steps=steps, lr=adapt_lr,
                                       boundary_weight=ADAPT_BOUNDARY_WEIGHT, width=adapt_width(predictor.config))
            pred = predict_frame(model, color, raw, K)
            _check_finite_predictions(pred, f"scene adaptation diverged ({steps} steps at adapt_lr={adapt_lr:g}: "
                                            "lower adapt_lr, the CLI's --adapt-lr); the adapted network")
            timings["adapt"] = time.perf_counter() - t
            adapted = True
    timings["network"] = time.perf_counter() - t
    return (Cues(normals=pred.get("normals"), boundary_probs=pred.get("boundary_probs")), adapted,
            _network_record(predictor, steps if adapted else 0))


def _check_cues(cues, shape: tuple[int, int]) -> None:
    """InputError for ``cues=`` that is not a :class:`Cues`, or whose boundary probabilities are not (H, W, 3) at
    the depth's size (the normals are checked by the solve)."""
    if not isinstance(cues, Cues):
        raise InputError("cues must be a depthfill.types.Cues(normals=..., boundary_probs=...), got "
                         f"{type(cues).__name__}")
    probs = cues.boundary_probs
    if probs is not None:
        p = np.asarray(probs)
        if p.shape != (*shape, 3):
            raise InputError(f"cues.boundary_probs must be (H, W, 3) = {(*shape, 3)} (none, occlusion, crease), got "
                             f"shape {p.shape}")


def _check_finite_predictions(pred: dict, who: str) -> None:
    """InputError when a network's normals or boundary probabilities hold NaN / inf (a diverged adaptation, a
    checkpoint with broken weights): named as such, not as a bad boundary input further on."""
    for key in ("normals", "boundary_probs"):
        v = pred.get(key)
        if v is not None and not np.isfinite(v).all():
            bad = int((~np.isfinite(v)).any(axis=-1).sum()) if v.ndim == 3 else int((~np.isfinite(v)).sum())
            raise InputError(f"{who} predicted non-finite {key.replace('_', ' ')} at {bad} pixels")


def _tangent_factors(raw, normals, K, *, hole_tangent_scale: float, hole_reliability: bool,
                     border_band: float = 0.0) -> list[np.ndarray]:
    """The factors the tangent-weight rules of :func:`depthfill.complete` multiply into the occlusion weight, in
    order: the hole scale / rim-reliability factor, then the image-border band (each (H, W) float32 in [0, 1])."""
    factors = []
    if hole_reliability or hole_tangent_scale != 1.0:
        from .geometry import normals_from_depth
        from .solve import hole_tangent_scale as _hole_scale

        factors.append(_hole_scale(raw, normals, normals_from_depth(raw, K) if hole_reliability else None,
                                   base=hole_tangent_scale, trust_deg=20.0 if hole_reliability else None))
    if border_band:
        from .solve import border_band_scale

        factors.append(border_band_scale(raw, border_band))
    return factors
