"""Depth-to-color registration: a two-camera rig, warping depth into the color camera, and estimating the rig.

Many RGB-D recordings store the depth camera's image and the color camera's image as they came off the
sensor: two cameras with different intrinsics, a few centimetres apart. 7-Scenes is one (Kinect v1: depth
fx = 585, color fx ≈ 525, baseline ≈ 2.5 cm): pixel (u, v) of the depth image is *not* pixel (u, v) of the
color image; near the image border the two disagree by up to ~30 px at 640x480. A network that reads color
must then be trained and evaluated in the color camera's frame, with the depth registered into it.

Conventions: OpenCV camera frames (x right, y down, z forward), metres, depth is z-depth (H, W) float32
with 0 = missing. ``color_from_depth`` is the (4, 4) rigid transform taking a point in the depth camera's
frame to the color camera's frame.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from .._checks import as_depth
from ..errors import InputError, warn_input
from ..types import Intrinsics, as_intrinsics
from .camera import backproject, fit_intrinsics, scale_intrinsics


#: A rotation whose R Rᵀ is this close to the identity (largest entry) is taken as one printed with few decimals
#: and made orthonormal again (SVD); farther is not a rotation.
ROTATION_TOL = 1e-3
#: Rig baselines (|translation| of color_from_depth): above WARN a note (RGB-D sensors have 2-8 cm), above
#: MAX refused as another unit (millimetres, as OpenCV's stereoCalibrate gives with a board measured in mm).
BASELINE_WARN_M = 0.1
BASELINE_MAX_M = 0.3


def _rigid(T, *, name: str = "color_from_depth") -> np.ndarray:
    """A rigid (4, 4) transform in metres from a 4x4 or a 3x4 [R | t]; a rotation rounded to a few decimals is
    made orthonormal again."""
    try:
        T = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a 4x4 (or 3x4 [R | t]) matrix of numbers, got {T!r}"[:300]) from None
    if T.shape == (3, 4):
        T = np.vstack([T, [0.0, 0.0, 0.0, 1.0]])
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"{name} must be a finite 4x4 (or 3x4 [R | t]) matrix, got shape {T.shape}")
    R = T[:3, :3]
    dev = float(np.max(np.abs(R @ R.T - np.eye(3))))
    if dev > ROTATION_TOL or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise InputError(f"{name} is not a rigid transform: its rotation is {dev:.1e} from orthonormal (at most "
                         f"{ROTATION_TOL:g}), determinant {np.linalg.det(R):.3f} (must be +1), last row "
                         f"{T[3].tolist()} (must be 0 0 0 1)")
    if dev > 1e-9:
        if dev > 1e-6:
            warn_input(f"{name}'s rotation is {dev:.1e} from orthonormal (printed with few decimals?): the nearest "
                       "rotation is used")
        U, _, Vt = np.linalg.svd(R)
        T = T.copy()
        T[:3, :3] = U @ Vt
    return T


def _check_baseline(T: np.ndarray, *, name: str = "color_from_depth") -> None:
    """A rig read from a user's record: a translation beyond an RGB-D sensor's is another unit (InputError above
    BASELINE_MAX_M) or a doubtful one (a warning above BASELINE_WARN_M). Not applied to the rigs calibrate-rig's
    optimiser tries (it judges its fit itself)."""
    t = float(np.linalg.norm(np.asarray(T)[:3, 3]))
    if t > BASELINE_MAX_M:
        raise InputError(f"{name}'s translation is {t:g}: metres expected, and an RGB-D sensor's color and depth "
                         f"cameras are 2-8 cm apart (a Kinect's 0.025); millimetres? divide it by 1000")
    if t > BASELINE_WARN_M:
        warn_input(f"{name}'s translation is {t:.3f} m: more than an RGB-D sensor's 2-8 cm baseline (metres "
                   "expected; centimetres?)")


def _distortion(coeffs, side: str) -> tuple | None:
    """OpenCV distortion coefficients as a tuple of floats (None for none or all zero)."""
    if coeffs is None:
        return None
    try:
        c = np.asarray(coeffs, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        c = np.array([np.nan])
    if c.size not in (4, 5, 8) or not np.all(np.isfinite(c)):
        raise InputError(f"rig {side}_distortion must be 4, 5 or 8 finite OpenCV coefficients "
                         f"(k1, k2, p1, p2[, k3[, k4, k5, k6]]), got {coeffs!r}")
    return None if not np.any(c) else tuple(float(x) for x in c)


def rotation_z(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about the optical (z) axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclasses.dataclass(frozen=True)
class Rig:
    """A depth camera and a color camera rigidly mounted together.

    Attributes:
        depth: intrinsics of the depth camera, with its image size stated.
        color: intrinsics of the color camera, with its image size stated.
        color_from_depth: (4, 4) float64 rigid transform, depth-camera frame -> color-camera frame, metres.
        name: a label for records (e.g. "7scenes").
        common_view: optional (left, top, width, height) box of the color image, pixels, that the depth camera
            sees at every depth from 1 m on (the crop ``make-dataset fuse --crop rig`` uses); None = not stated.
        depth_distortion, color_distortion: optional lens distortion of each camera's recorded image, OpenCV's
            coefficients (k1, k2, p1, p2[, k3[, k4, k5, k6]]), dimensionless (normalised image coordinates, so
            they hold at any image size); None = a pinhole image. With distortion stated,
            :func:`register_depth` undistorts the depth first and registers it into the *undistorted* color
            camera: pair it with :func:`undistort_color` (``read_frame(..., rig=)`` does both), as NYU Depth
            v2's toolbox does.
    """

    depth: Intrinsics
    color: Intrinsics
    color_from_depth: np.ndarray
    name: str = ""
    common_view: tuple | None = None
    depth_distortion: tuple | None = None
    color_distortion: tuple | None = None

    def __post_init__(self) -> None:
        for side in ("depth", "color"):
            K = as_intrinsics(getattr(self, side), name=f"rig {side} intrinsics")
            if not (K.width and K.height):
                raise InputError(f"rig {side} intrinsics must state the image size")
            object.__setattr__(self, side, K)
        object.__setattr__(self, "color_from_depth", _rigid(self.color_from_depth))
        if self.common_view is not None:
            try:
                box = tuple(int(b) for b in self.common_view)
            except (TypeError, ValueError):
                raise InputError(f"rig common_view must be 4 whole numbers (left, top, width, height), got "
                                 f"{self.common_view!r}") from None
            x0, y0, w, h = box if len(box) == 4 else (-1, -1, 0, 0)
            if x0 < 0 or y0 < 0 or w <= 0 or h <= 0 or x0 + w > self.color.width or y0 + h > self.color.height:
                raise InputError(f"rig common_view {self.common_view} is not a box inside the "
                                 f"{self.color.width}x{self.color.height} color image")
            object.__setattr__(self, "common_view", box)
        for side in ("depth", "color"):
            object.__setattr__(self, f"{side}_distortion", _distortion(getattr(self, f"{side}_distortion"), side))

    @property
    def has_distortion(self) -> bool:
        """True when either camera's image is stated to be distorted."""
        return self.depth_distortion is not None or self.color_distortion is not None

    @property
    def is_identity(self) -> bool:
        """True when depth pixel (u, v) already is color pixel (u, v) (a registered sensor)."""
        return (self.depth == self.color and np.allclose(self.color_from_depth, np.eye(4))
                and not self.has_distortion)

    def color_pose(self, depth_cam_to_world: np.ndarray) -> np.ndarray:
        """The color camera's camera-to-world pose, given the depth camera's (both (4, 4), metres)."""
        return np.asarray(depth_cam_to_world, np.float64) @ np.linalg.inv(self.color_from_depth)

    def to_dict(self) -> dict:
        def k(K: Intrinsics) -> dict:
            return {"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy, "width": K.width, "height": K.height}
        out = {"name": self.name, "depth": k(self.depth), "color": k(self.color),
               "color_from_depth": np.round(self.color_from_depth, 9).tolist(),
               "common_view": list(self.common_view) if self.common_view is not None else None}
        for side in ("depth", "color"):
            coeffs = getattr(self, f"{side}_distortion")
            if coeffs is not None:
                out[f"{side}_distortion"] = list(coeffs)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "Rig":
        """A rig from its JSON record (:data:`RIG_KEYS`; docs/registration.md, "Rig JSON"); InputError for a
        record that is not one, or that holds a key of no rig (a misspelt ``colour_distortion`` would drop the
        lens model without a word)."""
        import difflib

        if not isinstance(data, dict):
            raise InputError(f"not a rig record (a JSON object with depth, color, color_from_depth), got "
                             f"{type(data).__name__}")
        unknown = sorted(set(data) - set(RIG_KEYS) - set(RIG_INFO_KEYS))
        near = {k: m[0] for k in unknown if (m := difflib.get_close_matches(k, RIG_KEYS, n=1, cutoff=0.8))}
        if near:  # a misspelt key of a rig: refused (it would be dropped without a word)
            hints = ", ".join(f"{k} (did you mean {m}?)" for k, m in near.items())
            raise InputError(f"rig record: unknown key(s) {hints}; a rig has {', '.join(RIG_KEYS)} "
                             "(docs/registration.md, \"Rig JSON\")")
        if unknown:  # others (a date, a serial number): not read, said
            warn_input(f"rig record: key(s) {', '.join(unknown)} are not read (a rig has {', '.join(RIG_KEYS)})")
        missing = [k for k in ("depth", "color", "color_from_depth") if k not in data]
        if missing:
            raise InputError(f"not a rig record: it lacks {', '.join(missing)} (needs depth, color, color_from_depth)")
        try:
            rig = cls(Intrinsics(**data["depth"]), Intrinsics(**data["color"]), data["color_from_depth"],
                      str(data.get("name", "")), data.get("common_view"), data.get("depth_distortion"),
                      data.get("color_distortion"))
        except TypeError as exc:
            raise InputError(f"rig record: depth and color must be intrinsics (fx, fy, cx, cy, width, height): "
                             f"{exc}") from None
        _check_baseline(rig.color_from_depth)
        return rig


#: The keys of a rig's JSON record.
RIG_KEYS = ("name", "depth", "color", "color_from_depth", "common_view", "depth_distortion", "color_distortion")
#: Keys a record may carry for people and provenance, not read (calibrate-rig writes the last three).
RIG_INFO_KEYS = ("note", "source", "comment", "estimated_from", "frames", "fit")


def identity_rig(intrinsics) -> Rig:
    """The rig of a registered sensor: the same camera for depth and color."""
    K = as_intrinsics(intrinsics)
    return Rig(K, K, np.eye(4), "registered")


def read_rig_json(path) -> Rig:
    """Read a rig written by :func:`write_rig_json` (or ``depthfill calibrate-rig``)."""
    path = Path(path)
    try:
        return Rig.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a JSON rig file ({exc})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def write_rig_json(path, rig: Rig, *, extra: dict | None = None) -> None:
    data = rig.to_dict()
    if extra:
        data.update(extra)
    from ..io.atomic import write_text

    write_text(path, json.dumps(data, indent=1))


def _color_intrinsics_for(rig: Rig, size) -> Intrinsics:
    if size is None:
        return rig.color
    from .._checks import check_pixel_pair

    w, h = check_pixel_pair(size, "size (width, height)")
    return fit_intrinsics(rig.color, w, h, what="the output grid")


_MAPS: dict = {}


def _undistort(image: np.ndarray, K: Intrinsics, coeffs: tuple, *, nearest: bool) -> np.ndarray:
    """``image`` (recorded through a lens with OpenCV ``coeffs``) resampled onto the pinhole camera ``K``."""
    import cv2

    h, w = image.shape[:2]
    key = (K.fx, K.fy, K.cx, K.cy, w, h, coeffs)
    if key not in _MAPS:
        if len(_MAPS) > 8:
            _MAPS.clear()
        _MAPS[key] = cv2.initUndistortRectifyMap(K.K, np.asarray(coeffs, np.float64), None, K.K, (w, h),
                                                 cv2.CV_32FC1)
    m1, m2 = _MAPS[key]
    return cv2.remap(np.ascontiguousarray(image), m1, m2, cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def undistort_color(color, rig: Rig) -> np.ndarray:
    """The color image as the rig's undistorted (pinhole) color camera sees it: what :func:`register_depth`
    registers into when the rig states ``color_distortion``.

    Args:
        color: (H, W, 3) uint8 RGB (or (H, W) gray) as recorded, at the rig's color size or another size of its
            aspect ratio (the intrinsics are rescaled; distortion coefficients hold at any size).
        rig: the :class:`Rig` (or a preset name / JSON path, :func:`load_rig`).

    Returns:
        the same shape and dtype, bilinearly resampled; pixels whose lens ray leaves the recorded image are 0.
        The input itself where the rig states no color distortion.
    """
    rig = load_rig(rig)
    img = np.asarray(color)
    if rig.color_distortion is None:
        return img
    K = fit_intrinsics(rig.color, img.shape[1], img.shape[0], what="the color image")
    return _undistort(img, K, rig.color_distortion, nearest=False)


def undistort_depth(depth, rig: Rig) -> np.ndarray:
    """The depth image as the rig's undistorted (pinhole) depth camera sees it (nearest neighbour: depths are
    never blended across an edge; 0 = missing stays 0).

    Args:
        depth: (H_d, W_d) float32 metres, 0 = missing, at the rig's depth image size.
        rig: the :class:`Rig` (or a preset name / JSON path).

    Returns:
        (H_d, W_d) float32 metres, 0 = missing; the input itself where the rig states no depth distortion.
    """
    rig = load_rig(rig)
    d = as_depth(depth)
    if rig.depth_distortion is None:
        return d
    rig.depth.check_image(d.shape, name="depth")
    return _undistort(d.astype(np.float32, copy=False), rig.depth, rig.depth_distortion, nearest=True)


def _opencv_register():
    """OpenCV's registerDepth (cv2.registerDepth in OpenCV 5, cv2.rgbd.registerDepth in 4.x contrib), or None."""
    try:
        import cv2
    except ImportError:  # pragma: no cover - OpenCV is a dependency
        return None
    fn = getattr(cv2, "registerDepth", None)
    return fn if fn is not None else getattr(getattr(cv2, "rgbd", None), "registerDepth", None)


def _all_in_front(depth: np.ndarray, rig: Rig) -> bool:
    """Whether every observed pixel of ``depth`` lands in front of the color camera (z > 1e-6 there).

    A depth pixel (u, v) at z lands at z' = z * f(u, v) + t_z with f affine in (u, v), so the image's corners
    bound f, and the nearest and farthest observed depths bound z'."""
    valid = depth[depth > 0]
    if valid.size == 0:
        return True
    K, T = rig.depth, rig.color_from_depth
    H, W = depth.shape
    f = [T[2, 0] * (u - K.cx) / K.fx + T[2, 1] * (v - K.cy) / K.fy + T[2, 2]
         for u in (0.0, W - 1.0) for v in (0.0, H - 1.0)]
    lo = min(float(z) * fi for z in (valid.min(), valid.max()) for fi in f)
    return lo + float(T[2, 3]) > 1e-6


def register_depth(depth, rig: Rig, *, size: tuple[int, int] | None = None, backend: str = "auto") -> np.ndarray:
    """Warp a depth image of the rig's depth camera into its color camera (forward warp with a z-buffer).

    Each observed depth pixel is back-projected, moved into the color camera and splatted to the nearest
    color pixel; where several land on one pixel the nearest surface wins. Color pixels that no depth pixel
    reaches (outside the depth camera's view, behind foreground edges: parallax shadows, or between
    samples) stay missing: nothing is invented. Into a grid finer than the depth camera's (zoom > 1), a far
    surface's samples that land in the gaps between a near surface's are dropped (:func:`drop_show_through`).

    Args:
        depth: (H_d, W_d) float32 metres, 0 = missing, at the rig's depth image size.
        rig: the :class:`Rig`.
        size: (width, height) of the output grid; default the rig's color image size. The color
            intrinsics are rescaled with :func:`fit_intrinsics` (another aspect ratio is an InputError).
        backend: "opencv" (OpenCV's registerDepth without dilation: the same rule, 3.3x faster: 7.7 vs 25.2 ms
            at 640x480), "numpy", or "auto" (OpenCV where its registerDepth exists, i.e. the contrib build
            depthfill depends on, no observed point can land behind the color camera, which OpenCV
            would splat with a negative depth, and the output grid is at least the depth image's width and
            height, below which OpenCV's function overruns a buffer; "opencv" is otherwise an InputError).
            On 20 real 7-Scenes frames with the bundled rig the two keep the same pixels but for at most 1 of
            ~224,000 per frame and give the same depths but for at most 5 (ties between two surfaces at a
            pixel's edge, decided by float32 vs float64 rounding; ``benchmarks/bench_register.py``,
            benchmarks/results/register.md).

    Returns:
        (H_c, W_c) float32 z-depth in the color camera's frame, metres, 0 = missing. Where the rig states lens
        distortion, the depth is undistorted first (:func:`undistort_depth`) and the result is in the
        *undistorted* color camera (:func:`undistort_color` gives the color image that goes with it).
    """
    if backend not in ("auto", "opencv", "numpy"):
        raise InputError(f"backend must be 'auto', 'opencv' or 'numpy', got {backend!r}")
    rig = load_rig(rig)  # (a bundled rig's name or a JSON path too, as undistort_color takes)
    d = as_depth(depth)
    rig.depth.check_image(d.shape, name="depth")
    d = undistort_depth(d, rig)
    Kc = _color_intrinsics_for(rig, size)
    W, H = Kc.width, Kc.height
    if rig.is_identity and (W, H) == (d.shape[1], d.shape[0]):
        return d.astype(np.float32)
    zoom = min(Kc.fx / rig.depth.fx, Kc.fy / rig.depth.fy)
    if zoom > 1.5:
        from ..errors import warn_input

        warn_input(f"registering the depth into a {W}x{H} grid at {zoom:.1f}x the depth camera's focal length: one "
                   "depth sample per output pixel or fewer, so most of its pixels get none (holes that are not the "
                   "sensor's); complete at about the depth camera's resolution: resize=True in read_frame (the "
                   "command's --resize) registers there and resamples the color to it")
    T = rig.color_from_depth
    fn = _opencv_register() if backend != "numpy" else None
    if backend == "opencv" and fn is None:
        raise InputError("backend='opencv' needs OpenCV's registerDepth (opencv-contrib-python-headless)")
    # OpenCV's registerDepth sizes a depth-sized buffer by the output grid (opencv_contrib issue 3761): an output
    # narrower or shorter than the depth image overruns it (a segfault or heap corruption), so it is not used there
    fits = W >= d.shape[1] and H >= d.shape[0]
    if backend == "opencv" and not fits:
        raise InputError(f"backend='opencv': OpenCV's registerDepth overruns memory when the output grid ({W}x{H}) is "
                         f"smaller than the depth image ({d.shape[1]}x{d.shape[0]}); use backend='auto' or 'numpy'")
    in_front = fn is None or not fits or _all_in_front(d, rig)  # OpenCV would splat points behind the camera too
    if backend == "opencv" and not in_front:
        raise InputError("backend='opencv': some depth pixels land behind the color camera, which OpenCV's "
                         "registerDepth does not drop; use backend='auto' or 'numpy'")
    use_opencv = fn is not None and fits and in_front

    def warp(dd: np.ndarray) -> np.ndarray:
        """Forward-warp the (undistorted) depth ``dd`` into the (W, H) color grid, nearest surface winning."""
        if use_opencv:
            o = fn(rig.depth.K, Kc.K, None, np.ascontiguousarray(T, dtype=np.float64),
                   np.ascontiguousarray(dd, dtype=np.float32), (W, H))
            o = np.asarray(o, dtype=np.float32)
            o[~np.isfinite(o) | (o < 0)] = 0.0
            return o
        v, u = np.nonzero(dd > 0)
        pts = backproject(dd, rig.depth)[v, u].astype(np.float64)
        pc = pts @ T[:3, :3].T + T[:3, 3]
        z = pc[:, 2]
        front = z > 1e-6
        pc, z = pc[front], z[front]
        uc = np.rint(Kc.fx * pc[:, 0] / z + Kc.cx).astype(np.int64)
        vc = np.rint(Kc.fy * pc[:, 1] / z + Kc.cy).astype(np.int64)
        inside = (uc >= 0) & (uc < W) & (vc >= 0) & (vc < H)
        idx, z = vc[inside] * W + uc[inside], z[inside]
        o = np.full(H * W, np.inf)
        np.minimum.at(o, idx, z)
        o[~np.isfinite(o)] = 0.0
        return o.reshape(H, W).astype(np.float32)

    out = warp(d)
    if zoom <= 1.0:  # no gaps between the samples of a surface
        return out
    # into a finer grid: a far sample in a gap of a near surface is dropped, unless it was a gap of its own in
    # the depth image already (a real one-pixel opening: a wall between two chair slats), which is kept
    slits = np.where(_nearer_on_both_sides(d), d, 0).astype(np.float32)
    if not slits.any():
        return drop_show_through(out)
    src = warp(slits)
    return drop_show_through(out, keep=(src > 0) & (np.abs(src - out) <= 1e-6 * np.maximum(out, 1.0)))


def _nearer_on_both_sides(d: np.ndarray, rel: float | None = None) -> np.ndarray:
    """Pixels of ``d`` (metres, 0 = missing) with a sample more than ``rel`` nearer on both of their sides (left and
    right, or above and below)."""
    rel = SHOW_THROUGH_REL if rel is None else rel
    pad = np.pad(d, 1)
    limit = d * np.float32(1.0 - rel)

    def nearer(n):
        return (n > 0) & (n < limit)

    return (d > 0) & ((nearer(pad[1:-1, :-2]) & nearer(pad[1:-1, 2:]))
                      | (nearer(pad[:-2, 1:-1]) & nearer(pad[2:, 1:-1])))


#: A registered pixel with a nearer surface on both sides of it (left and right, or above and below) by more
#: than this fraction is a far surface seen through a gap between a near surface's samples.
SHOW_THROUGH_REL = 0.05


def drop_show_through(depth: np.ndarray, *, rel: float = SHOW_THROUGH_REL,
                      keep: np.ndarray | None = None) -> np.ndarray:
    """Remove the far surface seen through the gaps of a nearer one after a forward warp into a finer grid.

    Splatting one sample per depth pixel into a color camera of a longer focal length (zoom > 1) leaves 1-pixel
    gaps between a near surface's samples, and the points of the surface behind it that the depth camera saw
    beside the near one land in them: "observed" far depth inside the near surface, against the z-buffer's
    nearest-surface-wins rule. Such a pixel has a nearer sample on both of its sides (left and right, or above
    and below); at an occluding edge the nearer samples are on one side only, so edges are kept.

    Args:
        depth: (H, W) float32 metres, 0 = missing (a registered depth).
        rel: relative depth margin (default :data:`SHOW_THROUGH_REL`).
        keep: (H, W) bool, pixels never dropped (:func:`register_depth` passes the samples that were such a gap in
            the depth image itself: a real opening, not a splatting gap).

    Returns:
        (H, W) float32 metres, those pixels set to 0 (missing: the solve fills them from the near surface).
    """
    d = np.asarray(depth, np.float32)
    through = _nearer_on_both_sides(d, rel)
    if keep is not None:
        through &= ~np.asarray(keep, bool)
    if not through.any():
        return d
    out = d.copy()
    out[through] = 0.0
    return out


def in_depth_view(depth, rig: Rig, *, size: tuple[int, int] | None = None) -> np.ndarray:
    """Which color pixels the depth camera could see: the pixel's 3D point (from ``depth``, in the color
    camera) projects inside the depth image, in front of it.

    Args:
        depth: (H_c, W_c) float32 z-depth in the color camera, metres (e.g. the completed depth), 0 = unknown.
        rig: the :class:`Rig`.
        size: (width, height) of ``depth`` when it is not the rig's color image size.

    Returns:
        (H_c, W_c) bool; False where ``depth`` is 0. Raw holes outside this mask are not sensor failures
        but the edge of the depth camera's narrower view.
    """
    d = as_depth(depth)
    Kc = _color_intrinsics_for(rig, size if size is not None else (d.shape[1], d.shape[0]))
    Kc.check_image(d.shape, name="depth")
    pts = backproject(d, Kc).reshape(-1, 3).astype(np.float64)
    Tinv = np.linalg.inv(rig.color_from_depth)
    p = pts @ Tinv[:3, :3].T + Tinv[:3, 3]
    Kd = rig.depth
    with np.errstate(divide="ignore", invalid="ignore"):
        u = Kd.fx * p[:, 0] / p[:, 2] + Kd.cx
        v = Kd.fy * p[:, 1] / p[:, 2] + Kd.cy
    ok = (p[:, 2] > 1e-6) & (u >= -0.5) & (u < Kd.width - 0.5) & (v >= -0.5) & (v < Kd.height - 0.5)
    return (ok & (d.reshape(-1) > 0)).reshape(d.shape)


def common_view_box(rig: Rig, *, depths=(1.0, 1.5, 2.0, 3.0, 5.0, 10.0)) -> tuple[int, int, int, int]:
    """The largest box of the color image's aspect ratio that the depth camera sees at every one of ``depths``
    (metres; a plane at each): (left, top, width, height) in color pixels, the one nearest the image's centre
    among the largest; what a rig's ``common_view`` states (``make-dataset fuse --crop rig``). For the bundled
    7scenes rig: (33, 30, 560, 420), against the (32, 28, 560, 420) it states.

    InputError when the depth camera sees no such box (a rig that does not look where the color camera does)."""
    W, H = rig.color.width, rig.color.height
    seen = np.ones((H, W), bool)
    for z in depths:
        seen &= in_depth_view(np.full((H, W), float(z), np.float32), rig)
    S = np.zeros((H + 1, W + 1), np.int64)  # summed-area table: a box is inside when it sums to its area
    S[1:, 1:] = np.cumsum(np.cumsum(seen, 0), 1)
    best, lo, hi = None, 1, H
    while lo <= hi:
        h = (lo + hi) // 2
        w = int(round(h * W / H))
        if not 1 <= w <= W:
            hi = h - 1
            continue
        inside = (S[h:, w:] - S[:-h, w:] - S[h:, :-w] + S[:-h, :-w]) == h * w
        if inside.any():
            ys, xs = np.nonzero(inside)
            k = int(np.argmin((ys - (H - h) / 2) ** 2 + (xs - (W - w) / 2) ** 2))
            best, lo = (int(xs[k]), int(ys[k]), w, h), h + 1
        else:
            hi = h - 1
    if best is None:
        raise InputError(f"rig {rig.name or '(unnamed)'!r}: its depth camera sees no part of the color image at "
                         f"{', '.join(f'{z:g}' for z in depths)} m")
    return best


# ------------------------------------------------------------------------------------------ estimation


def _depth_edges(d: np.ndarray, *, rel_jump: float = 0.05):
    """Pixels on the near side of depth discontinuities: (u, v, z) float arrays."""
    us, vs, zs = [], [], []
    for axis in (1, 0):
        a = d[:, :-1] if axis == 1 else d[:-1]
        b = d[:, 1:] if axis == 1 else d[1:]
        m = (a > 0) & (b > 0) & (np.abs(a - b) > rel_jump * np.minimum(a, b))
        v, u = np.nonzero(m)
        near_second = b[v, u] < a[v, u]
        if axis == 1:
            u = u + near_second
        else:
            v = v + near_second
        us.append(u)
        vs.append(v)
        zs.append(np.minimum(a[m], b[m]))
    return (np.concatenate(us).astype(np.float64), np.concatenate(vs).astype(np.float64),
            np.concatenate(zs).astype(np.float64))


def _edge_strength(color: np.ndarray) -> np.ndarray:
    import cv2

    g = np.asarray(color)
    if g.ndim == 3:
        g = cv2.cvtColor(np.ascontiguousarray(g[..., :3]), cv2.COLOR_RGB2GRAY)
    g = cv2.GaussianBlur(g.astype(np.float32), (0, 0), 1.0)
    mag = np.hypot(cv2.Sobel(g, cv2.CV_32F, 1, 0), cv2.Sobel(g, cv2.CV_32F, 0, 1))
    return mag / max(float(mag.mean()), 1e-6)


def _rig_from_params(p, depth_K: Intrinsics, color_size, name: str) -> Rig:
    fx, fy, cx, cy, tx, ty, rz = (float(x) for x in p)
    T = np.eye(4)
    T[:3, :3] = rotation_z(rz)
    T[:3, 3] = (tx, ty, 0.0)
    return Rig(depth_K, Intrinsics(fx, fy, cx, cy, int(color_size[0]), int(color_size[1])), T, name)


def edge_alignment_score(rig: Rig, frames) -> float:
    """Mean color-gradient strength (relative to each image's mean) at the color pixels where the depth
    discontinuities of ``frames`` land through ``rig``; higher is better aligned. ``frames``: iterable of
    (color (H_c, W_c[, 3]) uint8, depth (H_d, W_d) float32 metres)."""
    return -_objective_from(list(_prepare(frames)), rig)


def rig_alignment_warning(rig: Rig, frames) -> str | None:
    """A one-line warning when ``rig`` aligns the frames' depth edges with their color edges worse than no
    registration does (:func:`edge_alignment_score` over all of them): a sequence registered already (TUM's),
    another sensor's rig, or color_from_depth given the wrong way round. None when it aligns better, or the frames
    cannot tell (color and depth of different sizes, no depth edges). Measured with the bundled 7scenes rig: on
    7-Scenes frames 1.4-3.7x better than none, on TUM fr1 (registered) worse in 4 of 6 frames: use a few frames.

    Args:
        rig: the :class:`Rig`.
        frames: (color (H, W, 3) uint8 RGB, depth (H, W) float32 metres) pairs as recorded (not registered).
    """
    pairs = [(np.asarray(c), as_depth(d)) for c, d in frames]
    pairs = [(c, d) for c, d in pairs
             if c.shape[:2] == d.shape and (d.shape[1], d.shape[0]) == (rig.depth.width, rig.depth.height)]
    if not pairs:
        return None
    try:
        with_rig = edge_alignment_score(rig, pairs)
        without = edge_alignment_score(identity_rig(rig.depth), pairs)
    except (InputError, ValueError, ZeroDivisionError):
        return None
    if not (np.isfinite(with_rig) and np.isfinite(without) and without > 0) or with_rig >= without:
        return None
    return (f"rig {rig.name or '(unnamed)'} aligns the depth edges of {len(pairs)} frame(s) with their color edges "
            f"worse than no registration ({with_rig:.2f} vs {without:.2f}): a sequence registered already (complete "
            "it without --rig / rig=), another sensor's rig, or color_from_depth inverted (depth -> color, metres)?")


def _prepare(frames):
    for color, depth in frames:
        u, v, z = _depth_edges(as_depth(depth))
        yield _edge_strength(color), u, v, z


def _objective_from(prepared, rig: Rig) -> float:
    from scipy.ndimage import map_coordinates

    Kd, Kc, T = rig.depth, rig.color, rig.color_from_depth
    total, count = 0.0, 0
    for g, u, v, z in prepared:
        p = np.stack([(u - Kd.cx) / Kd.fx * z, (v - Kd.cy) / Kd.fy * z, z], 1) @ T[:3, :3].T + T[:3, 3]
        uc = Kc.fx * p[:, 0] / p[:, 2] + Kc.cx
        vc = Kc.fy * p[:, 1] / p[:, 2] + Kc.cy
        val = map_coordinates(g, [vc, uc], order=1, mode="constant", cval=np.nan)
        ok = np.isfinite(val)
        total += float(val[ok].sum())
        count += int(ok.sum())
    return -total / max(count, 1)


def estimate_rig(frames, depth_intrinsics, *, color_size: tuple[int, int], initial: Rig | None = None,
                 name: str = "estimated") -> tuple[Rig, dict]:
    """Estimate the color camera of a depth/color pair from the data: its intrinsics (fx, fy, cx, cy), an
    x/y baseline and a roll about the optical axis, by maximising the alignment of depth discontinuities
    with color edges (every occluding contour is a color edge; the reverse need not hold).

    Args:
        frames: iterable of (color (H_c, W_c, 3) uint8, depth (H_d, W_d) float32 metres, 0 = missing); a
            few tens of frames from different viewpoints.
        depth_intrinsics: the depth camera's intrinsics (with its image size).
        color_size: (width, height) of the color images, pixels.
        initial: starting rig; default the depth intrinsics rescaled to the color size, no baseline.
        name: stored in the returned rig.

    Returns:
        (rig, info) with info = {"score_initial", "score", "score_identity", "iterations"} (the edge
        alignment score of :func:`edge_alignment_score`, higher is better).
    """
    from scipy.optimize import minimize

    Kd = as_intrinsics(depth_intrinsics)
    if not (Kd.width and Kd.height):
        raise InputError("estimate_rig needs depth intrinsics with the image size stated")
    prepared = list(_prepare(frames))
    if not prepared:
        raise InputError("estimate_rig needs at least one (color, depth) frame")
    W, H = int(color_size[0]), int(color_size[1])
    base = initial if initial is not None else Rig(Kd, scale_intrinsics(Kd, W, H), np.eye(4), name)
    T0 = base.color_from_depth
    p0 = np.array([base.color.fx, base.color.fy, base.color.cx, base.color.cy, T0[0, 3], T0[1, 3],
                   np.arctan2(T0[1, 0], T0[0, 0])])
    # Powell on scaled parameters: 1 unit = 1 px (intrinsics), 1 cm (baseline), 0.01 rad (roll).
    scale = np.array([1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 0.01])

    def f(q):
        return _objective_from(prepared, _rig_from_params(p0 + q * scale, Kd, (W, H), name))

    res = minimize(f, np.zeros(7), method="Powell", options={"xtol": 1e-2, "ftol": 1e-5, "maxiter": 4000})
    rig = _rig_from_params(p0 + res.x * scale, Kd, (W, H), name)
    score_initial = -f(np.zeros(7))
    score_identity = score_initial if initial is None else -_objective_from(  # the default start is identity
        prepared, Rig(Kd, scale_intrinsics(Kd, W, H), np.eye(4)))
    info = {"score_initial": score_initial, "score": -float(res.fun), "score_identity": score_identity,
            "iterations": int(res.nit), "frames": len(prepared)}
    return rig, info


# ---------------------------------------------------------------------------------------------- presets
def _preset_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "assets" / "rigs"


def rig_presets() -> tuple[str, ...]:
    """Names of the bundled rigs (depthfill/assets/rigs/NAME.json)."""
    return tuple(sorted(p.stem for p in _preset_dir().glob("*.json")))


def load_rig(spec) -> Rig:
    """A :class:`Rig` from a bundled preset name (see :func:`rig_presets`), a JSON path, its record (a dict), or a
    Rig."""
    if isinstance(spec, Rig):
        return spec
    if isinstance(spec, dict):
        return Rig.from_dict(spec)
    if not isinstance(spec, (str, Path)):
        raise InputError(f"rig must be a bundled rig's name, a rig JSON path, a dict or a Rig, got "
                         f"{type(spec).__name__}")
    text = str(spec)
    preset = _preset_dir() / f"{text}.json"
    if "/" not in text and not text.endswith(".json"):
        if not preset.is_file():
            raise InputError(f"unknown rig {text!r}; bundled rigs: {', '.join(rig_presets()) or 'none'} "
                             "(or give a rig JSON written by `depthfill calibrate-rig`)")
        return read_rig_json(preset)
    return read_rig_json(text)


def common_view_crop(rig) -> tuple[int, int, int, int]:
    """The crop box that keeps the rig's common view: ``(left, top, width, height)`` of the color image, pixels,
    that the depth camera sees at every depth from 1 m on (``make-dataset fuse --crop rig``).

    Args:
        rig: a :class:`Rig`, a bundled preset name or a rig JSON path (:func:`load_rig`).

    InputError where the rig states no common view.
    """
    rig = load_rig(rig)
    if rig.common_view is None:
        raise InputError(f"rig {rig.name or '(unnamed)'!r} states no common_view box: give the crop as "
                         "LEFT,TOP,WIDTH,HEIGHT")
    return rig.common_view
