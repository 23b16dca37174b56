"""Shared pieces of the reliability tests: an in-process CLI runner, hypothesis profiles (the tiny frame on disk,
``frame``, is tests/conftest.py's).

Hypothesis profiles: "ci" (default, 60 examples per property: the test suite stays fast) and "fuzz"
(DEPTHFILL_FUZZ_EXAMPLES examples, default 10000: benchmarks/fuzz_readers.py). Select with
``--hypothesis-profile=fuzz``.
"""
from __future__ import annotations

import os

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

K_ARGS = ["--intrinsics", "60,60,31.5,23.5"]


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
    """Exit status 2 and one line 'depthfill CMD: error: ...' containing ``match`` (besides warning lines)."""
    lines = [ln for ln in err.strip().splitlines() if ln.strip() and "warning: " not in ln]
    assert rc == 2, err
    assert len(lines) == 1 and ": error: " in lines[0], err
    assert match in lines[0], err
    assert "Traceback" not in err
