"""The network on ONNX Runtime: the same predictions as :class:`depthfill.model.Predictor`, without torch.

Why: on a CPU without bf16 (AVX2 only) the network runs in fp32, where ONNX Runtime's kernels are faster than
torch's (measured: docs/model.md, "Inference time"), and a process that only predicts does not pay torch's
import (1.7-2.9 s of a single-frame ``depthfill complete``). Training and scene adaptation stay on torch.

Each bundled checkpoint ``X.pt`` ships with ``X.onnx`` (:func:`export_onnx`: the eval-mode network traced by
torch.onnx, its weights stored as the checkpoint's fp16 values and cast to float32 when the session loads them,
the ModelConfig and the checkpoint's sha256 in the model's metadata). :func:`onnx_sibling` returns the .onnx of
a checkpoint only while that sha256 matches, so a retrained checkpoint never runs with a stale graph.

This module imports neither torch nor onnx at the top: :class:`OrtPredictor` needs onnxruntime alone,
:func:`export_onnx` needs torch and the ``onnx`` package (a development dependency).
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from .config import ModelConfig
from .encoding import check_color, check_color_batch, decode_outputs, encode_input, native_size, resize_color

#: The metadata keys of an exported graph.
META_CONFIG = "depthfill_config"
META_SHA256 = "depthfill_checkpoint_sha256"
#: Output names of the graph, in the order the network's dict has them.
OUTPUTS = ("normals", "boundaries", "depth", "derivatives")


_SHA256_CACHE: dict = {}


def file_sha256(path) -> str:
    """The file's sha256 (hex), remembered per (path, size, modification time): a process that checks a
    checkpoint against its graph more than once reads it once."""
    st = os.stat(path)
    key = (os.path.realpath(path), st.st_size, st.st_mtime_ns)
    digest = _SHA256_CACHE.get(key)
    if digest is None:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        digest = _SHA256_CACHE[key] = h.hexdigest()
    return digest


def have_onnxruntime() -> bool:
    try:
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return True


def export_onnx(checkpoint, out=None, *, opset: int = 17) -> Path:
    """Write the ONNX graph of a checkpoint (default: beside it, ``X.onnx`` for ``X.pt``). Returns its path.

    Args:
        checkpoint: a depthfill model checkpoint (.pt) whose network reads color only (the graph's one input,
            ``x``: (B, 3, h, w) float32, the encoded color of :func:`depthfill.model.encoding.encode_input`,
            h and w multiples of 16).
        out: the .onnx path.
        opset: the ONNX opset.

    The graph's outputs are the network's heads by name ((B, C, h, w) float32: normals L2-normalised,
    boundary logits); its floating-point weights are stored in fp16 when that is exact (they come from an fp16
    checkpoint) with a Cast to float32 that ONNX Runtime folds when the session loads, so the file is the
    checkpoint's size.
    """
    try:
        import onnx
        from onnx import helper, numpy_helper
    except ImportError:
        from ..errors import MissingDependency

        raise MissingDependency("export_onnx needs the onnx package: pip install 'depthfill[onnx]'") from None
    import torch

    from .checkpoint import load_model

    checkpoint = Path(checkpoint)
    out = checkpoint.with_suffix(".onnx") if out is None else Path(out)
    from ..io.atomic import check_output_path

    check_output_path(out, suffixes=(".onnx",), what="the ONNX graph")  # missing folders are created
    out.parent.mkdir(parents=True, exist_ok=True)
    model, config, _meta = load_model(checkpoint, device="cpu")
    if config.inputs != "color":
        raise InputError(f"only color-only networks are exported to ONNX; {checkpoint} reads {config.inputs!r}")
    model = model.float().eval()
    heads = [h for h in OUTPUTS if h in config.outputs]

    class Heads(torch.nn.Module):
        def __init__(self, net):
            super().__init__()
            self.net = net

        def forward(self, x):
            y = self.net(x)
            return tuple(y[h] for h in heads)

    h, w = native_size(config.native_width * 3 // 4, config.native_width, config)
    x = torch.zeros(1, 3, h, w)
    tmp = out.with_suffix(".tmp.onnx")
    try:
        with warnings.catch_warnings():  # the tracer's notes on the network's shape checks (constant at export)
            warnings.simplefilter("ignore")
            torch.onnx.export(Heads(model), (x,), str(tmp), input_names=["x"], output_names=heads,
                              dynamic_axes={"x": {0: "batch", 2: "height", 3: "width"},
                                            **{k: {0: "batch", 2: "height", 3: "width"} for k in heads}},
                              opset_version=opset, dynamo=False,
                              do_constant_folding=False)  # no BatchNorm folding: the weights stay the fp16 values
        graph_model = onnx.load(str(tmp))
    finally:
        tmp.unlink(missing_ok=True)
    graph = graph_model.graph
    kept, casts = [], []
    for init in graph.initializer:
        arr = numpy_helper.to_array(init)
        if arr.dtype == np.float32 and arr.size > 1 and np.array_equal(arr.astype(np.float16).astype(np.float32), arr):
            half = numpy_helper.from_array(arr.astype(np.float16), name=init.name + "__fp16")
            kept.append(half)
            casts.append(helper.make_node("Cast", [half.name], [init.name], to=onnx.TensorProto.FLOAT))
        else:
            kept.append(init)
    del graph.initializer[:]
    graph.initializer.extend(kept)
    nodes = list(graph.node)
    del graph.node[:]
    graph.node.extend(casts + nodes)
    for key, value in ((META_CONFIG, json.dumps(config.to_dict(), sort_keys=True)),
                       (META_SHA256, file_sha256(checkpoint))):
        entry = graph_model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.checker.check_model(graph_model)
    from ..io.atomic import temporary_output

    with temporary_output(out) as t:
        onnx.save(graph_model, str(t))
    return out


def onnx_sibling(checkpoint) -> Path | None:
    """The .onnx beside ``checkpoint`` if it exists, ONNX Runtime reads it and it was exported from this very
    file (sha256), else None (so ``runtime="auto"`` falls back to torch)."""
    path = Path(checkpoint).with_suffix(".onnx")
    if not path.is_file():
        return None
    try:
        meta = _read_metadata(path)
    except Exception:  # onnxruntime raises its own types for a truncated or foreign file
        return None
    return path if meta.get(META_SHA256) == file_sha256(checkpoint) else None


def _read_metadata(path) -> dict:
    """The graph's custom metadata (read once per file version)."""
    st = os.stat(path)
    return dict(_metadata(str(path), st.st_mtime_ns, st.st_size))


