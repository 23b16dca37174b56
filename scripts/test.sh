#!/usr/bin/env bash
# The test suite (what CI runs): sets up .venv on first use, then the lint (ruff check, configured in
# pyproject.toml), the type check of the public API (mypy, files listed in pyproject.toml) and pytest (extra
# arguments go to pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-env.sh
echo "[test] ruff check"
.venv/bin/ruff check depthfill tests scripts benchmarks
echo "[test] mypy (public API)"
.venv/bin/mypy
exec .venv/bin/python -m pytest -q "$@"
