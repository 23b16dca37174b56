"""A persistent completer: the network loaded once, the options fixed, frame after frame (sequences, services).

    completer = depthfill.Completer(K, (640, 480))          # loads the network once
    for color, depth in frames:
        result = completer(color, depth)                     # -> Completion
    batch = completer.complete_batch(colors, depths)         # (B, H, W, 3) / (B, H, W) or torch (B, 3, H, W)
    for result in completer.stream(camera_frames, workers=2):  # frames in 2 processes, results in order
        ...

:func:`depthfill.complete` is the one-call form on top of it. The per-frame work is
``depthfill.core.complete_frame``; every keyword option it takes passes through Completer unchanged.
"""
from __future__ import annotations

import dataclasses
import inspect
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import core
from ._sampling import evenly_spaced
from ._inputs import color_from_tensor, depth_to_metres, is_rgbd_image, is_tensor, split_rgbd, to_intrinsics
from ._threads import available_cores, resolve_threads, thread_limits
from ._checks import check_number, check_pixel_pair
from .errors import InputError
from .geometry import fit_intrinsics
from .types import Cues

#: The keyword options of one frame's completion (those of depthfill.core.complete_frame, less predictor and the
#: per-frame cues).
OPTION_NAMES = tuple(name for name, p in inspect.signature(core.complete_frame).parameters.items()
                     if p.kind is inspect.Parameter.KEYWORD_ONLY and name not in ("predictor", "cues"))


@dataclasses.dataclass(frozen=True)
class BatchCompletion:
    """The completions of a batch, in input order.

    Attributes:
        frames: one Completion per input frame (numpy arrays); where the network ran once on the batch, each
            frame's ``timings`` count a B-th of that call in "network" and "total", and "network_batch" is the
            whole call (seconds).
        depth: the completed depths stacked: (B, H, W) float32 numpy for numpy input, a (B, 1, H, W) tensor
            on the input's device for torch input: float32, or float64 for a float64 color tensor (never half
            precision, which would round the depth to millimetres).
    """

    frames: tuple
    depth: object

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, i):
        return self.frames[i]

    def __iter__(self):
        return iter(self.frames)


def _frame_result(item):
    """A stream worker's Completion from (frame index, future); its InputError names the frame (a sensor dropout
    in a long stream)."""
    index, future = item
    try:
        return future.result()
    except InputError as exc:
        raise InputError(f"frame {index} of the stream: {exc}") from None


