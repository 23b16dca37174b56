#!/usr/bin/env bash
# The test suite: sets up .venv on first use, then runs pytest (extra arguments go to pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-env.sh
exec .venv/bin/python -m pytest -q "$@"
