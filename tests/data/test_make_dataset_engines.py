"""`make-dataset fuse` over several sequences and `make-dataset synth`, on the local engine and on Ray: the same
files. Two parts differ between any two runs, local ones included, and are compared for what they hold: the
timings in manifest.json / stats.json (keys ending in _seconds) and the order of mesh.ply's vertices and
triangles (Open3D's TSDF hash map; the same triangles)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from depthfill.cli import main
from tests.data.test_data_sequences_cli import _digest, _fake_7scenes


def _untimed(rec):
    if isinstance(rec, dict):
        return {k: _untimed(v) for k, v in rec.items() if not k.endswith("_seconds")}
    return rec


def _mesh_triangles(path) -> bytes:
    """mesh.ply as its sorted triangles (3 vertex positions each, rotated to start at the smallest)."""
    import numpy as np
    import open3d as o3d

    m = o3d.io.read_triangle_mesh(str(path))
    tri = np.asarray(m.vertices)[np.asarray(m.triangles)]  # (T, 3, 3)
    keys = tri.reshape(len(tri), -1)
    first = np.array([min(range(3), key=lambda j: tuple(t[j])) for t in tri])
    rolled = np.stack([np.roll(t, -f, axis=0) for t, f in zip(tri, first)]).reshape(len(tri), -1)
    return rolled[np.lexsort(rolled.T[::-1])].tobytes() if len(keys) else b""


def _dataset_files(root) -> dict[str, bytes]:
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            data = p.read_bytes()
            if p.name in ("manifest.json", "stats.json"):
                data = json.dumps(_untimed(json.loads(data))).encode()
            elif p.name == "mesh.ply":
                data = _mesh_triangles(p)
            out[p.relative_to(root).as_posix()] = data
    return out


FUSE = ["--size", "128x96", "--voxel", "0.02", "--val-frames", "2", "--min-frames", "1", "--quiet"]


def test_fuse_several_sequences_local_skips_done_with_resume(tmp_path, capsys):
    _fake_7scenes(tmp_path / "kitchen")
    _fake_7scenes(tmp_path / "office")
    seqs = [str(tmp_path / "kitchen"), str(tmp_path / "office")]
    assert main(["make-dataset", "fuse", *seqs, str(tmp_path / "out"), *FUSE]) == 0
    for name in ("kitchen", "office"):
        m = json.loads((tmp_path / "out" / name / "manifest.json").read_text())
        assert m["splits"] == {"train": 2, "val": 1}
    capsys.readouterr()
    assert main(["make-dataset", "fuse", *seqs, str(tmp_path / "out"), *FUSE, "--resume"]) == 0
    assert "2 sequence(s): 0 done, 2 skipped (already done), 0 failed" in capsys.readouterr().err
    assert main(["make-dataset", "fuse", *seqs, str(tmp_path / "nope"), str(tmp_path / "out2"), *FUSE]) == 1
    # a folder under a sequence's name that this command did not build is never deleted, --resume or not
    mine = tmp_path / "out3" / "office"
    mine.mkdir(parents=True)
    (mine / "notes.txt").write_text("mine")
    assert main(["make-dataset", "fuse", *seqs, str(tmp_path / "out3"), *FUSE, "--resume"]) == 2
    assert "office is not empty" in capsys.readouterr().err and (mine / "notes.txt").read_text() == "mine"


@pytest.mark.slow
def test_fuse_and_synth_on_ray_equal_local(tmp_path, ray_cluster):
    pytest.importorskip("open3d")
    _fake_7scenes(tmp_path / "kitchen")
    _fake_7scenes(tmp_path / "office")
    seqs = [str(tmp_path / "kitchen"), str(tmp_path / "office")]
    assert main(["make-dataset", "fuse", *seqs, str(tmp_path / "local"), *FUSE]) == 0
    assert main(["make-dataset", "fuse", *seqs, str(tmp_path / "ray"), *FUSE, "--engine", "ray",
                 "--workers", "2"]) == 0
    local = _dataset_files(tmp_path / "local")
    assert len(local) > 20 and "kitchen/mesh.ply" in local and "office/manifest.json" in local
    assert _dataset_files(tmp_path / "ray") == local
    # synth: one task per scene; here the manifest holds no timings, so every byte is the same
    args = ["--scenes", "3", "--views-per-scene", "2", "--seed", "11", "--size", "64x48", "--val-scenes", "1",
            "--quiet"]
    assert main(["make-dataset", "synth", str(tmp_path / "sa"), "--workers", "1", *args]) == 0
    assert main(["make-dataset", "synth", str(tmp_path / "sb"), "--workers", "2", "--engine", "ray", *args]) == 0
    assert _digest(tmp_path / "sa") == _digest(tmp_path / "sb")


def test_a_signalled_synth_build_keeps_its_finished_scenes(tmp_path, monkeypatch, capsys):
    """Ray turns SIGTERM (a cluster's preemption, `timeout`) into SystemExit: like Ctrl-C, the finished scenes stay
    for --resume (the folder was deleted as for a failed build)."""
    import depthfill.data.build_synth as bs

    def interrupted(out_dir, **kw):
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        (Path(out_dir) / "scene-done.txt").write_text("finished")
        raise SystemExit(1)
    monkeypatch.setattr(bs, "build_synth_dataset", interrupted)
    out = tmp_path / "s"
    with pytest.raises(SystemExit):
        main(["make-dataset", "synth", str(out), "--scenes", "2", "--views-per-scene", "1", "--seed", "0",
              "--size", "64x48"])
    assert (out / "scene-done.txt").is_file() and "--resume continues the build" in capsys.readouterr().err
