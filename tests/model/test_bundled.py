"""The bundled networks by name: model="compact" (the default) and model="fast" (width 8)."""
from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import depthfill  # noqa: E402
from depthfill.errors import InputError  # noqa: E402
from depthfill.model import DEFAULT_CHECKPOINT, Predictor, count_parameters  # noqa: E402
from depthfill.model.predictor import BUNDLED_MODELS, resolve_checkpoint  # noqa: E402
from tests.conftest import holed, plane  # noqa: E402


def test_names_resolve_to_the_bundled_files_and_paths_stay_paths(tmp_path):
    assert resolve_checkpoint(None) == DEFAULT_CHECKPOINT == resolve_checkpoint("compact")
    assert resolve_checkpoint("fast").name == "compact-w8.pt"
    assert all(p.is_file() for p in BUNDLED_MODELS.values())
    own = tmp_path / "fast"  # a file of that name wins over the bundled network
    own.write_bytes(b"")
    assert resolve_checkpoint(str(own)) == own
    with pytest.raises(InputError, match="'compact', 'fast'"):
        resolve_checkpoint(tmp_path / "missing.pt")


def test_the_fast_network_is_the_narrow_one_and_predicts():
    fast, full = Predictor.load("fast", precision="fp32"), Predictor.load(precision="fp32")
    assert (fast.config.width, full.config.width) == (8, 12)
    assert count_parameters(fast.model) < count_parameters(full.model) / 2
    color = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    out = fast.predict(color)
    assert out["normals"].shape == (48, 64, 3)
    assert np.allclose(np.linalg.norm(out["normals"], axis=-1), 1, atol=1e-4)


def test_complete_takes_the_name_and_records_the_file():
    color = np.random.default_rng(1).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    r = depthfill.complete(color, holed(plane()), (60.0, 60.0, 31.5, 23.5), model="fast", threads=1)
    assert r.network["checkpoint"] == "compact-w8.pt"
    assert np.all(r.depth > 0)
