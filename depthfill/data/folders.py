"""Folder layouts for `complete --input` and `calibrate-rig`: the sensor layouts of :mod:`depthfill.io.layouts`
and a folder `depthfill make-dataset` built (which has color/ and depth/ like a Redwood sequence, but its depth/
holds the completed targets: its raw depth is raw/)."""
from __future__ import annotations

import json
from pathlib import Path

from ..io.layouts import LAYOUTS as SENSOR_LAYOUTS
from ..io.layouts import FolderLayout, FrameFiles
from ..io.layouts import detect_layout as detect_sensor_layout

#: The layouts --layout names: the sensors' and "dataset".
LAYOUTS = (*SENSOR_LAYOUTS, "dataset")


def is_dataset(root) -> bool:
    """Whether ``root`` is a depthfill dataset (its manifest.json says so, and it has raw/)."""
    from .format import FORMAT_NAME  # (imported when used: the command line's start-up stays light)

    root = Path(root)
    try:
        return json.loads((root / "manifest.json").read_text()).get("format") == FORMAT_NAME and (root / "raw").is_dir()
    except (OSError, ValueError, AttributeError):
        return False


def dataset_layout(root) -> FolderLayout:
    """A dataset's frames as a folder layout: each sample's color and *raw* depth (raw/, DEPTH_SCALE per metre)
    with the manifest's intrinsics, every split in manifest order."""
    from ..types import as_intrinsics
    from .format import DEPTH_SCALE, read_manifest, sample_paths

    root = Path(root)
    m = read_manifest(root)
    ext = m.get("color_ext", "jpg")
    frames = []
    for sample in m.get("samples", []):
        paths = sample_paths(root, sample["name"], color_ext=ext)
        frames.append(FrameFiles(sample["name"], paths["color"], paths["raw"]))
    K = as_intrinsics(m["intrinsics"]) if m.get("intrinsics") else None
    return FolderLayout("dataset", tuple(frames), DEPTH_SCALE, K, invalid_value=None)


def detect_layout(root, layout: str = "auto") -> FolderLayout:
    """:func:`depthfill.io.layouts.detect_layout`, and a dataset folder (``layout`` "dataset", or "auto" on a
    folder :func:`is_dataset`)."""
    if layout == "dataset" or (layout == "auto" and is_dataset(root)):
        return dataset_layout(root)
    return detect_sensor_layout(root, layout)