def _whole(value, name: str, *, or_none: bool = False) -> int:
    """InputError unless ``value`` is a whole number >= 1 (the message adds "or None" where that is allowed)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError(f"{name} must be a whole number >= 1{' (or None)' if or_none else ''}, got {value!r}")
    return int(value)


def _pairs(frames) -> Iterator:
    """The (color, depth) pairs of a stream, each checked to be a pair (InputError naming the frame)."""
    for i, frame in enumerate(frames):
        if isinstance(frame, (str, bytes)) or not hasattr(frame, "__len__") or len(frame) != 2:
            raise InputError(f"frame {i} of the stream is not a (color, depth) pair (got "
                             f"{type(frame).__name__}{'' if not hasattr(frame, '__len__') else f' of {len(frame)}'})")
        yield frame


def _check_frame_list(x, what: str) -> None:
    """A list / tuple of frames must share one shape: InputError naming the first that differs (numpy's own
    error on stacking them names none)."""
    if not isinstance(x, (list, tuple)) or len(x) < 2 or not all(hasattr(f, "shape") for f in x):
        return
    first = tuple(x[0].shape)
    for i, f in enumerate(x[1:], 1):
        if tuple(f.shape) != first:
            raise InputError(f"{what}: frame {i} of the batch has shape {tuple(f.shape)}, frame 0 {first}: a batch's "
                             "frames must share one size (complete them one by one, or a Completer per size)")


class _Precomputed:
    """Stands in for a Predictor whose outputs for one frame are already known (batched inference)."""

    def __init__(self, predictor, outputs: dict):
        self.config = predictor.config
        self._outputs = outputs
        self._predictor = predictor

    def predict(self, color, depth=None, **kw) -> dict:
        return self._outputs

    def describe(self) -> dict:  # (a duck-typed predictor without describe(): its class name, as core records it)
        describe = getattr(self._predictor, "describe", None)
        return describe() if callable(describe) else {"arch": type(self._predictor).__name__}


_STREAM: dict = {}
_FIRST_FRAME_LOCK = threading.Lock()


def _stream_worker_init(intrinsics, net, threads, options) -> None:
    """A :meth:`Completer.stream` worker process: rebuild the network from its config and weights, once."""
    from .engines import die_with_parent

    die_with_parent()  # (a caller killed with SIGKILL must not leave it waiting for ever)
    predictor = None
    if net is not None and net[0] == "onnx":
        from .model.ort import OrtPredictor

        predictor = OrtPredictor(net[1], checkpoint=net[2])
    elif net is not None:
        from .model import Predictor, build_model

        config, state, precision, meta, checkpoint = net
        model = build_model(config)
        model.load_state_dict(state)
        predictor = Predictor(model, config, device="cpu", precision=precision, meta=meta)
        predictor.checkpoint = checkpoint  # the Completion's network record says what the main process's does
    _STREAM.update(intrinsics=intrinsics, predictor=predictor, threads=threads, options=options)


def _stream_worker_frame(color, depth):
    with thread_limits(_STREAM["threads"]):
        return core.complete_frame(color, depth, _STREAM["intrinsics"], predictor=_STREAM["predictor"],
                                   **_STREAM["options"])


def frame_options(options: dict, *, depth_scale=None, who: str = "Completer") -> dict:
    """The per-frame options of a :class:`Completer` (or of ``depthfill.ray.complete_dataset``), checked before
    any frame: ``depth_trunc`` (Open3D's name) becomes ``max_range``, an unknown name is a TypeError, the values
    and ``depth_scale`` (units per metre, or None) are checked by :func:`depthfill.core.check_options`
    (InputError). Returns the options as the core takes them."""
    options = dict(options)
    if "depth_trunc" in options:  # Open3D's name for max_range
        trunc = options.pop("depth_trunc")
        if options.get("max_range") is not None and trunc is not None and options["max_range"] != trunc:
            raise InputError(f"depth_trunc ({trunc}) is max_range ({options['max_range']}) under Open3D's name: "
                             "give one")
        if trunc is not None:
            options["max_range"] = trunc
    unknown = sorted(set(options) - set(OPTION_NAMES))
    if unknown:
        raise TypeError(f"{who} got unknown option(s) {unknown}; the options are {', '.join(OPTION_NAMES)}")
    if depth_scale is not None:
        check_number(depth_scale, "depth_scale (units per metre)", low=0, low_open=True)
    return core.check_options(options)


class Completer:
    """Complete frame after frame with one camera, one network and one set of options.

    Args:
        intrinsics: the frames' camera: Intrinsics, (fx, fy, cx, cy), a 3x3 K (numpy or torch), an
            ``open3d.camera.PinholeCameraIntrinsic``, pixels, or a camera preset's name ("kinect-v1", "tum", ...:
            ``depthfill.io.CAMERA_PRESETS``). Intrinsics stated for another resolution of the
            same aspect ratio are rescaled to the frames' (:func:`depthfill.geometry.fit_intrinsics`, the rule
            of the ``complete`` command too); another aspect ratio is an InputError.
        size: (width, height) of the frames; None = the first frame's. Frames of another size are an InputError.
        model: network checkpoint path or a bundled network's name ("compact", "fast": docs/model.md); None = the
            bundled default ("ours") or the bundled FCN ("fcn").
        predictor: an already loaded depthfill.model.Predictor (overrides model and device).
        device: "auto" (CUDA when torch sees a GPU, else CPU), "cpu" or "cuda[:N]"; an InputError at
            construction when CUDA is asked for and torch sees none.
        runtime: what runs the network: "auto" (ONNX Runtime on a CPU without bf16 when onnxruntime is
            installed and the checkpoint has its exported .onnx, else torch: depthfill.model.ort.choose_runtime),
            "torch" or "onnx". Scene adaptation (``adapt``, :meth:`adapt_to_sequence`) trains, so it runs on torch.
        threads: torch intra-op threads; None = measured per call (depthfill._threads.measured_threads): on
            machines with up to 4 cores every core when the machine was idle over the last >= 0.25 s, else 1,
            so a busy machine slows gracefully; $DEPTHFILL_THREADS overrides. BLAS runs on one.
        depth_scale: units per metre of integer depth arrays (Open3D's meaning: 1000 for uint16 millimetres);
            None = depth must be float metres.
        solve_workers: threads solving a batch's frames (None = min(batch, cores)).
        **options: the per-frame keyword options of :func:`depthfill.complete` (method, output_size, max_range
            or its Open3D name depth_trunc, adapt, ...: ``OPTION_NAMES``), fixed for every frame and checked here.

    Notes:
        The network is loaded on the first frame that needs it (or at construction with ``warm_up()``); the
        solver's sparsity pattern is cached per image size (and, for the direct backends, the symbolic
        analysis of the whole system; the default Schur path orders each frame's holes anew, as they differ),
        so every frame after the first reuses it. The solve starts from the raw depth, not from the previous
        frame (measured no better: docs/solver.md). One Completer may be called from several threads (the
        results equal sequential calls); ``adapt`` is fixed per Completer, so a mix of adapted and plain frames
        takes two.
    """

    def __init__(self, intrinsics, size: tuple[int, int] | None = None, *, model=None, predictor=None,
                 device: str = "auto", runtime: str = "auto", threads: int | None = None,
                 depth_scale: float | None = None, solve_workers: int | None = None, **options):
        options = frame_options(options, depth_scale=depth_scale, who="Completer")  # an InputError now
        from .io.intrinsics import CAMERA_PRESETS

        self.intrinsics = to_intrinsics(intrinsics, presets=CAMERA_PRESETS)
        self.size = None if size is None else check_pixel_pair(size, "size (width, height)")
        if self.size is not None:
            self.intrinsics = fit_intrinsics(self.intrinsics, *self.size, what="size=")
        self.threads = None if threads is None else resolve_threads(threads)  # None: measured per call
        self.depth_scale = depth_scale
        if solve_workers is not None:
            _whole(solve_workers, "solve_workers", or_none=True)
        self.solve_workers = solve_workers
        self.sequence_disagreement: float | None = None  # set by adapt_to_sequence
        self.adapted_to_sequence = False
        # adapt_to_sequence: (the predictor before it, its torch form, whether it set the border band)
        self._unadapted: tuple | None = None
        self.options = options
        self.model = model
        if predictor is not None and not callable(getattr(predictor, "predict", None)):
            named = isinstance(predictor, str) or hasattr(predictor, "__fspath__")
            raise InputError("predictor must be a loaded network (depthfill.pipeline.load_predictor(...)), got "
                             f"{type(predictor).__name__}" + (f": to name a network give model={predictor!r}"
                                                               if named else ""))
        self._predictor = predictor
        self._load_lock = threading.Lock()
        self._device = device
        from .model.ort import RUNTIMES

        if runtime not in RUNTIMES:
            raise InputError(f"runtime must be one of {', '.join(RUNTIMES)}, got {runtime!r}")
        self.runtime = runtime
        if predictor is None and not (isinstance(device, str) and device in ("auto", "cpu")):
            from .model.device import resolve_device

            self._device = str(resolve_device(device))  # fail now, not at the first frame

    @property
    def method(self) -> str:
        return self.options.get("method", core.Method.OURS)

    @property
    def predictor(self):
        """The network (loaded on first use; None for methods without one)."""
        if self._predictor is None and self.method in tuple(core.Method):
            with self._load_lock:  # the first calls of several threads load it once
                if self._predictor is None:
                    path = self.model
                    if self.method == core.Method.FCN and path is None:
                        path = core.FCN_CHECKPOINT
                    runtime = core.network_runtime(self.runtime, method=self.method,
                                                   adapt=self.options.get("adapt"))
                    with thread_limits(self.threads):
                        self._predictor = core.load_predictor(path, device=self._device, runtime=runtime)
        return self._predictor

    def _torch_predictor(self):
        """The network on torch (what scene adaptation trains): the loaded one, or a torch copy of the same
        checkpoint where ONNX Runtime runs it."""
        predictor = self.predictor
        if predictor is not None and not hasattr(predictor, "model"):
            with thread_limits(self.threads):
                predictor = core.load_predictor(self.model, device=self._device, runtime="torch")
        return predictor

    @property
    def device(self) -> str:
        """Where the network runs ("cpu", "cuda", ...)."""
        p = self.predictor
        return str(p.device) if p is not None and hasattr(p, "device") else "cpu"

    def warm_up(self) -> "Completer":
        """Load the network and run it once at the frame size (so the first real frame is not slower)."""
        K = self.intrinsics
        size = self.size or ((K.width, K.height) if K.width and K.height else None)
        if size is None:
            raise InputError("warm_up needs the frame size: give size= or intrinsics with a stated size")
        W, H = size
        color = np.full((H, W, 3), 128, np.uint8)
        depth = np.zeros((H, W), np.float32)
        depth[::8, ::8] = 2.0
        if self.depth_scale is not None:
            depth = np.rint(depth * self.depth_scale).astype(np.uint16)
        fixed = self.size, self.intrinsics
        self(color, depth)
        if fixed[0] is None:  # a size the user never gave stays open: the first real frame fixes it
            self.size, self.intrinsics = fixed
        return self

    def adapt_to_sequence(self, frames: Iterable, *, steps: int = core.SEQUENCE_ADAPT_STEPS,
                          max_frames: int = core.SEQUENCE_ADAPT_MAX_FRAMES, seed: int = 0,
                          threshold: float | None = None, progress: bool = False) -> "Completer":
        """Fit the network to a whole sequence of this camera's frames (raw depth only) before completing them.

        :func:`depthfill.model.adapt.adapt_to_sequence`: ``steps`` Adam steps of 4 frames drawn from the
        sequence, against the normals and jumps of their raw depth; every later frame is completed by the
        adapted network (the network given or loaded is not modified). In rooms the network never saw this
        matches adapting every frame on its own (``adapt=True``) at a fraction of the cost (docs/model.md);
        the border band of the solve becomes the adapted one (0.03) unless ``border_band`` was given.

        A network that already knows the room is left as it is: when its normals are on median (over the frames
        used) at most ``threshold`` degrees from the raw depth's, adapting would cost (docs/model.md), so nothing
        is fitted. ``sequence_disagreement`` (degrees) and ``adapted_to_sequence`` (bool) say what was found.

        Args:
            frames: ``(color, depth)`` pairs as :meth:`__call__` takes them (one size): a sequence (only the
                frames used are read from it) or any iterable (read through once, holding at most 2 x
                ``max_frames`` frames). Frames without an observed depth pixel give no targets and are left out.
            steps: Adam steps (3-5 min for the default on one core of this project's machine).
            max_frames: at most this many frames, evenly spaced over the sequence, are used. They are held in
                memory: ~4 MB per 640x480 frame (the frame, and its network input and targets at 320x240), so
                ~1 GB at the default 200.
            seed: the frame sampling's seed.
            threshold: degrees; None = the ``adapt_threshold`` option (default
                depthfill.pipeline.ADAPT_THRESHOLD_DEG = 27); 0 = adapt always.
            progress: show a progress bar over the steps.

        Returns:
            self, so that ``Completer(K).adapt_to_sequence(frames)(color, depth)`` reads in one line. Calls from
            other threads while it runs are completed with the network as it was before; the adapted one takes
            over when this returns.
        """
        if self.method != core.Method.OURS:
            raise InputError(f"sequence adaptation fits the normal network of method 'ours', not {self.method!r}")
        _whole(steps, "steps")
        _whole(max_frames, "max_frames")
        if threshold is not None and not threshold >= 0:
            raise InputError(f"threshold must be >= 0 degrees (0 = adapt always), got {threshold}")
        from .model.adapt import adapt_to_sequence, raw_normal_disagreement
        from .model.encoding import predict_frame

        if threshold is None:
            threshold = self.options.get("adapt_threshold", core.ADAPT_THRESHOLD_DEG)

        if isinstance(frames, Sequence):  # a list (of arrays or of lazy loaders' items): read only the frames used
            n = len(frames)
            frames = [frames[int(i)] for i in evenly_spaced(n, max_frames)]
        max_range = self.options.get("max_range")
        with thread_limits(self.threads):
            pairs: list = []
            stride = 1  # an iterable of unknown length: keep every stride-th frame, at most 2 x max_frames of them
            for i, (color, depth) in enumerate(frames):
                if i % stride:
                    continue
                if len(pairs) >= 2 * max_frames:
                    pairs, stride = pairs[::2], 2 * stride
                    if i % stride:
                        continue
                color, depth, _ = self._inputs(color, depth)
                if color.ndim != 3 or depth.ndim != 2:
                    raise InputError(f"sequence adaptation takes single frames (H, W, 3) and (H, W), got "
                                     f"{color.shape} and {depth.shape}")
                self._check_size(color, depth)
                seen = depth > 0 if max_range is None else (depth > 0) & (depth <= max_range)
                if not np.any(seen):  # nothing observed: no targets (a dropped frame of the sensor)
                    continue
                raw, K, _, _ = core._frame_inputs(color, depth, self.intrinsics, output_size=None,
                                                  max_range=max_range, anchor_depth=None, bound_margin=None)
                pairs.append((color, raw, K))
            if not pairs:
                raise InputError("adapt_to_sequence needs at least one frame with observed depth")
            pairs = [pairs[int(i)] for i in evenly_spaced(len(pairs), max_frames)]
            if self._unadapted is not None:  # a fit to an earlier sequence: every call starts from the network
                before, predictor, band_set = self._unadapted   # given or loaded, not from that fit
                self._predictor, self._unadapted, self.adapted_to_sequence = before, None, False
                if band_set:
                    self.options.pop("border_band", None)
            else:
                predictor = self._torch_predictor()
                before = self._predictor  # the loaded network (ONNX Runtime's where it runs it)
            angles = [raw_normal_disagreement(predict_frame(predictor, c, d, k)["normals"], d, k) for c, d, k in pairs]
            self.sequence_disagreement = float(np.nanmedian(angles)) if np.any(np.isfinite(angles)) else float("nan")
            if threshold > 0 and not self.sequence_disagreement > threshold:
                return self  # the network already agrees with this sequence's depth: it knows the room
            bar = None
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=steps, unit="step", desc="adapting to the sequence")
            try:
                adapted, _ = adapt_to_sequence(predictor, pairs, steps=steps,
                                               boundary_weight=core.ADAPT_BOUNDARY_WEIGHT, seed=seed,
                                               progress=None if bar is None else (lambda i, loss: bar.update(1)))
            finally:
                if bar is not None:
                    bar.close()
        band_set = "border_band" not in self.options
        self.options.setdefault("border_band", core.BORDER_BAND_ADAPTED)
        self._unadapted = (before, predictor, band_set)
        self._predictor = adapted
        self.adapted_to_sequence = True
        return self

    def _check_size(self, color: np.ndarray, depth: np.ndarray) -> None:
        """Check a frame's (or a batch's: leading axis) color and depth against each other and this Completer's
        size; the first frame whose color and depth agree fixes the size when none was given."""
        H, W = depth.shape[-2:]
        if H < 2 or W < 2:  # (before anything runs: the solve needs a 2x2 grid)
            raise InputError(f"raw_depth must be at least 2x2 pixels, got {W}x{H}")
        if color.ndim == depth.ndim + 1 and color.shape[-3] == 3 and color.shape[-1] != 3:
            raise core.channel_first_error(color.shape)
        if color.ndim == depth.ndim + 1 and color.shape[-3:-1] != (H, W):
            raise InputError(f"color is {color.shape[-2]}x{color.shape[-3]} but depth is {W}x{H}: they must be "
                             "registered at the same size (read_frame(resize=True), the CLI's --resize, resamples "
                             "the color)")
        if self.size is None:
            with _FIRST_FRAME_LOCK:  # two threads' first frames: one fixes the size, the other is checked
                if self.size is None:
                    K = fit_intrinsics(self.intrinsics, W, H, what="the frame")
                    K.check_principal_point(W, H)  # a frame refused for its camera must not fix the size
                    self.intrinsics, self.size = K, (W, H)
        if self.size != (W, H):
            raise InputError(f"frame is {W}x{H} but this Completer is for {self.size[0]}x{self.size[1]} frames "
                             "(make one Completer per image size; its size is (width, height))")

    def _inputs(self, color, depth):
        """(color uint8 (..., H, W, 3), depth float metres (..., H, W), was_tensor)."""
        if is_rgbd_image(color):
            if depth is not None:
                raise InputError("give either an RGBDImage or color and depth, not both")
            color, depth = split_rgbd(color)
            scale = self.depth_scale if np.issubdtype(depth.dtype, np.integer) else None
            return color, depth_to_metres(depth, scale), False
        if depth is None:
            raise InputError("raw_depth is required (or pass an open3d.geometry.RGBDImage)")
        tensor = is_tensor(color)
        if tensor:
            color = color_from_tensor(color)
        return np.asarray(color), depth_to_metres(depth, self.depth_scale), tensor

    def __call__(self, color, depth=None, *, cues: Cues | None = None):
        """Complete one frame: ``color`` (H, W, 3) uint8 RGB, ``depth`` (H, W) metres (or integer units with
        depth_scale), 0 = missing; or an RGBDImage. A batch (4-D color, or any torch tensor) goes to
        :meth:`complete_batch`. ``cues``: this frame's normals and boundary probabilities, used in place of
        the network's (then no network is loaded). Returns a Completion."""
        _check_frame_list(color, "color")
        _check_frame_list(depth, "depth")
        if is_tensor(color) or np.ndim(color) == 4:
            if cues is not None:
                raise InputError("cues are one frame's: complete the frames of a batch one by one")
            return self.complete_batch(color, depth)
        with thread_limits(self.threads):
            color, depth, _ = self._inputs(color, depth)
            if depth.ndim == 2:
                self._check_size(color, depth)
            predictor = self.predictor if cues is None else self._predictor
            return core.complete_frame(color, depth, self.intrinsics, predictor=predictor, cues=cues,
                                      **self.options)

    def stream(self, frames: Iterable, *, workers: int = 1) -> Iterator:
        """Complete a sequence in order: one Completion per ``(color, depth)`` pair of ``frames`` (any iterable,
        e.g. a camera's generator, read lazily: at most 2 x ``workers`` frames ahead).

        ``workers`` > 1 completes frames in that many processes, each with its own copy of the network (started
        once, with the spawn method: a few seconds), so on a machine with that many free cores a sequence runs
        up to ``workers`` times faster; the results equal ``completer(color, depth)`` frame by frame (bit for bit
        at the same thread count; an fp32 network, as on CPUs without bf16, rounds ~1e-7 m differently with
        another, and ``threads=None`` measures it per call). One worker
        (the default) completes the frames here, one after the other. A network on a GPU always runs here.
        Spawned workers import the calling script again, so a script that streams with ``workers`` > 1 must
        do it under ``if __name__ == "__main__":`` (Python's rule for the spawn method; without it the pool
        breaks, and the InputError says so). With workers each frame is copied when it is read (a driver may
        refill its buffers), a result is yielded as soon as it and those before it are done, and a loop that
        leaves the stream early does not wait for the frames queued behind; a producer that waits for each
        result before it captures the next frame (a closed loop) must use ``workers=1``: the workers are fed
        up to 2 x ``workers`` frames ahead.
        """
        _whole(workers, "workers")
        predictor = self.predictor
        on_cpu = predictor is None or str(getattr(predictor, "device", "cpu")) == "cpu"
        if workers == 1 or not on_cpu:
            for i, (color, depth) in enumerate(_pairs(frames)):
                if is_tensor(color) or np.ndim(color) == 4:
                    raise InputError(f"stream takes single frames (H, W, 3) and (H, W), got {np.shape(color)}: "
                                     "use complete_batch for batches")
                try:
                    result = self(color, depth)
                except InputError as exc:  # (which frame of a long stream)
                    raise InputError(f"frame {i} of the stream: {exc}") from None
                yield result
            return
        import multiprocessing as mp
        from collections import deque
        from concurrent.futures import ProcessPoolExecutor

        net: tuple | None
        if predictor is None:
            net = None
        elif hasattr(predictor, "model"):
            net = (predictor.config, predictor.model.state_dict(), predictor.precision, predictor.meta,
                   predictor.checkpoint)
        elif hasattr(predictor, "path"):  # ONNX Runtime: each worker opens the same graph
            net = ("onnx", str(predictor.path), predictor.checkpoint)
        else:
            raise InputError(f"stream(workers={workers}) sends the network to its worker processes, which needs a "
                             f"depthfill Predictor (torch or ONNX), not {type(predictor).__name__}: workers=1 "
                             "completes the frames here with any predictor")
        from concurrent.futures.process import BrokenProcessPool

        init = (self.intrinsics, net, self.threads, self.options)
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                   initializer=_stream_worker_init, initargs=init)
        pending: deque = deque()
        n_read = 0
        try:
            for color, depth in _pairs(frames):
                color, depth, _ = self._inputs(color, depth)
                if color.ndim != 3 or depth.ndim != 2:
                    raise InputError(f"stream takes single frames (H, W, 3) and (H, W), got {color.shape} and "
                                     f"{depth.shape}: use complete_batch for batches")
                self._check_size(color, depth)
                # copies: the pool pickles a frame later, in its own thread, and a camera driver refills its
                # buffers for the next frame meanwhile (the results were other frames')
                pending.append((n_read, pool.submit(_stream_worker_frame, np.array(color), np.array(depth))))
                n_read += 1
                while pending and (len(pending) >= 2 * workers or pending[0][1].done()):
                    yield _frame_result(pending.popleft())  # in order, each as soon as it and those before are done
            while pending:
                yield _frame_result(pending.popleft())
        except BrokenProcessPool:
            raise InputError(f"stream(workers={workers}): its worker processes died (spawned workers import the "
                             "calling script again: a script must stream under `if __name__ == \"__main__\":`; "
                             "or the machine ran out of memory); workers=1 completes the frames here") from None
        finally:  # (a consumer that stops early must not wait for the frames queued behind)
            pool.shutdown(wait=not pending, cancel_futures=True)

    def complete_batch(self, colors, depths) -> BatchCompletion:
        """Complete a batch: the network runs once on the whole batch, the solves run in a thread pool.

        Args:
            colors: (B, H, W, 3) uint8 RGB, or a torch tensor (B, 3, H, W) float in [0, 1] (kornia's
                convention; (3, H, W) is a batch of one).
            depths: (B, H, W) metres (or integer units with depth_scale), or a tensor (B, 1, H, W) / (B, H, W).

        Returns:
            BatchCompletion: ``frames`` (one Completion each) and the stacked ``depth`` of the input's kind.
        """
        _check_frame_list(colors, "colors")
        _check_frame_list(depths, "depths")
        ref = colors if is_tensor(colors) else None
        with thread_limits(self.threads):
            try:
                c, d, _ = self._inputs(colors, depths)
            except ValueError as exc:  # numpy on a list of frames of different sizes
                if isinstance(exc, InputError):
                    raise
                raise InputError(f"a batch's frames must share one size (a Completer per size): {exc}") from None
            if c.ndim == 3:
                c = c[None]
            if d.ndim == 2:
                d = d[None]
            if c.ndim != 4 or c.shape[-1] != 3 or d.ndim != 3 or c.shape[0] != d.shape[0]:
                raise InputError(f"a batch needs colors (B, H, W, 3) and depths (B, H, W) of one B, got "
                                 f"{c.shape} and {d.shape}")
            if c.shape[0] == 0:
                raise InputError("an empty batch (B = 0): nothing to complete")
            self._check_size(c, d)
            B = c.shape[0]
            predictor = self.predictor
            outputs = None
            if predictor is not None and self.method == core.Method.OURS and not self.options.get("adapt") \
                    and hasattr(predictor, "predict_batch") \
                    and not getattr(getattr(predictor, "config", None), "uses_depth", False):
                # (networks that read the depth see it as the per-frame core prepares it: no batched call)
                t = time.perf_counter()
                outputs = predictor.predict_batch(c, d)
                batch_network_s = time.perf_counter() - t

            def one(i):
                p = predictor if outputs is None else _Precomputed(predictor, outputs[i])
                try:
                    r = core.complete_frame(c[i], d[i], self.intrinsics, predictor=p, **self.options)
                except InputError as exc:
                    raise InputError(f"frame {i} of the batch: {exc}") from None
                if outputs is None:
                    return r
                # the batched network call, a B-th of it per frame (the frame's own "network" is only its decode)
                share = batch_network_s / B
                timings = dict(r.timings, network=r.timings.get("network", 0.0) + share, network_batch=batch_network_s)
                timings["total"] = timings.get("total", 0.0) + share
                return dataclasses.replace(r, timings=timings)

            workers = self.solve_workers or min(B, available_cores())
            if workers <= 1 or B == 1 or outputs is None:
                frames = [one(i) for i in range(B)]
            else:
                with ThreadPoolExecutor(max_workers=workers) as pool:
                    frames = list(pool.map(one, range(B)))
        stacked = np.stack([f.depth for f in frames])
        depth: object = stacked
        if ref is not None:
            import torch

            dtype = torch.float64 if ref.dtype == torch.float64 else torch.float32  # never half: mm would round
            depth = torch.from_numpy(stacked)[:, None].to(device=ref.device, dtype=dtype)
        return BatchCompletion(frames=tuple(frames), depth=depth)
