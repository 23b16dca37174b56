"""Which torch device the network runs on: the caller says "auto", "cpu" or "cuda[:N]"."""
from __future__ import annotations

import torch

from ..errors import InputError


def bf16_supported(device: str | torch.device = "cpu") -> bool:
    """True when bf16 autocast is fast here (CPU with oneDNN bf16 support, or a CUDA device with bf16)."""
    device = torch.device(device)
    if device.type == "cpu":
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    return False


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


def cpu_summary() -> dict:
    """What decides the network's speed on this CPU, for benchmark records and bug reports.

    Returns:
        {"cpu": the model name from /proc/cpuinfo (or platform.processor()), "cores": logical cores,
        "capability": torch's vector ISA ("AVX2", "AVX512", ...), "bf16": whether oneDNN runs bf16 here,
        "precision": what precision="auto" gives on the CPU ("bf16" or "fp32")}. On CPUs without bf16 the
        network runs in fp32, several times slower than in bf16 (measured: docs/results/README.md, Speed).
    """
    import os
    import platform

    from .._threads import cpuinfo_field

    name = cpuinfo_field("model name") or platform.processor() or platform.machine()
    try:
        capability = torch.backends.cpu.get_cpu_capability()
    except (AttributeError, RuntimeError):
        capability = "unknown"
    bf16 = bool(bf16_supported("cpu"))
    return {"cpu": name, "cores": os.cpu_count() or 1, "capability": capability, "bf16": bf16,
            "precision": "bf16" if bf16 else "fp32"}
