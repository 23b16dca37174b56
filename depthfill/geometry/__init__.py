"""Camera geometry (numpy only): rays, back-projection, intrinsics changes, normals, frames."""
from .camera import (backproject, camera_roll_deg, crop_with_intrinsics, fit_intrinsics, flip_with_intrinsics,
                     pixel_rays, project, resize_with_intrinsics, same_aspect, scale_intrinsics, shift_intrinsics,
                     up_vector, warn_unlikely_inputs)
from .frames import (d2d_channels_to_opencv, opencv_to_d2d_channels, opencv_to_opengl, opengl_to_opencv)
from .normals import angular_error_deg, depth_jump_mask, normals_from_depth

__all__ = [name for name in dir() if not name.startswith("_")]
