#!/usr/bin/env bash
# The main job on the bundled sample: sets up .venv on first use, then runs `depthfill demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-env.sh
exec .venv/bin/depthfill demo --out "${1:-out/demo}"
