"""Training data: frame sources, augmentation and batches.

A *frame* is a dict of numpy arrays:
    color (H, W, 3) uint8 RGB; raw_depth (H, W) float32 metres, 0 = missing (the sensor's);
    depth (H, W) float32 metres, completed/rendered depth, 0 = none; normals (H, W, 3) float32 OpenCV frame,
    0 = invalid; boundaries (H, W) uint8 0/1/2; intrinsics (Intrinsics).

Sources: ``dataset`` (a folder in the on-disk format of depthfill.data.format, read through an adapter so the
training code does not depend on the reader's key names) and ``toy`` (procedural scenes, depthfill.train.toy).
"""
from __future__ import annotations

import numpy as np
import torch

from ..errors import InputError
from ..geometry import normals_from_depth, resize_with_intrinsics
from .toy import ToyFrames


class DatasetFrames:
    """Frames of one split of a dataset folder (manifest.json + per-kind image folders)."""

    def __init__(self, path, split: str | None = None, *, first: int | None = None, last: int | None = None,
                 upright=None) -> None:
        """``upright``: the world's up axis ("z" for TUM, or a 3-vector; None = frames as recorded): every frame
        is turned upright first (:func:`depthfill.data.augment.roll` by the roll of its manifest pose about the
        optical axis, :func:`depthfill.geometry.camera_roll_deg`), so that a network trained on it sees gravity
        pointing down the image; an InputError names the frames without a pose."""
        from ..data.format import read_manifest  # the dataset package is optional for the model

        self.path = path
        m = read_manifest(path)
        self.manifest = m
        self.color_ext = m.get("color_ext", "jpg")
        from ..types import as_intrinsics

        self.intrinsics = as_intrinsics(m["intrinsics"])
        samples = m["samples"]
        names = [s["name"] for s in samples if split is None or s.get("split") == split]
        self.names = names[first:last]
        if not self.names:
            have = sorted({s.get("split") for s in samples} - {None})
            raise InputError(f"dataset {path}: no samples in split {split!r} (splits: {', '.join(have) or 'none'}; "
                             "make-dataset fuse --val-frames makes a val split)")
        self.rolls: dict[str, float] | None = None
        if upright is not None:
            from ..geometry import camera_roll_deg, up_vector

            up = up_vector(upright)
            poses = {s["name"]: s.get("pose") for s in samples}
            missing = [n for n in self.names if poses.get(n) is None]
            if missing:
                raise InputError(f"dataset {path}: upright needs a pose per frame; {len(missing)} frames have none "
                                 f"(first: {missing[0]})")
            self.rolls = {n: camera_roll_deg(np.asarray(poses[n], np.float64), up) for n in self.names}

    def __len__(self) -> int:
        return len(self.names)

    def __getitem__(self, i: int) -> dict:
        from ..data.format import read_sample

        s = read_sample(self.path, self.names[i], color_ext=self.color_ext)
        f = {"color": s["color"], "raw_depth": s["depth_raw"], "depth": s["depth"], "normals": s["normals"],
             "boundaries": s["boundary"], "intrinsics": self.intrinsics, "name": self.names[i]}
        if self.rolls is not None:
            from ..data.augment import roll

            f, _ = roll(f, None, self.rolls[self.names[i]])
        return f


def open_source(spec: dict):
    """A frame sequence from a config entry: {kind: dataset, path, split[, first, last, upright]} (``upright``:
    the world's up axis, every frame turned upright by its pose: :class:`DatasetFrames`) or
    {kind: toy, n[, seed, height, width]}."""
    spec = dict(spec)
    kind = spec.pop("kind", "dataset")
    if kind == "dataset":
        if "path" not in spec:
            raise InputError("a dataset source needs a path")
        return DatasetFrames(spec["path"], spec.get("split"), first=spec.get("first"), last=spec.get("last"),
                             upright=spec.get("upright"))
    if kind == "toy":
        return ToyFrames(spec.get("n", 8), seed=spec.get("seed", 0), height=spec.get("height", 64),
                         width=spec.get("width", 80))
    raise InputError(f"unknown data source kind {kind!r} (dataset or toy)")


def prepare_frame(frame: dict, *, size=None, normal_target: str = "rendered", raw_normals: bool = False) -> dict:
    """Resize a frame to ``size`` = (height, width) (color bilinear; depth, normals, labels nearest) and choose
    the normal target: "rendered" (the frame's normals) or "raw" (normals of the raw depth, valid only where
    it exists). ``raw_normals``: also keep the raw depth's normals as the "color+rawnormals" network sees them
    (``raw_normals`` (H, W, 3), 0 = none). Returns a compact copy (normals in float16)."""
    f = dict(frame)
    K = f.get("intrinsics")
    if size is not None and tuple(f["color"].shape[:2]) != tuple(size):
        h, w = size
        new = {}
        for key, interp in (("color", "bilinear"), ("raw_depth", "nearest"), ("depth", "nearest"),
                            ("normals", "nearest"), ("boundaries", "nearest")):
            new[key], K2 = resize_with_intrinsics(f[key], K, (w, h), interpolation=interp)
        f.update(new)
        f["intrinsics"] = K2
    if normal_target == "raw":
        f["normals"] = normals_from_depth(f["raw_depth"], f["intrinsics"])
    elif normal_target != "rendered":
        raise InputError(f"normal_target must be 'rendered' or 'raw', got {normal_target!r}")
    out = {"color": np.ascontiguousarray(f["color"]), "raw_depth": f["raw_depth"].astype(np.float32),
           "depth": f["depth"].astype(np.float32), "normals": f["normals"].astype(np.float16),
           "boundaries": f["boundaries"].astype(np.uint8)}
    if raw_normals:
        from ..model.encoding import raw_normal_input

        out["raw_normals"] = raw_normal_input(out["raw_depth"], f["intrinsics"],
                                              out["raw_depth"].shape).astype(np.float16)
    return out


