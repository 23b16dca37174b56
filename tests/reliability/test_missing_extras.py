"""A plain `pip install` without the optional extras: what needs one says so in one line before any work, and the
records say which solver paths ran."""
import importlib.util

import numpy as np
import pytest

from tests.conftest import pair_folder

from .conftest import K_ARGS


def _no_openexr(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "OpenEXR" else real(name, *a))


def test_exr_output_without_openexr_is_refused_before_the_frame_is_completed(frame, cli, monkeypatch):
    """It was completed first (3.5 s a frame), then refused; in folder mode every frame failed so."""
    import depthfill.pipeline as pipeline

    d, _ = frame
    _no_openexr(monkeypatch)
    ran = []
    monkeypatch.setattr(pipeline, "complete", lambda *a, **k: ran.append(1))
    rc, _, err = cli("complete", "--color", d / "c.png", "--depth", d / "d.png", *K_ARGS, "-o", d / "o.exr")
    assert rc == 2 and "pip install 'depthfill[exr]'" in err and not ran
    seq = pair_folder(d, 2)
    rc, _, err = cli("complete", "--input", seq, "--out", d / "res", *K_ARGS, "--out-ext", ".exr", "--workers", "1")
    assert rc == 2 and "pip install 'depthfill[exr]'" in err and not ran and not (d / "res").exists()


def test_make_dataset_without_open3d_is_one_line_before_any_folder(tmp_path, cli, monkeypatch):
    """With several sequences the error came once per sequence after an empty output folder was made; synth
    started its progress bar and reported each scene failed."""
    import depthfill.render.raycast as raycast
    from depthfill.errors import MissingDependency

    def missing():
        raise MissingDependency("depthfill.render (make-dataset, TSDF fusion, ray casting) needs Open3D: pip install "
                                "'depthfill[render]'")
    monkeypatch.setattr(raycast, "_o3d", missing)
    for seq in ("a", "b"):
        (tmp_path / seq).mkdir()
    rc, _, err = cli("make-dataset", "fuse", tmp_path / "a", tmp_path / "b", tmp_path / "out")
    assert rc == 2 and err.count("depthfill[render]") == 1 and not (tmp_path / "out").exists()
    rc, _, err = cli("make-dataset", "synth", tmp_path / "syn", "--scenes", "2", "--views-per-scene", "2",
                     "--seed", "0")
    assert rc == 2 and err.count("depthfill[render]") == 1 and not (tmp_path / "syn").exists()


def test_the_solver_record_says_which_factorisation_and_kernels_ran():
    """A plain install's solve (SuperLU, no numba) is ~2x slower than with the fast + jit extras: the record says
    which ran (it said "schur" either way)."""
    import depthfill

    d = np.full((12, 16), 1.5, np.float32)
    d[4:8, 5:10] = 0
    n = np.zeros((12, 16, 3), np.float32)
    n[..., 2] = -1
    _, info = depthfill.solve_depth(d, n, None, (12.0, 12.0, 7.5, 5.5))
    assert info.backend == "schur" and info.factorizer in ("cholmod+redblack", "superlu+redblack")
    pytest.importorskip("sksparse", reason="the fast extra (scikit-sparse) decides the factoriser")
    from depthfill.solve import _kernels

    assert info.factorizer == "cholmod+redblack" and info.to_dict()["kernels"] == _kernels.HAVE_NUMBA
