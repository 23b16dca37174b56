"""Entry checks for public functions: one line per argument, messages that name the argument.

The depth rules, the same on every path (file readers, the CLI and the Python API):

- depth is metres, 0 = missing; in float arrays NaN also means missing (it is turned into 0), in integer data
  (files and arrays) INVALID_DEPTH (65535) does;
- +inf / -inf and negative values are an InputError;
- observed depth must lie in [MIN_DEPTH_M, MAX_DEPTH_M] (0.1 mm to 10 km): anything else is a unit mistake
  (millimetres or micrometres given as metres, a metres file divided by a PNG scale, a 1e30 fill value).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .errors import InputError

#: The integer depth value that also means "missing" (Kinect v1 and 7-Scenes write it), in files and arrays.
INVALID_DEPTH = 65535

#: Smallest and largest observed depth accepted, metres.
MIN_DEPTH_M = 1e-4
MAX_DEPTH_M = 1e4

#: Peak memory of one completion per solved pixel, bytes (the network's input is fixed-size; the solve,
#: its factorisation and the outputs grow with the pixels: 3840x2160 took 3.96 GB, i.e. ~480 B/pixel).
BYTES_PER_PIXEL = 500


def as_array(x) -> np.ndarray:
    """``x`` as a numpy array; a torch tensor (on any device, with or without requires_grad) is detached and
    copied to the CPU first (torch is not imported here)."""
    if isinstance(x, np.ma.MaskedArray):  # masked = missing (np.asarray would drop the mask, keeping the values)
        return np.asarray(np.ma.filled(x, 0))
    if type(x).__module__.startswith("torch") and hasattr(x, "detach"):
        x = x.detach().cpu()
        try:
            return x.numpy()
        except TypeError:  # a dtype numpy lacks (bfloat16)
            return x.float().numpy()
    return np.asarray(x)


def float_color_error(dtype) -> InputError:
    """The error for a numpy color that is not uint8, with the conversion to make."""
    hint = (": floats in [0, 1]? give (np.clip(color, 0, 1) * 255).round().astype(np.uint8); 0-255 values? "
            "color.astype(np.uint8)" if np.issubdtype(dtype, np.floating) else
            ": 16-bit? give (color // 257).astype(np.uint8)" if np.dtype(dtype) == np.uint16 else "")
    return InputError(f"color must be uint8 RGB (0-255), got dtype {dtype}{hint}")


def check_pixel_pair(value, name: str) -> tuple[int, int]:
    """``value`` as two whole numbers of pixels >= 1 (a tuple or list, e.g. a size); InputError naming ``name``."""
    try:
        a, b = value
        ok = not isinstance(value, str) and all(
            not isinstance(v, (bool, str)) and float(v) == int(v) and int(v) >= 1 for v in (a, b))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"{name} must be two whole numbers of pixels, got {value!r}")
    return int(a), int(b)


def input_file(path, kind: str = "a file") -> Path:
    """``path`` as a Path when it names a file to read; else InputError "PATH: no such file", "PATH: is a
    directory, not KIND" or "PATH: not a regular file"."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not {kind}")
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not path.is_file():
        raise InputError(f"{path}: not a regular file")
    return path


def check_depth_values(arr: np.ndarray, *, name: str = "depth") -> np.ndarray:
    """Apply the depth rules to a float array (any shape); returns a float array with NaN replaced by 0 (a new
    array when there was NaN; the input is never modified)."""
    if arr.size == 0:
        return arr
    lo_all, hi_all = float(arr.min()), float(arr.max())  # both NaN when any value is NaN
    if not (math.isfinite(lo_all) and math.isfinite(hi_all)):
        nan = np.isnan(arr)
        if nan.any():
            arr = np.where(nan, 0, arr)
        inf = np.isinf(arr)
        if inf.any():
            raise InputError(f"{name} has {int(inf.sum())} infinite values; mark missing depth with 0 (or NaN)")
        lo_all, hi_all = float(arr.min()), float(arr.max())
    if lo_all < 0:
        raise InputError(f"{name} has {int((arr < 0).sum())} negative values (min {lo_all:g}); depth is "
                         "metres >= 0, 0 = missing")
    if hi_all > 0:
        lo = lo_all if lo_all > 0 else float(np.min(arr, where=arr > 0, initial=np.inf))
        hi = hi_all
        if hi > MAX_DEPTH_M:
            raise InputError(f"{name} has {int((arr > MAX_DEPTH_M).sum())} values above {MAX_DEPTH_M:g} m (max "
                             f"{hi:g}): wrong units (depth must be metres) or a fill value; mark missing with 0")
        if lo < MIN_DEPTH_M:
            raise InputError(f"{name} has {int(((arr > 0) & (arr < MIN_DEPTH_M)).sum())} values below "
                             f"{MIN_DEPTH_M:g} m (min {lo:g}): wrong units (depth must be metres)")
    return arr


