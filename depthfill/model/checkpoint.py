"""Model checkpoints: a small file holding the ModelConfig and an fp16 (or fp32) state dict.

Format (a torch.save'd dict, loadable with ``weights_only=True``)::

    {"format": "depthfill-model-1", "config": ModelConfig.to_dict(), "state_dict": {name: tensor},
     "meta": {free-form strings and numbers: training run, step, metrics}}

Training checkpoints (depthfill.train) use the same keys plus optimizer state; load_model reads both.
"""
from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from ..errors import InputError
from .config import ModelConfig
from .nets import build_model

FORMAT = "depthfill-model-1"


def model_state(model: nn.Module, *, half: bool = True) -> dict[str, torch.Tensor]:
    """The state dict on the CPU, floating tensors cast to fp16 when ``half``."""
    out = {}
    for k, v in model.state_dict().items():
        v = v.detach().cpu()
        if half and v.is_floating_point():
            v = v.half()
        out[k] = v.clone()
    return out


def save_model(path, model: nn.Module, config: ModelConfig, *, meta: dict | None = None, half: bool = True) -> Path:
    """Write a model checkpoint (fp16 weights by default: a 2M-parameter net is ~4 MB). Returns the path."""
    from ..io.atomic import temporary_output

    path = Path(path)
    with temporary_output(path) as tmp:
        torch.save({"format": FORMAT, "config": config.to_dict(), "state_dict": model_state(model, half=half),
                    "meta": dict(meta or {})}, tmp)
    return path


def read_checkpoint(path) -> dict:
    """The raw checkpoint dict (tensors on the CPU); InputError if the file is missing or not a checkpoint."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"checkpoint {path} is a directory, not a checkpoint file (.pt)")
    if not path.is_file():
        raise InputError(f"checkpoint {path} does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for corrupt files
        import pickle

        if isinstance(exc, pickle.UnpicklingError):  # its message advises weights_only=False: not for us
            raise InputError(f"checkpoint {path} cannot be read: torch.load(weights_only=True) refused it (not a "
                             ".pt file, a corrupt one, or one holding objects other than tensors, numbers and "
                             "strings; depthfill never runs a file's code)") from None
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise InputError(f"checkpoint {path} cannot be read: not a torch checkpoint ({type(exc).__name__}"
                         f"{': ' + first if first else ''})") from None
    if not isinstance(ckpt, dict) or "config" not in ckpt or "state_dict" not in ckpt:
        raise InputError(f"{path} is not a depthfill checkpoint (no config/state_dict)")
    return ckpt


def load_model(path, *, device: str | torch.device = "cpu") -> tuple[nn.Module, ModelConfig, dict]:
    """Build the network stored in a checkpoint; weights are cast to float32. Returns (model in eval mode,
    config, meta)."""
    ckpt = read_checkpoint(path)
    model, config = model_from_checkpoint(ckpt, path)
    return model.to(device).eval(), config, dict(ckpt.get("meta", {}) or {})


def model_from_checkpoint(ckpt: dict, path="checkpoint") -> tuple[nn.Module, ModelConfig]:
    """The network (on the CPU, float32 weights) and config of a :func:`read_checkpoint` dict; InputError naming
    ``path`` when its weights do not fit the network its config describes."""
    try:
        config = ModelConfig.from_dict(ckpt["config"])
        model = build_model(config)
        state = {k: (v.float() if v.is_floating_point() else v) for k, v in ckpt["state_dict"].items()}
        model.load_state_dict(state)
    except InputError as exc:
        raise InputError(f"checkpoint {path}: {exc}") from None
    except (AttributeError, KeyError, TypeError, ValueError, RuntimeError) as exc:
        first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise InputError(f"checkpoint {path}: its weights do not match the network its config describes "
                         f"({type(exc).__name__}: {first})") from None
    return model, config