def augment(f: dict, rng: np.random.Generator, *, flip: bool = True, color_jitter: float = 0.0,
            crop=None, photometric: float = 0.0, roll: float = 0.0, hue: float = 0.0) -> dict:
    """A prepared frame augmented by :func:`depthfill.data.augment.augment` (the one augmentation of training
    and of DepthCompletionDataset): with ``roll`` = R > 0 degrees half of the frames rolled about the optical
    axis by an angle uniform in [-R, R] (images, targets and normals alike); then a random crop (to ``crop`` =
    (h, w)), a left-right flip with probability 0.5 where ``flip`` (the x of normals and raw normals negated),
    color jitter (brightness, contrast, saturation, each by a factor in [1 - a, 1 + a]), with probability ``hue``
    the hues rotated by a random angle and, with ``photometric`` = p > 0, another camera's look. Only the color
    changes with the last three. An augmentation
    that is off draws no random number (older configs draw the same augmentations as before). The frame's
    ``intrinsics``, where it has them, follow the crop and the flip."""
    from ..data import augment as aug

    K = f.get("intrinsics")
    sample = {k: v for k, v in f.items() if k != "intrinsics"}
    out, K = aug.augment(sample, K, rng, roll_deg=roll, crop_size=None if crop is None else (crop[1], crop[0]),
                         hflip_p=0.5 if flip else 0.0, jitter=color_jitter, photometric_strength=photometric,
                         hue_p=hue)
    if K is not None:
        out["intrinsics"] = K
    return out


def collate(frames: list[dict], *, inputs: str = "color") -> dict:
    """Stack frames into a batch of tensors: input (B, C, H, W), normals (B, 3, H, W), boundaries (B, H, W)
    int64, raw_depth and depth (B, H, W), target_valid (depth > 0) and normal_valid (normal non-zero) bool."""
    from ..model.encoding import encode_input

    x = np.stack([encode_input(f["color"], f["raw_depth"], inputs=inputs, raw_normals=f.get("raw_normals"))
                  for f in frames])
    normals = np.stack([np.moveaxis(f["normals"].astype(np.float32), 2, 0) for f in frames])
    depth = np.stack([f["depth"] for f in frames])
    return {"input": torch.from_numpy(x), "normals": torch.from_numpy(normals),
            "boundaries": torch.from_numpy(np.stack([f["boundaries"] for f in frames]).astype(np.int64)),
            "raw_depth": torch.from_numpy(np.stack([f["raw_depth"] for f in frames])),
            "depth": torch.from_numpy(depth), "target_valid": torch.from_numpy(depth > 0),
            "normal_valid": torch.from_numpy(np.abs(normals).sum(1) > 0)}


class FramePool:
    """The training frames of several sources, prepared (and cached in memory when ``cache``)."""

    def __init__(self, sources: list, *, size=None, normal_target: str = "rendered", cache: bool = True,
                 raw_normals: bool = False) -> None:
        self.sources = sources
        self.index = [(s, i) for s in range(len(sources)) for i in range(len(sources[s]))]
        if not self.index:
            raise InputError("no training frames")
        self.size, self.normal_target, self.cache = size, normal_target, cache
        self.raw_normals = raw_normals
        self._cache: dict[int, dict] = {}

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, k: int) -> dict:
        if k in self._cache:
            return self._cache[k]
        s, i = self.index[k]
        f = prepare_frame(self.sources[s][i], size=self.size, normal_target=self.normal_target,
                          raw_normals=self.raw_normals)
        if self.cache:
            self._cache[k] = f
        return f


class BatchSampler:
    """Endless random batches (epochs of shuffled frames), reproducible from a seed and resumable by step."""

    def __init__(self, pool: FramePool, *, batch_size: int, seed: int, inputs: str = "color", flip: bool = True,
                 color_jitter: float = 0.0, crop=None, photometric: float = 0.0, roll: float = 0.0,
                 hue: float = 0.0) -> None:
        self.pool, self.batch_size, self.seed, self.inputs = pool, int(batch_size), int(seed), inputs
        from ..data.augment import check_strengths

        try:
            check_strengths(color_jitter=color_jitter, photometric=photometric, roll=roll, hue=hue)
        except InputError as e:
            raise InputError(f"data.{e}") from None
        self.flip, self.color_jitter, self.crop = flip, float(color_jitter), crop
        self.photometric, self.roll, self.hue = float(photometric), float(roll), float(hue)

    def batch(self, step: int, part: tuple[int, int] | None = None) -> dict:
        """The batch for training step ``step`` (a pure function of seed and step, so resume is exact).

        ``part`` = (r, n): only the r-th of n contiguous slices of that batch (data-parallel rank r of n;
        batch_size a multiple of n); the slices of all ranks together are the whole batch, augmentations
        included."""
        n = len(self.pool)
        per_epoch = max(1, n // self.batch_size) if n >= self.batch_size else 1
        epoch, j = divmod(step, per_epoch)
        order = np.random.default_rng([self.seed, epoch]).permutation(n)
        if n >= self.batch_size:
            ids = order[j * self.batch_size:(j + 1) * self.batch_size]
        else:
            ids = np.resize(order, self.batch_size)
        rng = np.random.default_rng([self.seed, 7919, step])
        frames = [augment(self.pool[int(k)], rng, flip=self.flip, color_jitter=self.color_jitter, crop=self.crop,
                          photometric=self.photometric, roll=self.roll, hue=self.hue) for k in ids]
        if part is not None:
            r, n = part
            b = self.batch_size // n
            frames = frames[r * b:(r + 1) * b]
        return collate(frames, inputs=self.inputs)
