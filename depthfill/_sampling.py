"""Evenly spaced frame picks: the one rule for "at most k of a sequence's n frames"."""
from __future__ import annotations

import numpy as np


def evenly_spaced(n: int, k: int | None) -> np.ndarray:
    """Indices of at most ``k`` of ``n`` frames, evenly spaced from the first to the last, ascending, unique.

    Args:
        n: number of frames (>= 0).
        k: how many to keep; None (or k >= n) keeps all ``n``.

    Returns:
        (min(k, n),) int64 indices (the spacing (n - 1) / (k - 1) is at least 1, so rounding never
        merges two).
    """
    if k is None or k >= n:
        return np.arange(n, dtype=np.int64)
    if k <= 0:
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.linspace(0, n - 1, int(k)).round().astype(np.int64))
