"""Long fuzz run of the readers (and the argument checks): >= 10,000 hypothesis examples per property.

    .venv/bin/python benchmarks/fuzz_readers.py [--examples 10000] [-k reader] [--seed 0]

Runs tests/reliability/test_fuzz.py with the "fuzz" hypothesis profile (see tests/reliability/conftest.py):
every example must give a correct result or an InputError. Prints, per property, the number of passing /
failing / invalid examples and the wall time (hypothesis' statistics); docs/reliability.md records a run.
Needs the test extra (pip install -e '.[test]').
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path
from _args import positive_int, run_script

REPO = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--examples", type=positive_int, default=10000, help="examples per property (default 10000)")
    p.add_argument("-k", default="reader", help="pytest -k selection (default: the reader properties; '' = all)")
    p.add_argument("--seed", type=int, default=0, help="hypothesis seed (default 0)")
    a = p.parse_args(argv)
    env = {**os.environ, "DEPTHFILL_FUZZ_EXAMPLES": str(a.examples), "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))}
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(REPO / "tests/reliability/test_fuzz.py"),
           "--hypothesis-profile=fuzz", "--hypothesis-show-statistics", f"--hypothesis-seed={a.seed}"]
    if a.k:
        cmd += ["-k", a.k]
    print("$", " ".join(cmd), f"(DEPTHFILL_FUZZ_EXAMPLES={a.examples})", flush=True)
    t0 = time.perf_counter()
    rc = subprocess.call(cmd, cwd=REPO, env=env)
    print(f"[fuzz] exit {rc} after {time.perf_counter() - t0:.0f} s", flush=True)
    return rc


if __name__ == "__main__":
    sys.exit(run_script(main))
