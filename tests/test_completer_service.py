"""The Completer as a service uses it: shared by threads from the first call, streams fed from a driver's reused
buffers, streams opened in a short-lived thread, streams left early (found by an audit of service use)."""
from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np

import depthfill

K = (50.0, 50.0, 31.5, 23.5)


def _frames(n, H=48, W=64):
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:H, 0:W]
    out = []
    for i in range(n):
        d = (1.5 + 0.01 * xx + 0.005 * yy + 0.1 * i).astype(np.float32)
        d[10 + i:20 + i, 20:40] = 0
        out.append((rng.integers(0, 255, (H, W, 3), dtype=np.uint8), d))
    return out


def test_stream_workers_take_a_copy_of_each_frame():
    """A driver refilling one pair of buffers got other frames' results from stream(workers=2) (6 m off)."""
    frames = _frames(6)
    c = depthfill.Completer(K, method="smooth", threads=1)
    color, depth = frames[0][0].copy(), frames[0][1].copy()

    def driver():
        for fc, fd in frames:
            color[...] = fc
            depth[...] = fd
            yield color, depth

    got = [r.depth for r in c.stream(driver(), workers=2)]
    want = [c(fc, fd).depth for fc, fd in frames]
    assert len(got) == 6 and all(np.array_equal(g, w) for g, w in zip(got, want))


def test_a_stream_opened_in_a_thread_that_ends_goes_on():
    """Its workers were killed with the thread that started them (PR_SET_PDEATHSIG)."""
    frames = _frames(6)
    c = depthfill.Completer(K, method="smooth", threads=1)
    it = c.stream(iter(frames), workers=2)
    first = []
    t = threading.Thread(target=lambda: first.append(next(it)))
    t.start()
    t.join(120)
    time.sleep(1.5)  # the thread is gone
    rest = list(it)
    assert len(first) == 1 and len(rest) == 5


def test_concurrent_first_calls_of_a_fresh_completer(tmp_path):
    """Threads making the first calls of a fresh process saw a half-imported torch (3 of 4 calls failed in 6 of 10
    runs) and each loaded the network."""
    script = tmp_path / "first.py"
    script.write_text(
        "import numpy as np, depthfill, threading, sys\n"
        "from concurrent.futures import ThreadPoolExecutor\n"
        "yy, xx = np.mgrid[0:48, 0:64]\n"
        "d = (1.5 + 0.01 * xx).astype(np.float32); d[10:20, 20:40] = 0\n"
        "c = np.zeros((48, 64, 3), np.uint8)\n"
        "comp = depthfill.Completer((50, 50, 31.5, 23.5), threads=1, runtime='torch')\n"
        "assert 'torch' not in sys.modules\n"
        "with ThreadPoolExecutor(4) as ex:\n"
        "    out = list(ex.map(lambda _: comp(c, d).depth, range(4)))\n"
        "assert all(np.array_equal(o, out[0]) for o in out)\n"
        "print('ok')\n")
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "ok" in r.stdout, r.stderr[-2000:]


def test_a_frame_that_fails_in_a_stream_is_named():
    import pytest

    frames = _frames(4)
    frames[2] = (frames[2][0], np.zeros_like(frames[2][1]))  # a sensor dropout
    c = depthfill.Completer(K, method="smooth", threads=1)
    for workers in (1, 2):
        with pytest.raises(depthfill.InputError, match="frame 2 of the stream: "):
            list(c.stream(iter(frames), workers=workers))


def test_a_batch_reports_its_network_call_in_the_frames_timings():
    """Each frame of a batch reported ~0 s of network time: the batched call was counted nowhere."""

    from depthfill.model.config import ModelConfig

    class Slow:
        config = ModelConfig()

        def predict(self, color, depth=None):
            raise AssertionError("the batch runs predict_batch")

        def predict_batch(self, colors, depths):
            time.sleep(0.2)
            B, H, W = depths.shape
            n = np.zeros((H, W, 3), np.float32)
            n[..., 2] = -1
            probs = np.zeros((H, W, 3), np.float32)
            probs[..., 0] = 1
            return [{"normals": n, "boundary_probs": probs} for _ in range(B)]

    frames = _frames(4)
    b = depthfill.Completer(K, predictor=Slow(), threads=1).complete_batch(np.stack([f[0] for f in frames]),
                                                                            np.stack([f[1] for f in frames]))
    for f in b.frames:
        assert f.timings["network_batch"] >= 0.2 and f.timings["network"] >= 0.05
        assert f.timings["total"] >= f.timings["network"]
