"""Run a trained network on one image: resize to the network's size, predict, resize back."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..errors import InputError
from .bundled import BUNDLED_MODELS, DEFAULT_CHECKPOINT, resolve_checkpoint  # noqa: F401  (the API's names)
from .checkpoint import load_model
from .device import bf16_supported, resolve_device  # noqa: F401  (bf16_supported: the API's name)
from .config import ModelConfig
from .encoding import (check_color, check_color_batch, decode_outputs, encode_input,  # noqa: F401
                       native_size, predict_frame, raw_normal_input, resize_color, resize_depth)


def use_bf16(precision: str, device: str | torch.device = "cpu") -> bool:
    """Whether ``precision`` ("auto", "bf16" or "fp32") runs the network in bf16 on ``device``.

    "auto" is bf16 where :func:`bf16_supported`, else fp32. An explicit "bf16" where it is not supported (a CPU
    without AVX-512 BF16, AMX or AVX-NE-CONVERT, where oneDNN's bf16 convolutions refuse to run) is an InputError
    naming the fix, not a RuntimeError from inside the first convolution."""
    if precision not in ("auto", "bf16", "fp32"):
        raise InputError(f"precision must be 'auto', 'bf16' or 'fp32', got {precision!r}")
    if precision == "fp32":
        return False
    supported = bf16_supported(device)
    if precision == "bf16" and not supported:
        kind = torch.device(device).type
        what = ("this CPU lacks the AVX-512 BF16 / AMX / AVX-NE-CONVERT instructions oneDNN needs" if kind == "cpu"
                else f"{kind} does not support it here")
        raise InputError(f"precision 'bf16' is not available: {what}; use precision 'auto' (bf16 where it runs, "
                         "else fp32) or 'fp32'")
    return supported


class Predictor:
    """Normals and boundary probabilities for color (and optionally depth) images.

    Args:
        model: a network from depthfill.model.build_model / load_model.
        config: its ModelConfig.
        device: where to run ("cpu", "cuda", ...); the caller decides.
        precision: "bf16" (autocast; an InputError where the device cannot run it), "fp32", or "auto" = bf16
            where supported on the device, else fp32 (with channels_last memory on the CPU).
    """

    def __init__(self, model: torch.nn.Module, config: ModelConfig, *, device: str | torch.device = "cpu",
                 precision: str = "auto", meta: dict | None = None) -> None:
        self.device = resolve_device(device)  # "auto", "cpu", "cuda[:N]": an InputError where there is no such GPU
        self.bf16 = use_bf16(precision, self.device)
        self.config = config
        self.meta = dict(meta or {})
        self.checkpoint: str | None = None  # the file it was loaded from (Predictor.load)
        self.model = model.to(self.device).eval().to(memory_format=torch.channels_last)
        self._inference: torch.nn.Module | None = None
        self._inference_key: tuple = ()
        self._tensors_of: torch.nn.Module | None = None  # the model whose tensors _tensors lists
        self._tensors: list[torch.Tensor] = []

    @classmethod
    def load(cls, path=None, device: str | torch.device = "cpu", *, precision: str = "auto") -> "Predictor":
        """Load a checkpoint: a path, a bundled network's name (BUNDLED_MODELS: "compact", "fast"), or None for
        the default ("compact")."""
        device = resolve_device(device)  # before torch tries it (a CPU-only build asserts)
        path = resolve_checkpoint(path)
        model, config, meta = load_model(path, device=device)
        pred = cls(model, config, device=device, precision=precision, meta=meta)
        pred.checkpoint = str(path)
        return pred

    def describe(self) -> dict:
        """What ran the network, for records: {"arch", "checkpoint" (its file name, None when built in memory),
        "device", "precision" (bf16 and fp32 give normals within ~2° of each other, so a record says which),
        "sequence_adapt_steps" (0 unless the network was fitted to a sequence), "engine": "torch" (ONNX Runtime's
        predictor says "onnxruntime")}."""
        path = self.checkpoint
        return {"arch": self.config.arch, "checkpoint": None if path is None else Path(path).name,
                "device": str(self.device), "precision": self.precision,
                # meta "adapted_to": fitted by adapt_to_sequence (or saved so by `complete --adapt-sequence`)
                "sequence_adapt_steps": int(self.meta.get("adapt_steps", 0)) if "adapted_to" in self.meta else 0,
                "engine": "torch"}

    @property
    def precision(self) -> str:
        return "bf16" if self.bf16 else "fp32"

    def inference_model(self) -> torch.nn.Module:
        """The network as prediction runs it: :func:`depthfill.model.inference.inference_copy` of ``model``
        (BatchNorm folded, fused convolution + ReLU on the CPU), rebuilt whenever ``model``'s parameters or
        buffers change (e.g. after in-place scene adaptation)."""
        if self._tensors_of is not self.model:
            self._tensors = [*self.model.parameters(), *self.model.buffers()]
            self._tensors_of = self.model
        key = tuple((id(t), t._version) for t in self._tensors)
        if self._inference is None or key != self._inference_key:
            from .inference import inference_copy

            self._inference = inference_copy(self.model, device=self.device, bf16=self.bf16)
            self._inference_key = key
        return self._inference

    @torch.no_grad()
    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """Raw network outputs for a (B, C, h, w) batch already at a valid size (multiples of 16)."""
        x = x.to(self.device).contiguous(memory_format=torch.channels_last)
        model = self.inference_model()
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            return model(x)

    def _encode(self, color, depth, intrinsics, hw: tuple[int, int]) -> np.ndarray:
        """One frame's network input (C, h, w) at the working size ``hw``."""
        cfg = self.config
        c = resize_color(check_color(color), hw) if cfg.uses_color else None
        d = resize_depth(depth, hw) if depth is not None and cfg.uses_depth else None
        rn = None
        if cfg.uses_raw_normals:
            if intrinsics is None:
                raise InputError("this network (inputs 'color+rawnormals') needs the frame's intrinsics")
            rn = raw_normal_input(depth, intrinsics, hw)
        return encode_input(c, d, inputs=cfg.inputs, raw_normals=rn)

    def predict(self, color, depth=None, *, intrinsics=None) -> dict[str, np.ndarray]:
        """Predict for one image.

        Args:
            color: (H, W, 3) uint8 RGB.
            depth: (H, W) float32 metres, 0 = missing; required only for networks with depth input.
            intrinsics: Intrinsics or (fx, fy, cx, cy) of the (H, W) frame, pixels; required only for
                networks that see the raw depth's normals (inputs "color+rawnormals").

        Returns:
            dict with, for the network's heads:
            ``normals``: (H, W, 3) float32 unit normals, OpenCV camera frame (x right, y down, z forward).
            ``boundary_probs``: (H, W, 3) float32 probabilities (none, occlusion, crease), summing to 1.
            ``depth``: (H, W) float32 metres. ``derivatives``: (H, W, 8) float32 D(p) - D(p + o_k) in metres
            per input pixel (rescaled from the network's pixel size).
        """
        if self.config.uses_color:
            color = check_color(color)
            H, W = color.shape[:2]
        else:
            if depth is None:
                raise InputError("this network needs depth input")
            H, W = np.asarray(depth).shape[:2]
        if depth is not None:
            depth = np.asarray(depth, dtype=np.float32)
            if depth.shape != (H, W):
                raise InputError(f"depth is {depth.shape} but color is {(H, W)}")
        elif self.config.uses_depth:
            raise InputError(f"this network (inputs {self.config.inputs!r}) needs depth input")
        h, w = native_size(H, W, self.config)
        x = torch.from_numpy(self._encode(color, depth, intrinsics, (h, w)))[None]
        out = self.forward(x)
        return self._to_numpy({k: v[0] for k, v in out.items()}, (h, w), (H, W))

    def predict_batch(self, colors, depths=None, *, intrinsics=None) -> list[dict[str, np.ndarray]]:
        """:meth:`predict` for a batch of same-sized frames in one network call.

        Args:
            colors: (B, H, W, 3) uint8 RGB.
            depths: (B, H, W) float32 metres, 0 = missing; required only for networks with depth input.
            intrinsics: of the (H, W) frames (one for all); required only for "color+rawnormals" networks.

        Returns:
            one dict per frame, as :meth:`predict` returns.
        """
        colors = check_color_batch(colors)
        B, H, W = colors.shape[:3]
        if depths is not None:
            depths = np.asarray(depths, dtype=np.float32)
            if depths.shape != (B, H, W):
                raise InputError(f"depths must be (B, H, W) = {(B, H, W)}, got {depths.shape}")
        elif self.config.uses_depth:
            raise InputError(f"this network (inputs {self.config.inputs!r}) needs depth input")
        h, w = native_size(H, W, self.config)
        xs = [self._encode(colors[i], None if depths is None else depths[i], intrinsics, (h, w)) for i in range(B)]
        out = self.forward(torch.from_numpy(np.stack(xs)))
        return [self._to_numpy({k: v[i] for k, v in out.items()}, (h, w), (H, W)) for i in range(B)]

    @staticmethod
    def _to_numpy(out: dict, hw: tuple[int, int], HW: tuple[int, int]) -> dict[str, np.ndarray]:
        """One frame's raw outputs (C, h, w) as :meth:`predict`'s dict at the input size (H, W)."""
        return decode_outputs({k: v.float().cpu().numpy() for k, v in out.items()}, hw, HW)
