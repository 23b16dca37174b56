"""Depth image readers and writers; the only place that knows depth file formats.

In memory depth is always (H, W) float32 metres with 0 = missing. On disk:

- 16-bit PNG (and PGM/TIFF) store ``round(scale * metres)``; common scales are 1000 (mm: Kinect, 7-Scenes,
  SUN RGB-D, ScanNet), 4000 (the paper's files and depth2depth) and 5000 (TUM).
- EXR, PFM, float NPY and float (32-bit) TIFF store float metres directly; ``scale`` is not applied to them.
- Integer NPY (and 32-bit integer TIFF) hold raw units like a 16-bit PNG and need ``scale``.

Depth rules (the same as the Python API's, see depthfill._checks): NaN in a float file = missing (read as 0);
+-inf, negative values and observed depth outside [0.1 mm, 10 km] are an InputError.
- ``encoding="sun-rgbd"``: SUN RGB-D's bit-rotated mm PNG, d = (v >> 3) | (v << 13).
- ``encoding="nyu-raw"``: NYU Depth v2 raw Kinect disparity (PGM, little-endian, 2047 = invalid),
  metres = 351.3 / (1092.5 - v).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._checks import INVALID_DEPTH, check_depth_values, check_number, input_file
from ..errors import InputError
from .atomic import atomic_open, temporary_output

FLOAT_SUFFIXES = (".exr", ".pfm", ".npy")
INT_SUFFIXES = (".png", ".pgm", ".tif", ".tiff")
ENCODINGS = ("linear", "sun-rgbd", "nyu-raw")


def _suffix(path) -> str:
    return Path(path).suffix.lower()


def read_pfm(path) -> np.ndarray:
    """Read a PFM as (H, W) float32 ("Pf", one channel) or (H, W, 3) float32 ("PF"), top row first.

    InputError for anything malformed: a bad magic, size line or scale line, a truncated or oversized body."""
    path = input_file(path)
    with open(path, "rb") as f:
        header = f.readline(16).strip()
        if header not in (b"Pf", b"PF"):
            raise InputError(f"{path}: not a PFM file (first line must be 'Pf' or 'PF')")
        channels = 3 if header == b"PF" else 1
        dims_line, scale_line = f.readline(64), f.readline(64)
        try:
            dims = dims_line.decode("ascii").split()
            if len(dims) != 2:
                raise ValueError
            w, h = int(dims[0]), int(dims[1])
        except (ValueError, UnicodeDecodeError):
            raise InputError(f"{path}: malformed PFM size line {dims_line[:40]!r} (expected 'WIDTH HEIGHT')") from None
        try:
            scale = float(scale_line.decode("ascii").strip())
        except (ValueError, UnicodeDecodeError):
            raise InputError(f"{path}: malformed PFM scale line {scale_line[:40]!r} (expected e.g. '-1.0')") from None
        if w <= 0 or h <= 0:
            raise InputError(f"{path}: PFM size {w}x{h} must be positive")
        if not np.isfinite(scale) or scale == 0:
            raise InputError(f"{path}: PFM scale must be a finite non-zero number (sign = byte order), got {scale}")
        expected = w * h * channels
        have = os.fstat(f.fileno()).st_size - f.tell()  # compare sizes before reading: a header may claim TBs
        if have != 4 * expected:
            what = "truncated" if have < 4 * expected else "oversized"
            raise InputError(f"{path}: {what} PFM ({have // 4} values after the header, expected {w}x{h}x{channels}"
                             f" = {expected})")
        body = f.read(4 * expected)
    data = np.frombuffer(body, dtype="<f4" if scale < 0 else ">f4")
    img = data.reshape(h, w, channels)[::-1]  # PFM stores the bottom row first
    return np.ascontiguousarray(img[..., 0] if channels == 1 else img, dtype=np.float32)


def write_pfm(path, image: np.ndarray) -> None:
    """Write (H, W) float32 as a little-endian single-channel PFM (atomically)."""
    image = np.asarray(image, dtype="<f4")
    if image.ndim != 2:
        raise InputError(f"PFM image must be (H, W), got shape {image.shape}")
    h, w = image.shape
    with atomic_open(path, "wb") as f:
        f.write(b"Pf\n%d %d\n-1.0\n" % (w, h))
        f.write(np.ascontiguousarray(image[::-1]).tobytes())


def _read_exr(path) -> np.ndarray:
    try:
        import OpenEXR
    except ImportError:  # pragma: no cover - depends on the optional extra
        raise InputError(f"{path}: reading EXR needs the 'openexr' package (pip install 'depthfill[exr]')") from None
    try:
        with OpenEXR.File(str(path)) as f:
            channels = f.channels()
            for key in ("Z", "Y", "R", "depth", "D"):
                if key in channels:
                    return np.asarray(channels[key].pixels, dtype=np.float32)
            first = next(iter(channels.values())).pixels
    except Exception as exc:
        raise InputError(f"{path}: unreadable EXR ({exc})") from None
    first = np.asarray(first, dtype=np.float32)
    return first[..., 0] if first.ndim == 3 else first


def check_exr_writer() -> None:
    """InputError when EXR files cannot be written here (the 'openexr' package, the exr extra, is missing): for
    commands to say so before they compute anything."""
    import importlib.util

    if importlib.util.find_spec("OpenEXR") is None:
        raise InputError("writing EXR needs the 'openexr' package (pip install 'depthfill[exr]'), or write .pfm / "
                         ".npy (float metres) or .png")


def _write_exr(path, depth: np.ndarray) -> None:
    try:
        import OpenEXR
    except ImportError as exc:  # pragma: no cover
        check_exr_writer()
        raise InputError(f"writing EXR needs the 'openexr' package, which is installed but does not import ({exc}): "
                         "reinstall it (pip install 'depthfill[exr]')") from None
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with temporary_output(path) as tmp:
        with OpenEXR.File(header, {"Z": np.ascontiguousarray(depth, dtype=np.float32)}) as f:
            f.write(str(tmp))


def read_raw_uint16(path) -> np.ndarray:
    """Read a 16-bit (or 8-bit) single-channel image as stored, without any scaling."""
    path = input_file(path)
    from PIL import Image

    try:
        with Image.open(path) as im:
            im.load()
            arr = np.array(im)
    except Exception as exc:
        raise InputError(f"{path}: unreadable or truncated image ({exc})") from None
    if arr.ndim == 3:
        raise InputError(f"{path}: depth must be single-channel, got {arr.shape[2]} channels")
    return arr


def _read_nyu_pgm(path) -> np.ndarray:
    import re

    raw = input_file(path).read_bytes()
    if not raw.startswith(b"P5"):
        raise InputError(f"{path}: not a binary PGM (P5): encoding 'nyu-raw' (--depth-encoding nyu-raw) reads NYU "
                         "Depth v2's raw disparity PGMs; other depth files are read with encoding 'linear' "
                         "(--depth-encoding linear) or 'sun-rgbd'")
    # the header: four tokens separated by whitespace, then exactly one whitespace byte before the pixels
    m = re.match(rb"P5\s+(\d+)\s+(\d+)\s+(\d+)\s", raw)
    if m is None:
        raise InputError(f"{path}: malformed PGM header")
    w, h, maxval = (int(g) for g in m.groups())
    if w <= 0 or h <= 0 or not 0 < maxval < 65536:
        raise InputError(f"{path}: malformed PGM header (size {w}x{h}, maxval {maxval})")
    if maxval <= 255:
        raise InputError(f"{path}: 8-bit PGM; NYU raw depth is 16-bit")
    body = len(raw) - m.end()
    if body != w * h * 2:
        raise InputError(f"{path}: its pixel data is {body} bytes, a {w}x{h} 16-bit PGM holds {w * h * 2} "
                         f"({'truncated' if body < w * h * 2 else 'trailing bytes'}): not an intact NYU raw depth file")
    # NYU's raw dumps are little-endian although PGM says big-endian; a file re-saved as a standard PGM is
    # big-endian: the order whose values are Kinect disparities (0-2047) is the one
    le = np.frombuffer(raw, dtype="<u2", offset=m.end()).reshape(h, w)
    if np.mean(le > 2047) > 0.5:
        be = le.byteswap()
        if np.mean(be > 2047) > 0.5:
            raise InputError(f"{path}: most values are above 2047 in either byte order: not NYU's raw Kinect "
                             "disparity (--depth-encoding nyu-raw); a linear 16-bit depth is read with "
                             "--depth-encoding linear and its --depth-scale")
        return be
    return le


def _read_npy(path) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=False)
    except Exception as exc:
        raise InputError(f"{path}: unreadable NPY ({exc})") from None
    if not isinstance(arr, np.ndarray):  # pragma: no cover - np.load of an .npz
        raise InputError(f"{path}: not a single NPY array")
    return arr


def _integer_to_metres(path, raw: np.ndarray, scale, invalid_value) -> np.ndarray:
    """Integer stored units -> float64 metres (value / scale), after the 8-bit / sign / scale checks."""
    if raw.dtype.itemsize == 1:
        raise InputError(f"{path}: 8-bit image; depth needs 16 bits (an 8-bit file is usually a visualisation)")
    if scale is None:
        raise InputError(f"{path}: integer depth needs an explicit scale (units per metre: 1000 for mm, "
                         "4000 for the paper's files, 5000 for TUM; CLI: --depth-scale)")
    scale = check_number(scale, "depth scale", low=0, low_open=True)
    if np.issubdtype(raw.dtype, np.signedinteger) and raw.size and raw.min() < 0:
        raise InputError(f"{path}: {int((raw < 0).sum())} negative depth values; depth is >= 0, 0 = missing")
    if invalid_value is not None:
        raw = np.where(raw == invalid_value, 0, raw)
    return raw.astype(np.float64) / scale


def read_depth(path, *, scale: float | None = None, encoding: str = "linear",
               invalid_value: int | None = INVALID_DEPTH, dtype=np.float32) -> np.ndarray:
    """Read a depth image as (H, W) float32 (or ``dtype``) metres, 0 = missing.

    Args:
        path: .png/.pgm/.tif 16-bit or integer .npy (raw units, need ``scale``); .exr/.pfm, float .npy and float
            .tif (float metres; ``scale`` is not applied).
        scale: stored units per metre for integer data (1000 = mm, 4000 = the paper, 5000 = TUM), finite > 0.
            Required for integer data with the linear encoding: a guessed scale silently corrupts depth.
        encoding: "linear" (value / scale), "sun-rgbd" (bit-rotated mm) or "nyu-raw" (Kinect disparity).
        invalid_value: a stored integer value that also means 'missing' (default 65535, which Kinect / 7-Scenes
            write, as everywhere in depthfill); None = every value is a depth.
        dtype: float32 (default) or float64: integer units are divided by ``scale`` in float64 either way, so
            float64 keeps the quotient exact to a double, as Matlab's ``double(imread(f)) / scale`` has it (the
            benchmark's scoring: a ratio at a delta threshold, 4200 / 4000 = 1.05, ties as in evalDepth.m).

    Returns:
        (H, W) depth in metres of ``dtype``; NaN in float files becomes 0 (missing).

    Raises:
        InputError: unreadable/truncated/malformed files, 8-bit images, a missing or non-positive scale,
            +-inf or negative values, observed depth outside [0.1 mm, 10 km] (a unit mistake).
    """
    if encoding not in ENCODINGS:
        raise InputError(f"encoding must be one of {ENCODINGS}, got {encoding!r}")
    dtype = np.dtype(dtype)
    if dtype not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise InputError(f"dtype must be float32 or float64, got {dtype}")
    if invalid_value is not None and (isinstance(invalid_value, (bool, np.bool_))
                                      or not isinstance(invalid_value, (int, np.integer)) or invalid_value < 0):
        raise InputError(f"invalid_value must be a stored integer value >= 0 (or None), got {invalid_value!r}")
    path = input_file(path)
    suffix = _suffix(path)
    if encoding == "nyu-raw":
        raw = _read_nyu_pgm(path).astype(np.float64)
        depth = np.where((raw < 2047) & (raw < 1092.5), 351.3 / np.maximum(1092.5 - raw, 1e-6), 0.0)
        depth[depth > NYU_MAX_DEPTH_M] = 0.0  # beyond the sensor's range (NYU's toolbox clamps there): missing
        return check_depth_values(depth.astype(dtype), name=str(path))
    if suffix == ".npy":
        data = _read_npy(path)
    elif suffix == ".pfm":
        data = read_pfm(path)
    elif suffix == ".exr":
        data = _read_exr(path)
    elif suffix in INT_SUFFIXES:
        data = read_raw_uint16(path)
    else:
        raise InputError(f"{path}: unknown depth format {suffix!r} (use .png, .pgm, .tif, .exr, .pfm or .npy)")
    if data.ndim != 2:
        raise InputError(f"{path}: depth must be (H, W), got shape {data.shape}")
    if data.size == 0:
        raise InputError(f"{path}: empty depth image (shape {data.shape})")
    if np.issubdtype(data.dtype, np.floating):  # float metres, whatever the container
        if encoding != "linear":
            raise InputError(f"{path}: encoding {encoding!r} is for integer files, this one holds floats")
        # checked in float64: a 1e300 is "above 10 km", not an overflow to inf
        return check_depth_values(data.astype(np.float64, copy=False), name=str(path)).astype(dtype)
    if not np.issubdtype(data.dtype, np.integer):
        raise InputError(f"{path}: unsupported depth dtype {data.dtype} (need float metres or integer units)")
    if encoding == "sun-rgbd":
        if data.dtype.itemsize == 1:
            raise InputError(f"{path}: 8-bit image; SUN RGB-D depth is 16-bit (an 8-bit file is usually a "
                             "visualisation)")
        if data.min() < 0 or data.max() > 65535:  # PIL reads 16-bit PGMs / TIFFs as int32: their values decide
            raise InputError(f"{path}: SUN RGB-D depth is 16-bit, but this file holds values "
                             f"{int(data.min())}..{int(data.max())}")
        v = data.astype(np.uint16)
        data = ((v >> 3) | (v << 13)).astype(np.uint16)
        scale = 1000.0 if scale is None else scale
    depth = _integer_to_metres(path, data, scale, invalid_value)
    return check_depth_values(depth, name=f"{path} (at scale {float(scale):g} per metre)").astype(dtype)


#: NYU raw disparities that decode beyond this (metres) are missing: the Kinect's range (NYU's toolbox clamps its
#: depths at 10 m; a clamped value would be a false far wall for the solve).
NYU_MAX_DEPTH_M = 10.0

#: Below this median (metres), an integer depth file read at 4000 or 5000 units per metre that would read as a
#: plausible scene in millimetres is warned: millimetres read at TUM's scale (a close-range sensor's scene can be
#: this near too, so it is a warning naming the alternative, not an error).
NEAR_MEDIAN_M = 0.25

#: An integer depth file whose stored values are (almost) all multiples of 5, read at another scale than 5000, is
#: warned as a TUM RGB-D file (millimetres times 5) where its median at 5000 units per metre is at least this
#: (metres) and at most PLAUSIBLE_MEDIAN_M.
TUM_MIN_MEDIAN_M = 0.3
#: ... and whose median as read is beyond this (metres): farther than most RGB-D frames, as a TUM desk at 1-1.6 m
#: reads at 1000 units per metre (5-8 m); a nearer reading is taken as it is (a synthetic plane in millimetres
#: can step by 5 mm a pixel).
TUM_HINT_MEDIAN_M = 4.0

#: Above this median of the observed depth (metres) an integer depth file was most likely read with the wrong
#: scale or encoding: the Kinect / RealSense / Structure class of sensors measures up to 8-10 m.
PLAUSIBLE_MEDIAN_M = 10.0


def _mostly_multiples(stored: np.ndarray, k: int) -> bool:
    """Whether at least 90% of an integer file's stored values, of 8 or more distinct ones, are multiples of ``k``
    (a file's encoding showing through: TUM's millimetres x 5, SUN RGB-D's bit rotation x 8)."""
    return bool(np.unique(stored).size >= 8 and np.mean(stored % k == 0) >= 0.9)


def depth_scale_warning(depth: np.ndarray, *, scale: float, path=None, encoding: str = "linear",
                        integer: bool | None = None, flag: str = "--depth-scale") -> str | None:
    """A one-line warning when a depth file's decoded depth is not what an RGB-D sensor measures, with the likely
    fix (naming the scale option ``flag``: depth2depth's is -png_depth_scale); None when it looks right.

    Args:
        depth: (H, W) float metres as read (0 = missing), from an integer file read with ``scale``.
        scale: the units per metre it was read with.
        path: the file (its suffix picks the hint: float formats hold metres, so theirs names millimetres; None =
            no file).
        integer: whether the file held integer units (read with ``scale``) or float metres; None = by the
            suffix (PNG / PGM / TIFF integer, EXR / PFM / NPY float; an NPY of integers: pass True, see
            :func:`stores_integers`).
        encoding: the encoding it was read with (another than "linear" fixes the units: a median beyond range
            then says the file is likely not in it).

    Returns:
        None where the median observed depth is at most PLAUSIBLE_MEDIAN_M (10 m) or nothing is observed, unless
        an integer file's stored values say another scale: at least 90% of them (of 8 or more distinct ones)
        multiples of 5 read at a scale other than 5000 with a median beyond TUM_HINT_MEDIAN_M (TUM RGB-D's files,
        the Kinect's millimetres times 5), or
        a median below NEAR_MEDIAN_M read at 4000 / 5000 that is a room in millimetres; else
        a message naming the median and the likely cause: SUN RGB-D's bit-rotated PNGs (at least 90% of the
        stored values, of 8 or more distinct ones, multiples of 8, against 1/8 in a linear file; the depth then
        reads 8x too far), NYU's raw disparity PGMs, or another scale (those of 1000, 4000 and 5000 units per
        metre that bring the median within range)."""
    msg = _depth_scale_message(depth, scale=scale, path=path, encoding=encoding, integer=integer)
    return None if msg is None else msg.replace("--depth-scale", flag)


def _depth_scale_message(depth: np.ndarray, *, scale: float, path, encoding: str, integer: bool | None) -> str | None:
    """:func:`depth_scale_warning`'s message, naming --depth-scale."""
    if integer is None:  # (no file: the scale hints)
        integer = path is None or _suffix(path) in INT_SUFFIXES
    d = np.asarray(depth, np.float64)
    obs = d[d > 0]
    if obs.size == 0:
        return None
    med = float(np.median(obs))
    name = Path(path).name if path is not None else "the depth"
    if (med < NEAR_MEDIAN_M and encoding == "linear" and scale >= 4000 and integer
            and 0.5 <= med * scale / 1000.0 <= PLAUSIBLE_MEDIAN_M):  # millimetres read at TUM's or the paper's scale
        return (f"{name}: the median observed depth is {med:.2f} m at {float(scale):g} units per metre, nearer than "
                f"most RGB-D scenes; if the file holds millimetres the median is {med * scale / 1000.0:.2f} m "
                "(--depth-scale 1000)")
    if (encoding == "linear" and scale != 5000 and integer and med > TUM_HINT_MEDIAN_M
            and TUM_MIN_MEDIAN_M <= med * scale / 5000.0 <= PLAUSIBLE_MEDIAN_M):
        stored = np.rint(obs * scale).astype(np.int64)
        # 1/5 in a file of any other scale; SUN RGB-D's multiples of 8 have their own hint below
        if _mostly_multiples(stored, 5) and not _mostly_multiples(stored, 8):
            return (f"{name}: the median observed depth is {med:.2f} m at {float(scale):g} units per metre, but its "
                    "stored values are multiples of 5, as in TUM RGB-D's files (the Kinect's millimetres times 5: "
                    f"5000 units per metre); at 5000 the median is {med * scale / 5000.0:.2f} m "
                    "(--depth-scale 5000)")
    if med <= PLAUSIBLE_MEDIAN_M:
        return None
    if encoding != "linear":  # the encoding fixes the units: a file of another encoding misread
        return (f"{name}: the median observed depth is {med:.1f} m read as {encoding!r}, more than an RGB-D sensor "
                f"measures: is the file in that encoding? A linear 16-bit depth is read with --depth-encoding "
                "linear and its --depth-scale")
    suffix = _suffix(path) if path is not None else ""
    if not integer:  # metres as stored: no scale to fix
        return (f"{name}: the median observed depth is {med:.1f} m, more than an RGB-D sensor measures; a {suffix} "
                "depth file is read as metres: does it hold millimetres? (convert it, or save uint16 mm as PNG "
                "and use --depth-scale 1000)")
    head = (f"{name}: the median observed depth is {med:.1f} m at {float(scale):g} units per metre, more than an "
            f"RGB-D sensor measures")
    stored = np.rint(obs * scale).astype(np.int64)
    if suffix == ".png" and _mostly_multiples(stored, 8):  # 1/8 if linear
        return head + ("; its stored values are multiples of 8, as in SUN RGB-D's bit-rotated PNGs: read it with "
                       "encoding 'sun-rgbd' (--depth-encoding sun-rgbd)")
    if suffix == ".pgm":
        return head + ("; if this is NYU Depth v2's raw Kinect disparity, read it with encoding 'nyu-raw' "
                       "(--depth-encoding nyu-raw)")
    known = {1000.0: "mm", 4000.0: "the paper's files", 5000.0: "TUM"}
    fits = [s for s in known if s > scale and med * scale / s <= PLAUSIBLE_MEDIAN_M]
    if not fits:
        return head + "; check the depth scale (--depth-scale)"
    at = ", ".join(f"{med * scale / s:.2f} m at {s:g} ({known[s]}: --depth-scale {s:g})" for s in fits)
    return head + f"; the median would be {at}"


def stores_integers(path) -> bool:
    """Whether a depth file holds integer units (read with a depth scale) rather than float metres: by its
    suffix, and for NPY by the array's dtype (read from its header only)."""
    if _suffix(path) == ".npy":
        try:
            return bool(np.issubdtype(np.load(path, mmap_mode="r", allow_pickle=False).dtype, np.integer))
        except (OSError, ValueError):
            return False
    return _suffix(path) in INT_SUFFIXES


def write_depth(path, depth: np.ndarray, *, scale: float = 1000.0, clip: bool = False) -> None:
    """Write (H, W) metres (0 = missing), atomically (temporary file, fsync, rename): no partial output.

    PNG/TIFF/PGM store round(scale * m) as uint16; EXR/PFM/NPY store float32 metres.

    Args:
        scale: units per metre of the integer formats, finite > 0.
        clip: integer formats only. False (default): InputError when a depth does not fit (above 65535 /
            scale metres, or positive but rounding to 0 = missing) or is negative/non-finite, naming the range
            and the fix. True: clip to [0, 65535] (depth2depth's and the benchmark's files).
    """
    path = Path(path)
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise InputError(f"depth must be (H, W), got shape {depth.shape}")
    suffix = _suffix(path)
    if suffix not in FLOAT_SUFFIXES + INT_SUFFIXES:
        raise InputError(f"{path}: unknown depth format {suffix!r} (use .png, .pgm, .tif, .exr, .pfm or .npy)")
    if suffix in INT_SUFFIXES:
        scale = check_number(scale, "output depth scale", low=0, low_open=True)
        d = depth.astype(np.float64)
        if clip:
            q = np.clip(np.rint(np.nan_to_num(d, nan=0.0, posinf=0.0, neginf=0.0) * scale), 0, 65535)
        else:
            if not np.all(np.isfinite(d)) or np.any(d < 0):
                raise InputError(f"{path}: depth has non-finite or negative values")
            q = np.rint(d * scale)
            if np.any(q >= 65535):  # (65535 is the 16-bit files' missing marker: a depth stored so reads missing)
                raise InputError(f"{path}: depth up to {float(d.max()):g} m does not fit a 16-bit file at "
                                 f"{scale:g} units per metre (max {65534 / scale:g} m; 65535 means missing): use a "
                                 "smaller scale (--out-scale) or a float format (.npy, .pfm, .exr)")
            if np.any((q == 0) & (d > 0)):
                raise InputError(f"{path}: depths down to {float(d[d > 0].min()):g} m round to 0 (= missing) at "
                                 f"{scale:g} units per metre: use a larger scale (--out-scale) or a float format")
        q = q.astype(np.uint16)
        from PIL import Image

        with temporary_output(path) as tmp:
            Image.fromarray(q).save(tmp, compress_level=PNG_COMPRESSION)
    elif suffix == ".npy":
        with atomic_open(path, "wb") as f:
            np.save(f, depth.astype(np.float32))
    elif suffix == ".pfm":
        write_pfm(path, depth.astype(np.float32))
    else:
        _write_exr(path, depth)


#: zlib level of the PNGs depthfill writes (OpenCV's default): a 640x480 depth PNG in 17-33 ms and a 5-tile
#: panel in 112 ms, against 118-131 / 440-470 ms at PIL's default 6, for files 11% / 24% larger (medians of 7,
#: the 2-core VM beside two training runs; a folder run's outputs idle: docs/usage.md).
PNG_COMPRESSION = 1


def write_uint16_png(path, image: np.ndarray) -> None:
    """Write a (H, W) or (H, W, 3) uint16 array as a 16-bit PNG, atomically."""
    import cv2

    image = np.asarray(image)
    if image.dtype != np.uint16:
        raise InputError(f"expected uint16, got {image.dtype}")
    if image.ndim == 3:
        image = image[..., ::-1]  # cv2 writes BGR order
    with temporary_output(path) as tmp:
        if not cv2.imwrite(str(tmp), np.ascontiguousarray(image), [cv2.IMWRITE_PNG_COMPRESSION, PNG_COMPRESSION]):
            raise InputError(f"{path}: could not write PNG")
