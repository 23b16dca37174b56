"""The camera-frame conversions of normals live in :mod:`depthfill.frames` (the base layer, so that io can use
them without importing geometry); this module keeps the old import path."""
from ..frames import (FRAMES, d2d_channels_to_opencv, from_opencv, opencv_to_d2d_channels, opencv_to_opengl,
                      opengl_to_opencv, to_opencv)

__all__ = ["FRAMES", "d2d_channels_to_opencv", "from_opencv", "opencv_to_d2d_channels", "opencv_to_opengl",
           "opengl_to_opencv", "to_opencv"]
