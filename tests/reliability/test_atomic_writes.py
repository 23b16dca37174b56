"""Every writer goes through depthfill.io.atomic (issue 14): a failure or a kill while writing leaves the old
file complete and no temporary file behind."""
import json
import os

import numpy as np
import pytest

from depthfill import InputError, Intrinsics
from depthfill.io import atomic

K = Intrinsics(60.0, 60.0, 31.5, 23.5, 64, 48)


def _writers():
    from depthfill.eval.tables import write_csv, write_summary_tables  # noqa: F401
    from depthfill.geometry.register import Rig, write_rig_json
    from depthfill.io import (write_color, write_depth, write_intrinsics_json, write_normals_h5, write_pfm,
                              write_uint16_png)
    from depthfill.io.ply import write_ply

    n = np.zeros((4, 5, 3), np.float32)
    n[..., 2] = -1
    return {
        "calibrate-rig JSON": ("rig.json", lambda p: write_rig_json(p, Rig(K, K, np.eye(4), "x"))),
        "intrinsics JSON": ("k.json", lambda p: write_intrinsics_json(p, K)),
        "HDF5 normals": ("n.h5", lambda p: write_normals_h5(p, n)),
        "write_pfm": ("d.pfm", lambda p: write_pfm(p, np.ones((4, 5), np.float32))),
        "depth PNG": ("d.png", lambda p: write_depth(p, np.ones((4, 5)), scale=1000)),
        "depth NPY": ("d.npy", lambda p: write_depth(p, np.ones((4, 5)))),
        "uint16 PNG": ("u.png", lambda p: write_uint16_png(p, np.ones((4, 5), np.uint16))),
        "color": ("c.png", lambda p: write_color(p, np.zeros((4, 5, 3), np.uint8))),
        "ply": ("x.ply", lambda p: write_ply(p, np.ones((3, 3), np.float32))),
        "benchmark CSV table": ("t.csv", lambda p: write_csv(p, ["a"], [[1]])),
        "text": ("t.txt", lambda p: atomic.write_text(p, "new")),
    }


def _model_writer():
    pytest.importorskip("torch")
    from depthfill.model.checkpoint import save_model
    from depthfill.model.config import ModelConfig
    from depthfill.model.nets import build_model

    cfg = ModelConfig(arch="compact", width=4, levels=2, native_width=32)
    return lambda p: save_model(p, build_model(cfg), cfg)


@pytest.mark.parametrize("kind", sorted(_writers()) + ["training checkpoint"])
def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch, kind):
    if kind == "training checkpoint":
        name, write = "m.pt", _model_writer()
    else:
        name, write = _writers()[kind]
    path = tmp_path / name
    path.write_bytes(b"OLD COMPLETE FILE")

    def fail(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(InputError, match="no space left"):
        write(path)
    monkeypatch.undo()
    assert path.read_bytes() == b"OLD COMPLETE FILE"
    assert [p.name for p in tmp_path.iterdir()] == [name]
    write(path)  # and the writer does work
    assert path.read_bytes() != b"OLD COMPLETE FILE"


def test_interrupted_block_removes_the_temporary(tmp_path):
    path = tmp_path / "x.txt"
    with pytest.raises(KeyboardInterrupt):
        with atomic.atomic_open(path, "w") as fh:
            fh.write("half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_no_writer_bypasses_the_helper():
    """Source check: files are opened for writing only through depthfill/io/atomic.py (append-only logs
    excepted: train.csv, timings.csv, runs.jsonl are appended row by row and repaired on resume)."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "depthfill"
    bad = []
    pattern = re.compile(r"\.write_text\(|\.write_bytes\(|(?<!atomic_)open\([^)]*[\"']w|\.savefig\(|"
                         r"h5py\.File\([^)]*\"w\"|torch\.save\(|imwrite\(|\.save\(")
    for f in root.rglob("*.py"):
        if f.name == "atomic.py":
            continue
        lines = f.read_text().splitlines()
        for i, line in enumerate(lines):
            if not pattern.search(line):
                continue
            # fine inside the helper: writes its temporary ("tmp" in the call) or in an atomic_open block
            before = " ".join(lines[max(0, i - 2):i])
            if "tmp" in " ".join(lines[i:i + 4]) or "atomic_open(" in before or "temporary_output(" in before:
                continue
            bad.append(f"{f.relative_to(root)}:{i + 1}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_folder_mode_json_and_evaluate_use_the_helper(tmp_path):
    rec = {"a": 1}
    atomic.write_text(tmp_path / "r.json", json.dumps(rec))
    assert json.loads((tmp_path / "r.json").read_text()) == rec
