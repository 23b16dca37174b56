"""The global depth optimisation (no torch here): assemble -> solve (x, info) -> solve_depth."""
from ._kernels import compiled_kernels
from .api import solve_depth
from .assemble import OFFSETS8, DepthSystem, assemble_system, grid_pattern
from .backends import BACKENDS, available_backends, clear_caches, solve_spd
from .weights import border_band_scale, hole_tangent_scale, occlusion_weight_from_probabilities, rim_agreement

__all__ = ["solve_depth", "assemble_system", "grid_pattern", "DepthSystem", "OFFSETS8", "solve_spd",
           "BACKENDS", "available_backends", "clear_caches", "occlusion_weight_from_probabilities",
           "hole_tangent_scale", "rim_agreement", "border_band_scale", "compiled_kernels"]
