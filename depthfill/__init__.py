"""depthfill: complete the missing pixels of RGB-D depth (Zhang & Funkhouser, CVPR 2018).

Stable API: complete / Completion (the whole pipeline), solve_depth (the global optimisation), read_frame /
write_outputs (one RGB-D frame from files, a completion to files), register_depth / load_rig / Rig (depth into the
color camera of an unregistered sensor), Intrinsics, SolverInfo, InputError, SolverError; sub-packages io,
geometry, solve, baselines, eval, model, data.
Importing depthfill does not import torch; the network is loaded on first use.
"""
from .errors import InputError, SolverError
from .pipeline import Completion, complete
from .completer import BatchCompletion, Completer
from .frame_io import read_frame, write_outputs
from .geometry.register import Rig, load_rig, register_depth
from .solve import solve_depth
from .types import Intrinsics, SolverInfo, as_intrinsics
from ._version import __version__

__all__ = ["complete", "Completion", "Completer", "BatchCompletion", "solve_depth", "read_frame", "write_outputs",
           "register_depth", "load_rig", "Rig", "Intrinsics", "SolverInfo", "as_intrinsics", "InputError",
           "SolverError", "__version__"]

_SUBPACKAGES = ("baselines", "data", "eval", "geometry", "io", "model", "render", "solve", "train")


def __getattr__(name: str):
    """The sub-packages the docstring names, imported on first use: ``depthfill.baselines.BASELINES`` works after
    ``import depthfill`` alone (importing them all up front would import torch)."""
    if name in _SUBPACKAGES:
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
