"""The one-call API: color + raw depth -> network (normals, boundaries) -> occlusion weights -> global solve ->
Completion.

:func:`complete` builds a :class:`depthfill.Completer` for one call; the per-frame work is
:func:`depthfill.core.complete_frame`. The names of the completion core (``Completion``, ``complete_from_cues``,
``Method``, ``load_predictor``, ...) are re-exported here: ``depthfill.pipeline.complete_from_cues`` is
``depthfill.core.complete_from_cues``.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ._inputs import is_rgbd_image
from ._threads import limit_threads
from .completer import Completer
from .core import (ADAPT_BOUNDARY_WEIGHT, ADAPT_THRESHOLD_DEG, BORDER_BAND, BORDER_BAND_ADAPTED, DEFAULT_ADAPT_STEPS,
                   FCN_CHECKPOINT, HOLE_TANGENT_SCALE, METHODS_NETWORK, Completion, Method, anchored,
                   complete_from_cues, load_predictor)
from .errors import InputError
from .solve.refill import BOUND_MARGIN, confidence_map, harmonic_fill, refill_and_bound, underconstrained_regions
from .types import ADAPT_LR
from .types import SOLVE_DEFAULTS as _D
from .types import Cues, IntrinsicsLike, SolveOptions

#: The no-drift step and the confidence map live in depthfill.solve.refill; their names here are the API's.
__all__ = ["ADAPT_BOUNDARY_WEIGHT", "ADAPT_THRESHOLD_DEG", "BORDER_BAND", "BORDER_BAND_ADAPTED", "DEFAULT_ADAPT_STEPS",
           "FCN_CHECKPOINT", "HOLE_TANGENT_SCALE", "METHODS_NETWORK",
           "Completion", "Cues", "Method", "SolveOptions", "anchored", "complete", "complete_from_cues",
           "confidence_map", "harmonic_fill", "load_predictor", "refill_and_bound", "underconstrained_regions"]


@limit_threads
def complete(color: np.ndarray | Any, raw_depth: np.ndarray | Any = None, intrinsics: IntrinsicsLike | Any = None, *,
             method: str = "ours", predictor=None, model=None,
             device: str = "auto", runtime: str = "auto", threads: int | None = None, depth_scale: float | None = None,
             output_size: tuple[int, int] | None = None, occlusion_weighting: bool = True,
             preserve_observed: bool = False, max_range: float | None = None, depth_trunc: float | None = None,
             anchor_depth: float | None = None, bound_margin: float | None = BOUND_MARGIN,
             data_weight: float = _D.data_weight, smoothness_weight: float = _D.smoothness_weight,
             tangent_weight: float = _D.tangent_weight, backend: str = _D.backend,
             method_options: dict | None = None, adapt: bool | int = False, adapt_lr: float = ADAPT_LR,
             adapt_threshold: float = ADAPT_THRESHOLD_DEG, hole_tangent_scale: float = HOLE_TANGENT_SCALE,
             hole_reliability: bool = False,
             border_band: float | None = None, cues: Cues | None = None):
    """Complete the missing pixels of one RGB-D frame (or a batch).

    Args:
        color: (H, W, 3) uint8 RGB, registered to the depth (for an unregistered sensor, register the depth
            into the color camera first: :func:`depthfill.register_depth`, and pass the rig's color
            intrinsics). Also: an ``open3d.geometry.RGBDImage`` (then ``raw_depth`` is omitted and the
            intrinsics may come second: ``complete(rgbd, K)``); a batch (B, H, W, 3); a torch tensor
            (B, 3, H, W) or (3, H, W) float in [0, 1] (kornia's convention).
        raw_depth: (H, W) float metres, 0 = missing (any sparsity: a few hundred LiDAR-like points work);
            integer sensor units with ``depth_scale``; (B, H, W) for a batch; a tensor (B, 1, H, W).
        intrinsics: Intrinsics, (fx, fy, cx, cy), a 3x3 K (numpy or torch), an
            ``open3d.camera.PinholeCameraIntrinsic`` of the (H, W) images, pixels, or a camera preset's name
            ("kinect-v1", "tum", ...: ``depthfill.io.CAMERA_PRESETS``, the CLI's ``--camera``); intrinsics
            stated for another resolution of the same aspect ratio are rescaled
            (:func:`depthfill.geometry.fit_intrinsics`, as the ``complete`` command does), another aspect ratio
            is an InputError.
        method: "ours" (network + solve), "fcn" (the FCN depth->depth baseline: a network's depth used
            directly) or a baseline name of depthfill.baselines.BASELINES.
        predictor: a loaded depthfill.model.Predictor (overrides model and device).
        model: network checkpoint path or a bundled network's name ("compact", the default; "fast", a quarter of the
            FLOPs: docs/model.md); None = the default (for "fcn": the bundled depth->depth network). Loaded once
            per path and device, then cached.
        device: "auto" (CUDA when torch sees a GPU, else CPU), "cpu" or "cuda[:N]" (an InputError where
            torch sees no GPU).
        runtime: what runs the network: "auto" (ONNX Runtime on CPUs without bf16, where onnxruntime is installed
            and the network has its exported graph: 1.15-1.2x faster there and no torch import; else torch),
            "torch" or "onnx" (depthfill.model.ort). ``adapt`` always runs on torch.
        threads: torch intra-op threads; None = measured per call: on machines with up to 4 cores every core
            when other processes left them idle over the last >= 0.25 s, else 1 (the first calls: 1); with more
            threads than idle cores one network call took 5-17x longer ($DEPTHFILL_THREADS overrides). BLAS
            runs on one thread throughout.
        depth_scale: units per metre of integer depth (Open3D's meaning: 1000 for uint16 millimetres, 5000
            for TUM); None = ``raw_depth`` must be float metres.
        output_size: (width, height) of the solve and the output; default the input size. Inputs are
            resampled (depth nearest, normals/weights bilinear) and the intrinsics rescaled with them.
        occlusion_weighting: use W = (1 - P_occlusion)^3 (the paper); False = B = 1 (ablation).
        preserve_observed: copy observed depths to the output exactly. Without it the solve moves them by its
            trade-off between the data term and the others: ~1 mm on median, but up to metres at a depth jump the
            network's boundaries missed (an observed pixel pulled towards the surface next to it).
        max_range: metres; raw depth beyond it is treated as missing and the output is clamped to it.
        depth_trunc: Open3D's name for ``max_range`` (give one of them).
        anchor_depth: metres; with no observed pixel, pin the centre pixel to this depth (the paper's
            depth-estimation setting uses 3 m). Without it an image with no observed depth is an error. The
            range bound (``bound_margin``) is off in this mode.
        bound_margin: the solved depth is clamped to [min_obs * (1 - m), max_obs * (1 + m)] of the observed
            range (m = bound_margin); None disables the bound.
        data_weight, smoothness_weight, tangent_weight: the solve's lambda_D, lambda_S, lambda_N.
        backend: linear solver (see depthfill.solve_depth).
        method_options: a baseline's own keyword arguments (e.g. ``{"smoothness_weight": 0.1}`` for "smooth";
            an unknown key is an InputError listing those it takes). The solve and network options above
            (weights, backend, bound_margin, adapt, the hole rules) are method "ours"' and an InputError with a
            baseline or "fcn", where they would change nothing.
        adapt: scene adaptation (depthfill.model.adapt): fine-tune a copy of the network on this frame's
            raw-depth normals and depth jumps for ``adapt`` Adam steps (True = 20; False/0 = off) and predict
            with the copy. The network itself is not modified. Only frames whose raw depth the network
            disagrees with (``adapt_threshold``) are adapted; ``timings`` has "adapt" for them.
            Costs ~0.15-0.3 s per step at 320x240 on 2 CPU cores; docs/model.md has its measured gain.
        adapt_lr: the adaptation's learning rate.
        adapt_threshold: degrees: ``adapt`` fine-tunes only when the network's normals are on median more than
            this from the frame's raw-depth normals (a room it does not know: on median 31-39 degrees measured,
            against 14-24 in rooms it was trained on, where adapting costs); 0 = always (ADAPT_THRESHOLD_DEG = 27).
        hole_tangent_scale: factor on the tangent term's weight at missing pixels (default 0.1, measured better
            in held-out rooms; 1 = the paper's energy).
        hole_reliability: scale each hole's tangent weight by how well the predicted normals agree with the
            raw depth's normals on its rim (1 at <= 20 degrees, 0 at >= 45; depthfill.solve.hole_tangent_scale).
        border_band: missing pixels within this fraction of the image width from the image's edge get no
            tangent term (smoothness only there; depthfill.solve.border_band_scale). None = 0.05 (16 px at
            320 wide), or 0.03 with ``adapt`` (BORDER_BAND, BORDER_BAND_ADAPTED: measured better in rooms the
            network never saw); 0 = off (the paper's energy, with ``hole_tangent_scale=1``). Frames with under
            half their pixels observed (sparse depth, the depth-estimation mode) get no band.
        cues: one frame's normals and boundary probabilities (depthfill.types.Cues, at the input size) when
            they are known already: used in place of the network's ("ours" only; the benchmark's oracle feeds
            the dataset's true ones).

    Returns:
        Completion (depth at every pixel plus normals, boundaries, weights, confidence, timings); for a batch
        a depthfill.completer.BatchCompletion (``frames`` and the stacked ``depth`` of the input's kind).

    Notes:
        For many frames use :class:`depthfill.Completer`, which this function builds for one call.
    """
    if is_rgbd_image(color) and intrinsics is None and raw_depth is not None and not _looks_like_depth(raw_depth):
        intrinsics, raw_depth = raw_depth, None  # complete(rgbd, K)
    if intrinsics is None:
        raise InputError("intrinsics are required: Intrinsics, (fx, fy, cx, cy), a 3x3 K, an Open3D "
                         "PinholeCameraIntrinsic or a camera preset's name (e.g. 'kinect-v1', 'tum')")
    if depth_trunc is not None:
        if max_range is not None and max_range != depth_trunc:
            raise InputError(f"depth_trunc ({depth_trunc}) is max_range ({max_range}) under Open3D's name: give one")
        max_range = depth_trunc
    completer = Completer(intrinsics, predictor=predictor, model=model, device=device, runtime=runtime,
                          threads=threads,
                          depth_scale=depth_scale, method=method, output_size=output_size,
                          occlusion_weighting=occlusion_weighting, preserve_observed=preserve_observed,
                          max_range=max_range, anchor_depth=anchor_depth, bound_margin=bound_margin,
                          data_weight=data_weight, smoothness_weight=smoothness_weight,
                          tangent_weight=tangent_weight, backend=backend, method_options=method_options,
                          adapt=adapt, adapt_lr=adapt_lr, adapt_threshold=adapt_threshold,
                          hole_tangent_scale=hole_tangent_scale,
                          hole_reliability=hole_reliability, border_band=border_band)
    return completer(color, raw_depth, cues=cues)


def _looks_like_depth(x) -> bool:
    """True for an image-shaped array (not intrinsics)."""
    return np.ndim(x) >= 2 and np.shape(x) != (3, 3)
