"""Which torch device the network runs on: the caller says "auto", "cpu" or "cuda[:N]"."""
from __future__ import annotations

import torch

from ..errors import InputError

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(device="auto") -> torch.device:
    """A torch.device for ``device``: "auto" = the first CUDA GPU when torch sees one, else the CPU;
    "cpu"; "cuda" or "cuda:N" (an InputError, naming the reason, where torch sees no such GPU)."""
    if isinstance(device, torch.device):
        text = str(device)
    elif isinstance(device, str):
        text = device.strip().lower()
    else:
        raise InputError(f"device must be 'auto', 'cpu' or 'cuda[:N]', got {device!r}")
    if text == "auto":
        return torch.device("cuda") if torch.cuda.is_available() else torch.device("cpu")
    if text == "cpu":
        return torch.device("cpu")
    if text == "cuda" or text.startswith("cuda:"):
        if not torch.cuda.is_available():
            why = ("this torch build has no CUDA support (a CPU-only wheel)" if torch.version.cuda is None
                   else "torch sees no CUDA GPU (no device or no driver)")
            raise InputError(f"device {text!r} requested, but {why}; use device 'cpu' or 'auto' "
                             f"(torch {torch.__version__})")
        dev = torch.device(text)
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise InputError(f"device {text!r} requested, but torch sees {torch.cuda.device_count()} GPU(s)")
        return dev
    raise InputError(f"device must be 'auto', 'cpu' or 'cuda[:N]', got {device!r}")
