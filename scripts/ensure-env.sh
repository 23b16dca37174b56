#!/usr/bin/env bash
# Run scripts/setup.sh unless .venv is already installed for the current pyproject.toml, constraints.txt and
# setup.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
stamp=.venv/.installed
key=$(cat pyproject.toml constraints.txt scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$key" ]; then
  bash scripts/setup.sh "${PYTHON:-python3}" .venv
  echo "$key" > "$stamp"
fi
