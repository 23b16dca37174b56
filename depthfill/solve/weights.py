"""Occlusion weights for the tangent term from boundary probabilities."""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def occlusion_weight_from_probabilities(probabilities, *, power: float = 3.0) -> np.ndarray:
    """W = (1 - P_occlusion)^power from (H, W, 3) probabilities (none, occlusion, crease).

    Returns (H, W) float32 in [0, 1]; the paper uses power 3."""
    p = np.asarray(probabilities, dtype=np.float64)
    if p.ndim != 3 or p.shape[2] != 3:
        raise InputError(f"boundary probabilities must be (H, W, 3), got {p.shape}")
    return np.clip(1.0 - p[..., 1], 0.0, 1.0).__pow__(power).astype(np.float32)
