"""File formats: depth, color, normals, boundaries, occlusion weights, intrinsics."""
from .color import read_color, write_color
from .depth import depth_scale_warning, read_depth, read_pfm, write_depth, write_pfm, write_uint16_png
from .intrinsics import (CAMERA_PRESETS, camera_preset, parse_intrinsics, read_intrinsics_json,
                         read_intrinsics_txt, write_intrinsics_json)
from .normals import (decode_normals_png, encode_normals_png, read_boundary_labels, read_boundary_probabilities,
                      read_normals_h5, read_normals_png, read_normals_png3, read_occlusion_weight,
                      write_boundary_labels, write_normals_h5, write_normals_png, write_occlusion_weight)

__all__ = [name for name in dir() if not name.startswith("_")]
