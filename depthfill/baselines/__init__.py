"""Classical depth-completion baselines of the paper, one function each with the same signature::

    fill_<name>(color, raw_depth, intrinsics=None, **options) -> (H, W) float32 metres

color: (H, W, 3) uint8 RGB (None allowed for methods that ignore it: smooth, pde, garcia); raw_depth: (H, W)
float metres, 0 = missing. Every pixel of the output has a depth. See docs/baselines.md.
"""
from __future__ import annotations

from typing import Callable

from ..errors import InputError
from .colorization import fill_bilateral
from .fbs import fill_fast_bilateral
from .garcia import fill_garcia
from .pde import fill_pde
from .smooth import fill_smooth
from .tgv import fill_tgv

BASELINES: dict[str, Callable] = {
    "smooth": fill_smooth,
    "bilateral": fill_bilateral,
    "fast_bilateral": fill_fast_bilateral,
    "tgv": fill_tgv,
    "garcia": fill_garcia,
    "pde": fill_pde,
}

USES_COLOR = frozenset({"bilateral", "fast_bilateral", "tgv"})


def get_baseline(name: str) -> Callable:
    """The fill function registered under ``name`` (one of BASELINES); InputError lists the valid names."""
    try:
        return BASELINES[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown baseline {name!r}; valid names: {', '.join(BASELINES)}") from None


__all__ = ["BASELINES", "USES_COLOR", "get_baseline", "fill_smooth", "fill_bilateral", "fill_fast_bilateral",
           "fill_tgv", "fill_garcia", "fill_pde"]
