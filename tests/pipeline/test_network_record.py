"""Completion.network: which network (checkpoint, device, precision, adaptation) produced the cues, in the
result and in its JSON record; None for the baselines."""
from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import depthfill  # noqa: E402
from depthfill.model import DEFAULT_CHECKPOINT, ModelConfig, Predictor, build_model  # noqa: E402
from depthfill.model.adapt import adapt_to_sequence  # noqa: E402
from tests.conftest import holed, plane  # noqa: E402

K = (60.0, 60.0, 31.5, 23.5)


def _tiny():
    torch.manual_seed(0)
    cfg = ModelConfig(width=4, levels=2, native_width=64)
    return Predictor(build_model(cfg), cfg, precision="fp32")


def _frame():
    color = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    return color, holed(plane())


def test_the_record_names_the_network_and_its_adaptation():
    color, raw = _frame()
    p = _tiny()
    r = depthfill.complete(color, raw, K, predictor=p, threads=1)
    assert r.network == {"arch": "compact", "checkpoint": None, "device": "cpu", "precision": "fp32",
                         "sequence_adapt_steps": 0, "engine": "torch", "adapted": False, "adapt_steps": 0}
    assert json.loads(json.dumps(r.record()))["network"] == r.network
    a = depthfill.complete(color, raw, K, predictor=p, threads=1, adapt=3, adapt_threshold=0)
    assert a.network["adapted"] is True and a.network["adapt_steps"] == 3
    assert depthfill.complete(color, raw, K, method="smooth").network is None


def test_checkpoints_and_sequence_fits_are_named():
    if DEFAULT_CHECKPOINT.is_file():
        assert Predictor.load().describe()["checkpoint"] == DEFAULT_CHECKPOINT.name
    color, raw = _frame()
    fitted, _ = adapt_to_sequence(_tiny(), [(color, raw, K)] * 2, steps=2, batch_size=1)
    assert fitted.describe()["sequence_adapt_steps"] == 2
    assert _tiny().describe()["sequence_adapt_steps"] == 0


def test_batches_name_their_network_and_given_cues_name_none():
    from depthfill import Completer
    from depthfill.core import Cues

    color, raw = _frame()
    p = _tiny()
    c = Completer(K, (64, 48), predictor=p, threads=1)
    batch = c.complete_batch(np.stack([color, color]), np.stack([raw, raw]))
    assert [f.network for f in batch.frames] == [c(color, raw).network] * 2
    assert batch.frames[0].network["arch"] == "compact"
    out = p.predict(color)
    given = c(color, raw, cues=Cues(normals=out["normals"], boundary_probs=out["boundary_probs"]))
    assert given.network is None