def as_depth(depth, *, name: str = "depth", allow_negative: bool = False) -> np.ndarray:
    """Check a (H, W) depth map in metres (0 or NaN = missing); return it as float64 with NaN -> 0.

    Raises InputError for integer dtypes (raw sensor units), infinite values, negative values and observed
    depth outside [MIN_DEPTH_M, MAX_DEPTH_M]. ``allow_negative`` (predictions, differences): any finite value,
    NaN included in the error."""
    arr = as_array(depth)
    if arr.ndim != 2:
        raise InputError(f"{name} must be a (H, W) array in metres, got shape {arr.shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InputError(f"{name} is empty (shape {arr.shape})")
    if not np.issubdtype(arr.dtype, np.floating):
        if np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool:
            raise InputError(f"{name} must be float metres, got dtype {arr.dtype}: convert raw sensor units "
                             "with depthfill.io.read_depth(..., scale=) or divide by the depth scale")
        raise InputError(f"{name} has unsupported dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if allow_negative:  # a prediction or a difference, not a sensor's depth: every value must be finite
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} has {int((~np.isfinite(arr)).sum())} non-finite values (NaN/inf)")
        return arr
    return check_depth_values(arr, name=name)


def check_number(value, name: str, *, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False, allow_none: bool = False):
    """A finite real number in [low, high] (``low_open``/``high_open``: exclude the end); returns it as float.
    ``allow_none`` lets None through. InputError naming ``name`` otherwise."""
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise InputError(f"{name} must be {'>' if low_open else '>='} {low:g}, got {value!r}")
    if high is not None and (v > high or (high_open and v == high)):
        raise InputError(f"{name} must be {'<' if high_open else '<='} {high:g}, got {value!r}")
    return v


def available_memory() -> int:
    """Bytes of memory available to a new allocation (Linux MemAvailable; else total physical memory)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:  # pragma: no cover - not Linux
        pass
    try:  # pragma: no cover
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 1 << 62


def memory_needed(width: int, height: int) -> int:
    """Approximate peak bytes of completing a ``width`` x ``height`` frame (BYTES_PER_PIXEL per pixel)."""
    return int(BYTES_PER_PIXEL * int(width) * int(height))


def check_fits_in_memory(width: int, height: int, *, what: str = "the solve") -> None:
    """InputError, before anything is allocated, when a ``width`` x ``height`` completion would need more memory
    than is available."""
    need, have = memory_needed(width, height), available_memory()
    if need > have:
        raise InputError(f"{what} at {width}x{height} needs about {need / 2 ** 30:.1f} GiB of memory "
                         f"(~{BYTES_PER_PIXEL} bytes per pixel) but only {have / 2 ** 30:.1f} GiB are available: "
                         "use a smaller size (--output-size / -xres -yres)")


def as_normals(normals, shape: tuple[int, int], *, name: str = "normals", tol: float = 0.01) -> np.ndarray:
    """Check (H, W, 3) normals matching ``shape``; return float64. Zero vectors mean 'no normal'; every other
    vector must have unit length within ``tol`` (an unnormalised normal scales its tangent residuals)."""
    arr = as_array(normals)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise InputError(f"{name} must be (H, W, 3), got shape {arr.shape}")
    if arr.shape[:2] != tuple(shape):
        raise InputError(f"{name} are {arr.shape[1]}x{arr.shape[0]} but depth is {shape[1]}x{shape[0]}: "
                         "shape mismatch between depth and normals")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise InputError(f"{name} have unsupported dtype {arr.dtype}")
    # the length check runs in the input's float precision (float32 network outputs: a third of the time)
    work = arr if arr.dtype in (np.float32, np.float64) else arr.astype(np.float64)
    sq = np.einsum("ijk,ijk->ij", work, work)  # NaN/inf in any component make the squared length non-finite
    if not np.all(np.isfinite(sq)):
        n_bad = int((~np.isfinite(work)).any(axis=2).sum())
        if n_bad:
            raise InputError(f"{name} have {n_bad} pixels with NaN/inf")
    bad = (sq != 0) & ~((sq >= (1 - tol) ** 2) & (sq <= (1 + tol) ** 2))  # an overflowing length is bad too
    if bad.any():
        norm = np.sqrt(sq.astype(np.float64))
        raise InputError(f"{name} must be unit vectors (or 0 = no normal): {int(bad.sum())} pixels have length "
                         f"outside 1 +- {tol:g} (range {float(norm[bad].min()):g} to {float(norm[bad].max()):g}); "
                         "normalise them")
    return arr.astype(np.float64, copy=False)


def as_weight(weight, shape: tuple[int, int], *, name: str = "occlusion_weight") -> np.ndarray:
    """Check a (H, W) weight in [0, 1] matching ``shape``; return float64."""
    arr = as_array(weight)
    if arr.ndim != 2:
        raise InputError(f"{name} must be (H, W), got shape {arr.shape}")
    if arr.shape != tuple(shape):
        raise InputError(f"{name} is {arr.shape[1]}x{arr.shape[0]} but depth is {shape[1]}x{shape[0]}")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool):
        raise InputError(f"{name} has unsupported dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} has NaN/inf values")
    if arr.min() < 0 or arr.max() > 1:
        raise InputError(f"{name} must lie in [0, 1], got range [{arr.min():g}, {arr.max():g}]")
    return arr