@functools.lru_cache(maxsize=16)
def _metadata(path: str, mtime_ns: int, size: int) -> tuple:
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_DISABLE_ALL
    sess = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
    return tuple(sorted(sess.get_modelmeta().custom_metadata_map.items()))


class OrtPredictor:
    """:class:`depthfill.model.Predictor`'s predictions (fp32, CPU) from an exported graph, on ONNX Runtime.

    Args:
        path: the .onnx file (:func:`export_onnx`).
        checkpoint: the checkpoint it was exported from (for :meth:`describe`); None = unknown.
        threads: intra-op threads; None = the count of the enclosing :func:`depthfill._threads.thread_limits`
            (what ``complete(threads=...)`` chose for the call), else depthfill's default. One session is kept
            per thread count.

    ``predict`` / ``predict_batch`` take and return what :class:`~depthfill.model.Predictor`'s do; the outputs
    match its fp32 predictions to ~3e-5 (tests/model/test_ort.py).
    """

    device = "cpu"
    precision = "fp32"
    bf16 = False

    def __init__(self, path, *, checkpoint=None, threads: int | None = None) -> None:
        self.path = Path(path)
        self.checkpoint = None if checkpoint is None else str(checkpoint)
        self.threads = threads
        if not self.path.is_file():
            raise InputError(f"ONNX graph {self.path} does not exist")
        try:
            meta = _read_metadata(self.path)
        except Exception as exc:  # onnxruntime's own exception types
            raise InputError(f"{self.path} cannot be read by ONNX Runtime: {exc}") from None
        if META_CONFIG not in meta:
            raise InputError(f"{self.path} is not a depthfill ONNX graph (no {META_CONFIG} metadata)")
        if self.checkpoint is not None and Path(self.checkpoint).is_file() and meta.get(META_SHA256) \
                and meta[META_SHA256] != file_sha256(self.checkpoint):  # records would name the wrong network
            raise InputError(f"{self.path} was not exported from {self.checkpoint} (its sha256 differs): give the "
                             "checkpoint it was exported from, or none")
        self.config = ModelConfig.from_dict(json.loads(meta[META_CONFIG]))
        self.meta: dict = {}
        self._sessions: dict[int, object] = {}

    def _session(self):
        from .._threads import current_threads

        n = int(self.threads or current_threads())
        sess = self._sessions.get(n)
        if sess is None:
            import onnxruntime as ort

            opts = ort.SessionOptions()
            opts.intra_op_num_threads = n
            opts.inter_op_num_threads = 1
            opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
            opts.add_session_config_entry("session.intra_op.allow_spinning", "0")  # a busy machine: no spinning
            sess = ort.InferenceSession(str(self.path), opts, providers=["CPUExecutionProvider"])
            self._sessions[n] = sess
        return sess

    def describe(self) -> dict:
        """As :meth:`depthfill.model.Predictor.describe`, with "engine": "onnxruntime"."""
        name = Path(self.checkpoint).name if self.checkpoint else self.path.name
        return {"arch": self.config.arch, "checkpoint": name, "device": "cpu", "precision": "fp32",
                "sequence_adapt_steps": 0, "engine": "onnxruntime"}

    def forward(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Raw outputs {head: (B, C, h, w) float32} for an encoded (B, 3, h, w) batch (h, w multiples of 16)."""
        sess = self._session()
        names = [o.name for o in sess.get_outputs()]
        ys = sess.run(names, {"x": np.ascontiguousarray(x, dtype=np.float32)})
        return dict(zip(names, ys))

    def predict(self, color, depth=None, *, intrinsics=None) -> dict[str, np.ndarray]:
        """Normals and boundary probabilities of one (H, W, 3) uint8 RGB frame (``depth`` and ``intrinsics``
        are accepted and unused: the graph reads color only); as :meth:`depthfill.model.Predictor.predict`."""
        color = check_color(color)
        H, W = color.shape[:2]
        h, w = native_size(H, W, self.config)
        x = encode_input(resize_color(color, (h, w)), None, inputs="color")[None]
        out = self.forward(x)
        return decode_outputs({k: v[0] for k, v in out.items()}, (h, w), (H, W))

    def predict_batch(self, colors, depths=None, *, intrinsics=None) -> list[dict[str, np.ndarray]]:
        """:meth:`predict` for (B, H, W, 3) uint8 frames in one call."""
        colors = check_color_batch(colors)
        B, H, W = colors.shape[:3]
        h, w = native_size(H, W, self.config)
        x = np.stack([encode_input(resize_color(check_color(c), (h, w)), None, inputs="color") for c in colors])
        out = self.forward(x)
        return [decode_outputs({k: v[i] for k, v in out.items()}, (h, w), (H, W)) for i in range(B)]


def cpu_has_bf16() -> bool:
    """Whether this CPU has the instructions oneDNN's bf16 kernels use (AVX-512 BF16, AMX-BF16 or
    AVX-NE-CONVERT), read from /proc/cpuinfo without importing torch; False where it cannot be read."""
    from .._threads import cpuinfo_field

    flags = set((cpuinfo_field("flags") or "").split())
    return bool(flags & {"avx512_bf16", "amx_bf16", "avx_ne_convert"})


def cuda_possible() -> bool:
    """False when this machine certainly has no NVIDIA GPU (no driver device node), so ``device="auto"`` is
    the CPU without asking torch; True where torch must be asked."""
    return os.path.exists("/dev/nvidiactl") or os.path.exists("/proc/driver/nvidia/version")


RUNTIMES = ("auto", "torch", "onnx")


def choose_runtime(runtime: str = "auto", *, device="auto", checkpoint=None,
                   one_frame: bool = False) -> tuple[str, Path | None]:
    """Which runtime runs a checkpoint's predictions: ("torch", None) or ("onnx", the .onnx path).

    Args:
        runtime: "torch"; "onnx" (ONNX Runtime on the CPU: an InputError naming what is missing where it
            cannot run: onnxruntime not installed, a GPU device asked for, no up-to-date .onnx beside the
            checkpoint); "auto" = "onnx" where all of those hold and the CPU has no bf16 (there torch's bf16
            network is 2-3x faster than any fp32 one), else "torch".
        device: the ``device=`` option ("auto", "cpu", "cuda[:N]" or a torch.device).
        checkpoint: the checkpoint file (None = the bundled default).
        one_frame: the process predicts one frame and exits (the single-frame CLI): "auto" then takes ONNX
            Runtime wherever it can run, bf16 or not, since importing torch (1.2-1.6 s) costs more than its
            bf16 network saves on one frame (tens of milliseconds).
    """
    from .bundled import resolve_checkpoint

    if runtime not in RUNTIMES:
        raise InputError(f"runtime must be one of {', '.join(RUNTIMES)}, got {runtime!r}")
    if runtime == "torch":
        return "torch", None
    text = str(device).strip().lower()
    cpu = text == "cpu" or (text == "auto" and not cuda_possible())
    ckpt = resolve_checkpoint(checkpoint)
    if runtime == "auto":
        if not cpu or (cpu_has_bf16() and not one_frame) or not have_onnxruntime():
            return "torch", None
        path = onnx_sibling(ckpt)
        return ("onnx", path) if path is not None else ("torch", None)
    if not cpu:
        raise InputError(f"runtime 'onnx' runs on the CPU; device {device!r} asks for a GPU (use runtime 'torch')")
    if not have_onnxruntime():
        raise InputError("runtime 'onnx' needs ONNX Runtime: pip install onnxruntime (or depthfill[onnx])")
    path = onnx_sibling(ckpt)
    if path is None:
        from .checkpoint import read_checkpoint  # (torch: only on this error's way)

        inputs = (read_checkpoint(ckpt).get("config") or {}).get("inputs", "color")
        if inputs != "color":
            raise InputError(f"runtime 'onnx' runs color-only networks; {ckpt.name} reads {inputs!r}: use runtime "
                             "'torch'")
        raise InputError(f"runtime 'onnx' needs {ckpt.with_suffix('.onnx')} exported from {ckpt.name} "
                         "(depthfill.model.ort.export_onnx); none is there, or it is unreadable or exported from "
                         "another file")
    return "onnx", path
