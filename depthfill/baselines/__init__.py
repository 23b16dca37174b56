"""Classical depth-completion baselines of the paper, one function each with the same signature::

    fill_<name>(color, raw_depth, intrinsics=None, **options) -> (H, W) float32 metres

color: (H, W, 3) uint8 RGB (None allowed for methods that ignore it: smooth, pde, garcia); raw_depth: (H, W)
float metres, 0 = missing. Every pixel of the output has a depth. See docs/baselines.md.
"""
from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Callable, Iterator

from ..errors import InputError

#: name -> (module, function); the modules are imported when a baseline is first used (scipy.ndimage and
#: scipy.fft, which some of them need, cost ~0.2 s of a command's start-up).
_REGISTRY = {
    "smooth": ("smooth", "fill_smooth"),
    "bilateral": ("colorization", "fill_bilateral"),
    "fast_bilateral": ("fbs", "fill_fast_bilateral"),
    "tgv": ("tgv", "fill_tgv"),
    "garcia": ("garcia", "fill_garcia"),
    "pde": ("pde", "fill_pde"),
}
_FUNCTIONS = {fn: mod for mod, fn in _REGISTRY.values()}


def _load(module: str, function: str) -> Callable:
    return getattr(importlib.import_module(f"{__name__}.{module}"), function)


class _Baselines(Mapping):
    """name -> fill function, in the paper's order; a function's module is imported on first access."""

    def __getitem__(self, name: str) -> Callable:
        return _load(*_REGISTRY[name])

    def __iter__(self) -> Iterator[str]:
        return iter(_REGISTRY)

    def __len__(self) -> int:
        return len(_REGISTRY)


BASELINES: Mapping[str, Callable] = _Baselines()

USES_COLOR = frozenset({"bilateral", "fast_bilateral", "tgv"})


def get_baseline(name: str) -> Callable:
    """The fill function registered under ``name`` (one of BASELINES); InputError lists the valid names."""
    if not isinstance(name, str) or name not in _REGISTRY:
        raise InputError(f"unknown baseline {name!r}; valid names: {', '.join(BASELINES)}")
    return BASELINES[name]


def __getattr__(name: str):
    """``fill_<name>`` functions, imported on first access."""
    if name in _FUNCTIONS:
        return _load(_FUNCTIONS[name], name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["BASELINES", "USES_COLOR", "get_baseline", "fill_smooth", "fill_bilateral", "fill_fast_bilateral",
           "fill_tgv", "fill_garcia", "fill_pde"]
