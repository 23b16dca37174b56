#!/usr/bin/env bash
# Create the virtual environment and install depthfill with everything it needs.
# Usage: scripts/setup.sh [python] [venv-dir]
set -euo pipefail
PY=${1:-python3}
VENV=${2:-.venv}
have_suitesparse() { [ -f /usr/include/suitesparse/cholmod.h ]; }
if ! have_suitesparse; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "[setup] installing SuiteSparse + OpenBLAS (for the CHOLMOD solver)"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libsuitesparse-dev libopenblas-dev >/dev/null) \
      || echo "[setup] apt-get failed: the solver will use scipy's SuperLU fallback"
  else
    echo "[setup] no SuiteSparse and no root/apt: the solver will use scipy's SuperLU fallback"
  fi
fi
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
# torch comes from the local CPU wheel; pin it so pip never pulls a CUDA build.
"$VENV/bin/python" -m pip install -q "torch==2.13.0"
"$VENV/bin/python" -m pip install -q -e ".[exr,test]"
if have_suitesparse; then
  "$VENV/bin/python" -m pip install -q "scikit-sparse==0.4.16" \
    || echo "[setup] scikit-sparse failed to build: using the SuperLU fallback"
fi
"$VENV/bin/python" -c "import depthfill.solve.backends as b; print('[setup] solver backends:', b.available_backends())"
