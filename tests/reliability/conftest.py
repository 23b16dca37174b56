"""Shared pieces of the reliability tests: a tiny frame on disk, an in-process CLI runner, hypothesis profiles.

Hypothesis profiles: "ci" (default, 60 examples per property: the test suite stays fast) and "fuzz"
(DEPTHFILL_FUZZ_EXAMPLES examples, default 10000: benchmarks/fuzz_readers.py). Select with
``--hypothesis-profile=fuzz``.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

try:
    from hypothesis import HealthCheck, settings

    _common = dict(deadline=None, database=None, derandomize=True,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                          HealthCheck.data_too_large, HealthCheck.filter_too_much])
    settings.register_profile("ci", max_examples=60, **_common)
    settings.register_profile("fuzz", max_examples=int(os.environ.get("DEPTHFILL_FUZZ_EXAMPLES", "10000")),
                              **{**_common, "derandomize": False})
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
except ImportError:  # pragma: no cover - the fuzz tests skip themselves
    pass

from depthfill.cli import main
from depthfill.io import write_color, write_depth

H, W = 48, 64
K_ARGS = ["--intrinsics", "60,60,31.5,23.5"]


def plane(h=H, w=W) -> np.ndarray:
    """(h, w) float32 metres: a tilted plane 1.5-2.4 m (the smooth fill recovers it to < 1 cm)."""
    yy, xx = np.mgrid[0:h, 0:w]
    return (1.5 + 0.01 * xx + 0.005 * yy).astype(np.float32)


def holed(depth: np.ndarray) -> np.ndarray:
    raw = depth.copy()
    raw[10:25, 20:40] = 0
    return raw


@pytest.fixture
def frame(tmp_path):
    """tmp_path with c.png (random color) and d.png (the holed plane, 16-bit mm); returns (folder, true depth)."""
    rng = np.random.default_rng(0)
    depth = plane()
    write_color(tmp_path / "c.png", rng.integers(0, 255, (H, W, 3), dtype=np.uint8))
    write_depth(tmp_path / "d.png", holed(depth), scale=1000)
    return tmp_path, depth


@pytest.fixture
def cli(capsys):
    """Run ``depthfill ARGS...`` in-process; returns (exit status, stdout, stderr)."""
    def run(*args):
        capsys.readouterr()
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:  # argparse errors
            rc = exc.code
        out, err = capsys.readouterr()
        return rc, out, err
    return run


def assert_clear_error(rc, err, match):
    """Exit status 2 and one line 'depthfill CMD: error: ...' containing ``match``."""
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and ": error: " in lines[0], err
    assert match in lines[0], err
    assert "Traceback" not in err
