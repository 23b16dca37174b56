"""Networks that predict surface normals and boundaries from color (inference side: no training code).

- ModelConfig: what a network is (arch, inputs, outputs, working size); stored in every checkpoint.
- build_model: ``compact`` (default, a 2M-parameter U-Net for the CPU) or ``paper`` (the original VGG-16
  SegNet with skips).
- save_model / load_model: fp16 checkpoints with their config.
- Predictor: ``Predictor.load(path=None).predict(color)`` -> normals (OpenCV frame) and boundary probabilities.
"""
from .checkpoint import load_model, read_checkpoint, save_model
from .config import INPUTS, OUTPUT_CHANNELS, ModelConfig
from .encoding import encode_input, native_size
from .nets import CompactNet, PaperNet, build_model, count_parameters
from .predictor import DEFAULT_CHECKPOINT, Predictor, bf16_supported

__all__ = ["ModelConfig", "INPUTS", "OUTPUT_CHANNELS", "build_model", "count_parameters", "CompactNet", "PaperNet",
           "save_model", "load_model", "read_checkpoint", "Predictor", "DEFAULT_CHECKPOINT", "bf16_supported",
           "encode_input", "native_size"]
