"""Networks that predict surface normals and boundaries from color (inference side: no training code).

- ModelConfig: what a network is (arch, inputs, outputs, working size); stored in every checkpoint.
- build_model: ``compact`` (default, a 2M-parameter U-Net for the CPU) or ``paper`` (the original VGG-16
  SegNet with skips).
- save_model / load_model: fp16 checkpoints with their config.
- Predictor: ``Predictor.load(path=None).predict(color)`` -> normals (OpenCV frame) and boundary probabilities.
"""
import importlib

#: public name -> the submodule defining it; imported on first use, so that ``depthfill.model.ort`` and
#: ``depthfill.model.encoding`` can be used without importing torch
_EXPORTS = {"load_model": "checkpoint", "read_checkpoint": "checkpoint", "save_model": "checkpoint",
            "INPUTS": "config", "OUTPUT_CHANNELS": "config", "ModelConfig": "config",
            "encode_input": "encoding", "native_size": "encoding",
            "CompactNet": "nets", "PaperNet": "nets", "build_model": "nets", "count_parameters": "nets",
            "DEFAULT_CHECKPOINT": "predictor", "Predictor": "predictor", "bf16_supported": "predictor"}

__all__ = ["ModelConfig", "INPUTS", "OUTPUT_CHANNELS", "build_model", "count_parameters", "CompactNet", "PaperNet",
           "save_model", "load_model", "read_checkpoint", "Predictor", "DEFAULT_CHECKPOINT", "bf16_supported",
           "encode_input", "native_size"]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
