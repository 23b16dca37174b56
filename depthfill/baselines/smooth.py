"""The paper's "Smooth" baseline: depth2depth's energy with the data and smoothness terms only."""
from __future__ import annotations

import numpy as np

from ..types import SOLVE_DEFAULTS as _D
from ._common import check_inputs


def fill_smooth(color, raw_depth: np.ndarray, intrinsics=None, *, data_weight: float = _D.data_weight,
                smoothness_weight: float = _D.smoothness_weight, backend: str = _D.backend) -> np.ndarray:
    """Fill holes by the data + smoothness energy of depth2depth (no normals): a discrete Laplace fill.

    Args:
        color: ignored (may be None); accepted for the common baseline signature.
        raw_depth: (H, W) float metres, 0 = missing; at least one observed pixel.
        intrinsics: ignored (the smoothness term does not use the camera).
        data_weight, smoothness_weight: lambda_D, lambda_S of depth2depth (defaults: the paper's 1000, 0.001, from
            depthfill.types.SolveOptions).
        backend: solver back-end of depthfill.solve.solve_depth ("auto" lets it choose).

    Returns:
        (H, W) float32 metres at every pixel. Observed pixels move by ~ (lambda_S / lambda_D)^2 relative.

    Notes:
        Calls ``depthfill.solve.solve_depth(raw_depth, normals=None)``: the energy
        sum_obs lambda_D^2 (D - D0)^2 + sum_{p, q 4-neighbours} lambda_S^2 (D(p) - D(q))^2. In a hole not
        touching the image border the solution is the discrete harmonic interpolant, so a linear ramp is
        filled exactly; at the border the implicit Neumann condition applies.
    """
    from ..solve import solve_depth

    _, d = check_inputs(color, raw_depth, needs_color=False)
    depth, _info = solve_depth(d, None, None, None, data_weight=data_weight,
                               smoothness_weight=smoothness_weight, backend=backend)
    return depth.astype(np.float32)
