"""depthfill: complete the missing pixels of RGB-D depth (Zhang & Funkhouser, CVPR 2018).

Stable API: solve_depth, Intrinsics, SolverInfo, InputError; io, geometry and solve sub-packages.
"""
from .errors import InputError, SolverError
from .solve import solve_depth
from .types import Intrinsics, SolverInfo, as_intrinsics

__version__ = "0.1.0"
__all__ = ["solve_depth", "Intrinsics", "SolverInfo", "as_intrinsics", "InputError", "SolverError", "__version__"]
