"""PLY with normals and per-point confidence; the CLI's --ply-min-confidence."""
import numpy as np

from depthfill.io.ply import read_ply, read_ply_fields, write_ply


def test_ply_round_trip_with_normals_and_confidence(tmp_path, rng):
    pts = rng.random((50, 3)).astype(np.float32)
    cols = rng.integers(0, 256, (50, 3)).astype(np.uint8)
    nrm = rng.normal(size=(50, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    conf = rng.random(50).astype(np.float32)
    write_ply(tmp_path / "a.ply", pts, cols, normals=nrm, confidence=conf)
    data = read_ply_fields(tmp_path / "a.ply")
    assert data.dtype.names == ("x", "y", "z", "nx", "ny", "nz", "red", "green", "blue", "confidence")
    np.testing.assert_array_equal(np.stack([data["nx"], data["ny"], data["nz"]], 1), nrm)
    np.testing.assert_array_equal(data["confidence"], conf)
    p2, c2 = read_ply(tmp_path / "a.ply")
    np.testing.assert_array_equal(p2, pts)
    np.testing.assert_array_equal(c2, cols)


def test_cli_ply_has_normals_and_drops_low_confidence(tmp_path):
    from depthfill.cli import main
    from depthfill.samples import SAMPLES

    base = ["complete", "--color", str(SAMPLES / "tum" / "color.png"), "--depth", str(SAMPLES / "tum" / "depth.png"),
            "--camera", "kinect-v1", "--depth-scale", "5000", "--method", "smooth"]
    assert main(base + ["-o", str(tmp_path / "a.png"), "--ply", str(tmp_path / "all.ply"),
                        "--panel", str(tmp_path / "p.png")]) == 0
    assert main(base + ["-o", str(tmp_path / "b.png"), "--ply", str(tmp_path / "conf.ply"),
                        "--ply-min-confidence", "0.5"]) == 0
    every = read_ply_fields(tmp_path / "all.ply")
    kept = read_ply_fields(tmp_path / "conf.ply")
    assert "confidence" in every.dtype.names
    assert 0 < len(kept) < len(every) and kept["confidence"].min() >= 0.5
