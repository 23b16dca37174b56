"""A ``torch.utils.data.Dataset``-style reader of depthfill datasets (``make-dataset`` output).

torch is imported only when tensors are produced (``as_tensors=True``, the default); with
``as_tensors=False`` items are numpy arrays and nothing imports torch.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .._checks import check_pixel_pair
from ..errors import InputError
from ..types import Intrinsics, as_intrinsics
from . import augment as aug
from .format import read_manifest, read_sample


class DepthCompletionDataset:
    """Samples of one split of a dataset folder, optionally resized and augmented.

    Args:
        root: dataset folder (with manifest.json).
        split: "train", "val", ... or None for all samples.
        size: (width, height) to resize every sample to (intrinsics follow), or None to keep it.
        hflip: probability of a left-right flip (normals' x negated, cx mirrored).
        crop: (width, height) random crop after resizing, or None.
        color_jitter: strength of brightness / contrast / saturation jitter in [0, 1) (0 = none).
        photometric: strength in [0, 1) of another camera's look (per-channel gains, gamma, blur, noise,
            JPEG: :func:`depthfill.data.augment.photometric`; 0 = none).
        roll: R in [0, 180] degrees: half the samples rolled about the optical axis by an angle uniform in
            [-R, R] (:func:`depthfill.data.augment.roll`; 0 = none).
        hue: probability in [0, 1] of the colours turned about the grey axis by an angle uniform in
            [-180, 180] degrees (:func:`depthfill.data.augment.hue_rotate`; 0 = none).
        The augmentations are those of training (:func:`depthfill.data.augment.augment`: roll, crop, flip,
        jitter, hue, photometric, in that order).
        seed: augmentation seed; item i of epoch e uses ``default_rng([seed, e, i])`` (call :meth:`set_epoch`).
        as_tensors: return torch tensors (channels first) instead of numpy arrays.

    Items (dicts; shapes for as_tensors=True, numpy items are channels-last):
        color: (3, H, W) float32 RGB in [0, 1];
        depth_raw: (1, H, W) float32 metres, 0 = missing (sensor depth, the network's depth input);
        depth: (1, H, W) float32 metres, completed depth D*, 0 = none;
        normals: (3, H, W) float32 unit normals, OpenCV camera frame (x right, y down, z forward), 0 = invalid;
        boundary: (H, W) int64 labels 0 none / 1 occlusion / 2 crease (valid where depth > 0);
        valid_mask_raw, valid_mask_depth, valid_mask_normals, observed, unobserved: (1, H, W) bool;
        intrinsics: (4,) float32 (fx, fy, cx, cy) of this item after resizing/cropping/flipping;
        name: str.
    """

    def __init__(self, root, split: str | None = "train", *, size: tuple[int, int] | None = None,
                 hflip: float = 0.0, crop: tuple[int, int] | None = None, color_jitter: float = 0.0,
                 photometric: float = 0.0, roll: float = 0.0, hue: float = 0.0, seed: int = 0,
                 as_tensors: bool = True):
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        samples = self.manifest["samples"]
        if split is not None:
            samples = [s for s in samples if s["split"] == split]
            if not samples:
                have = sorted({s["split"] for s in self.manifest["samples"]})
                raise InputError(f"{root}: no samples in split {split!r} (splits: {', '.join(have)})")
        self.samples = samples
        self.intrinsics = as_intrinsics(self.manifest["intrinsics"])
        self.color_ext = self.manifest.get("color_ext", "jpg")
        self.size = None if size is None else check_pixel_pair(size, "size (width, height)")
        if self.size is not None:
            W0, H0 = self.intrinsics.width, self.intrinsics.height
            if W0 and H0 and abs(self.size[0] / self.size[1] - W0 / H0) > 0.1 * W0 / H0:
                raise InputError(f"size={self.size} is (width, height) here and changes the frames' aspect ratio "
                                 f"({W0}x{H0} stored); a training config's data.size is [height, width]: give "
                                 f"size=({self.size[1]}, {self.size[0]})?")
        aug.check_strengths(hflip=hflip, color_jitter=color_jitter, photometric=photometric, roll=roll, hue=hue)
        self.hflip = float(hflip)
        self.crop = None if crop is None else check_pixel_pair(crop, "crop")
        self.color_jitter = float(color_jitter)
        self.photometric, self.roll, self.hue = float(photometric), float(roll), float(hue)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed must be a whole number >= 0, got {seed!r}")
        self.seed = int(seed)
        self.epoch = 0
        self.as_tensors = bool(as_tensors)

    def __len__(self) -> int:
        return len(self.samples)

    def set_epoch(self, epoch: int) -> None:
        """Change the augmentation draws (deterministically) for a new epoch."""
        self.epoch = int(epoch)

    def load(self, i: int) -> tuple[dict, Intrinsics]:
        """Sample i, resized and augmented, as numpy (keys of read_sample) with its Intrinsics."""
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        rec = self.samples[i]
        s = read_sample(self.root, rec["name"], color_ext=self.color_ext)
        K = as_intrinsics(rec["intrinsics"]) if "intrinsics" in rec else self.intrinsics
        if self.size is not None:
            s, K = aug.resize(s, K, self.size)
        rng = np.random.default_rng([self.seed, self.epoch, i % len(self)])
        s, K = aug.augment(s, K, rng, roll_deg=self.roll, crop_size=self.crop, hflip_p=self.hflip,
                           jitter=self.color_jitter, photometric_strength=self.photometric, hue_p=self.hue)
        return s, K

    def __getitem__(self, i: int) -> dict:
        s, K = self.load(i)
        item = {
            "color": s["color"].astype(np.float32) / 255.0,
            "depth_raw": s["depth_raw"][..., None],
            "depth": s["depth"][..., None],
            "normals": s["normals"],
            "boundary": s["boundary"].astype(np.int64),
            "valid_mask_raw": (s["depth_raw"] > 0)[..., None],
            "valid_mask_depth": (s["depth"] > 0)[..., None],
            "valid_mask_normals": np.any(s["normals"] != 0, axis=-1)[..., None],
            "observed": s["observed"][..., None],
            "unobserved": s["unobserved"][..., None],
            "intrinsics": np.array([K.fx, K.fy, K.cx, K.cy], np.float32),
        }
        if self.as_tensors:
            import torch

            out = {}
            for k, v in item.items():
                v = np.ascontiguousarray(v)
                if v.ndim == 3:
                    v = np.ascontiguousarray(v.transpose(2, 0, 1))
                out[k] = torch.from_numpy(v)
            item = out
        item["name"] = self.samples[i]["name"]
        return item
