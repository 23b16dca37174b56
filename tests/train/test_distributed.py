"""depthfill.train.distributed: a 2-process gloo torchrun of the debug config (20 steps) logs the loss curve of
the 1-process run with the same global batch, and its checkpoint resumes in one process."""
from __future__ import annotations

import csv
import json
import os
import subprocess

import numpy as np
import pytest

from depthfill.cli import main
from depthfill.train.distributed import torchrun_command
from tests.conftest import REPO


def _losses(path) -> dict[int, float]:
    with open(path) as fh:
        return {int(r["step"]): float(r["loss"]) for r in csv.DictReader(fh)}


def test_batch_parts_make_the_global_batch():
    from depthfill.train.data import BatchSampler, FramePool
    from depthfill.train.toy import ToyFrames

    s = BatchSampler(FramePool([ToyFrames(6, seed=0, height=32, width=40)]), batch_size=4, seed=3,
                     color_jitter=0.2)
    whole = s.batch(5)
    parts = [s.batch(5, part=(r, 2)) for r in range(2)]
    for k in ("input", "normals", "boundaries", "depth"):
        np.testing.assert_array_equal(np.concatenate([p[k].numpy() for p in parts]), whole[k].numpy())


@pytest.mark.slow
def test_torchrun_two_processes_matches_one_and_resumes_in_one(tmp_path):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    ddp, one = tmp_path / "ddp", tmp_path / "one"
    cmd = torchrun_command(2, ["train", "configs/train/debug.yaml", "--out", str(ddp), "--iterations", "20",
                               "--threads", "1", "--quiet"])
    r = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert json.loads((ddp / "summary.json").read_text())["world_size"] == 2
    assert main(["train", "configs/train/debug.yaml", "--out", str(one), "--iterations", "20", "--threads", "1",
                 "--quiet"]) == 0
    a, b = _losses(ddp / "train.csv"), _losses(one / "train.csv")
    assert list(a) == list(b) == [5, 10, 15, 20]
    # the same global batches: the curves agree to within a few percent on average (per-slice BatchNorm statistics
    # and loss normalisation are the only differences; one logged point can be off by ~13%: measured in fp32 on an
    # AVX2 CPU, 5-step means 1.86/1.26/1.08/0.95 vs 1.87/1.21/1.24/0.97), and both fall
    rel = [abs(a[s] - b[s]) / b[s] for s in a]
    assert np.mean(rel) < 0.05 and max(rel) < 0.2, (a, b)
    assert a[20] < 0.7 * a[5] and b[20] < 0.7 * b[5]
    # the 2-process checkpoint resumes in one process
    assert main(["train", "configs/train/debug.yaml", "--out", str(ddp), "--resume", "--iterations", "25",
                 "--threads", "1", "--quiet"]) == 0
    s = json.loads((ddp / "summary.json").read_text())
    assert s["iterations"] == 25 and s["world_size"] == 1
    assert list(_losses(ddp / "train.csv")) == [5, 10, 15, 20, 25]
