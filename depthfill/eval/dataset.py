"""The frames the benchmark evaluates: one split of a depthfill dataset folder (depthfill.data.format)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..errors import InputError


@dataclasses.dataclass(frozen=True)
class BenchmarkSet:
    """The frames of one split of a depthfill dataset folder (see depthfill.data.format).

    Attributes:
        root: dataset folder (absolute).
        split: "train", "val" or "test".
        names: the evaluated frames, in manifest order (the first ``frames`` of the split when limited).
        intrinsics: the camera of every frame.
        color_ext: the color files' extension.
    """

    root: Path
    split: str
    names: tuple[str, ...]
    intrinsics: object
    color_ext: str

    @classmethod
    def open(cls, root, *, split: str = "val", frames: int | None = None) -> "BenchmarkSet":
        from ..data.format import read_manifest
        from ..types import as_intrinsics

        root = Path(root).resolve()
        manifest = read_manifest(root)
        names = [s["name"] for s in manifest.get("samples", []) if s.get("split") == split]
        if not names:
            have = sorted({s.get("split") for s in manifest.get("samples", [])} - {None})
            raise InputError(f"{root}: no frames in split {split!r} (splits: {', '.join(have) or 'none'})")
        if frames is not None:
            if int(frames) < 1:
                raise InputError(f"frames must be >= 1, got {frames}")
            names = names[:int(frames)]
        return cls(root, split, tuple(names), as_intrinsics(manifest["intrinsics"]),
                   manifest.get("color_ext", "jpg"))

    def read(self, name: str) -> dict[str, np.ndarray]:
        """One sample as depthfill.data.format.read_sample returns it."""
        from ..data.format import read_sample

        return read_sample(self.root, name, color_ext=self.color_ext)

    def read_truth(self, name: str, *, normals: bool = False) -> dict[str, np.ndarray]:
        """Only what scoring needs: {"depth": D* (H, W) float64 m, "depth_raw": (H, W) float64 m} (as evalDepth.m
        reads them: depthfill.io.read_depth's float64) and, with ``normals``, "normals": (H, W, 3) float32 OpenCV frame,
        0 = invalid."""
        from ..data.format import DEPTH_SCALE as DATA_SCALE, sample_paths
        from ..io import read_depth

        paths = sample_paths(self.root, name, color_ext=self.color_ext)
        out = {"depth": read_depth(paths["depth"], scale=DATA_SCALE, dtype=np.float64),
               "depth_raw": read_depth(paths["raw"], scale=DATA_SCALE, dtype=np.float64)}
        if normals:
            from ..io import read_normals_png

            out["normals"] = read_normals_png(paths["normals"], frame="opengl")
        return out

    def fingerprint(self) -> str:
        """A sha256 of what a method's predictions depend on: the manifest's bytes and the size and modification
        time of every color and raw depth file of the split (all its frames, not only the evaluated ones), so a
        dataset rebuilt or edited at the same path is told from the one the predictions were made on."""
        import hashlib
        import json

        from ..data.format import sample_paths

        data = (self.root / "manifest.json").read_bytes()
        h = hashlib.sha256(data)
        manifest = json.loads(data)
        for s in manifest.get("samples", []):
            if s.get("split") != self.split:
                continue
            paths = sample_paths(self.root, s["name"], color_ext=self.color_ext)
            for kind in ("color", "raw"):
                try:
                    st = paths[kind].stat()
                    h.update(f"{s['name']}/{kind}:{st.st_size}:{st.st_mtime_ns};".encode())
                except FileNotFoundError:
                    h.update(f"{s['name']}/{kind}:missing;".encode())
        return h.hexdigest()

    def __len__(self) -> int:
        return len(self.names)


def _as_set(dataset, split: str, frames: int | None) -> BenchmarkSet:
    return dataset if isinstance(dataset, BenchmarkSet) else BenchmarkSet.open(dataset, split=split, frames=frames)
