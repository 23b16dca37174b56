"""Color images: always (H, W, 3) uint8 RGB in memory (the color order is fixed here, once)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .._checks import input_file
from ..errors import InputError
from .depth import PNG_COMPRESSION


def read_color(path) -> np.ndarray:
    """Read JPG/PNG/PPM/... as (H, W, 3) uint8 RGB. Grey images are replicated; alpha is dropped;
    16-bit color is scaled to 8 bits (a single-channel 16-bit image, more likely a depth map, with an
    InputWarning). The pixels are read as stored: an EXIF orientation other than 1 is warned, not applied."""
    path = input_file(path, "a color image file")
    from PIL import Image

    try:
        with Image.open(path) as im:
            im.load()
            orientation = im.getexif().get(0x0112, 1)  # EXIF Orientation
            if orientation not in (1, None):
                from ..errors import warn_input

                warn_input(f"{path.name} has EXIF orientation {orientation} (a camera held rotated): it is read as "
                           "stored, unrotated, as the depth (which has none) is; rotate both, or neither")
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                from ..errors import warn_input

                warn_input(f"{path.name} is a single-channel 16-bit image, read as a grey color image: is it a depth "
                           "map given as the color?")
                arr = (np.array(im).astype(np.float64) / 257.0).round().clip(0, 255).astype(np.uint8)
                return np.repeat(arr[..., None], 3, axis=2)
            return np.array(im.convert("RGB"))
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"{path}: unreadable or truncated color image ({exc})") from None


def write_color(path, rgb: np.ndarray) -> None:
    """Write (H, W, 3) uint8 RGB (atomically)."""
    from PIL import Image

    path = Path(path)
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise InputError(f"color must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    from .atomic import temporary_output

    with temporary_output(path) as tmp:
        try:
            Image.fromarray(rgb).save(tmp, compress_level=PNG_COMPRESSION)  # other formats ignore it
        except (KeyError, ValueError) as exc:  # PIL: unknown extension
            raise InputError(f"{path}: cannot write a color image in format {path.suffix!r} ({exc})") from None
