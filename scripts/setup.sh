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
have_libusb() { ldconfig -p 2>/dev/null | grep -q "libusb-1.0.so.0"; }
if ! have_libusb; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "[setup] installing libusb-1.0-0 (Open3D needs it to import, for make-dataset)"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null) \
      || echo "[setup] apt-get failed: make-dataset (Open3D) will not import"
  else
    echo "[setup] no libusb-1.0 and no root/apt: make-dataset (Open3D) will not import"
  fi
fi
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
# Exact versions from constraints.txt (pyproject.toml holds the compatible ranges).
# torch comes from the local CPU wheel; pinned there (torch==2.13.0) so pip never pulls a CUDA build. Without a
# local wheel, install the CPU-only one first: pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
C="-c constraints.txt"
"$VENV/bin/python" -m pip install -q $C "torch==2.13.0"
"$VENV/bin/python" -m pip install -q $C -e ".[exr,test,bench]"
# numba (the jit extra): the solve's compiled kernels; optional, the numpy path runs without it
"$VENV/bin/python" -m pip install -q $C "numba" \
  || echo "[setup] numba failed to install: the solve uses its numpy path"
# onnxruntime (the onnx extra): the network on CPUs without bf16; optional, torch runs it without
"$VENV/bin/python" -m pip install -q $C "onnxruntime" \
  || echo "[setup] onnxruntime failed to install: the network runs on torch"
"$VENV/bin/python" -m pip install -q $C "open3d" \
  || echo "[setup] open3d failed to install: make-dataset and the render tests are unavailable"
# Ray (the ray extra): --engine ray and its tests (about a minute of the suite); optional, like open3d
"$VENV/bin/python" -m pip install -q $C "ray[data]" \
  || echo "[setup] ray failed to install: --engine ray and the Ray tests are unavailable"
if have_suitesparse; then
  "$VENV/bin/python" -m pip install -q $C "scikit-sparse" \
    || echo "[setup] scikit-sparse failed to build: using the SuperLU fallback"
fi
"$VENV/bin/python" -c "import depthfill.solve.backends as b; print('[setup] solver backends:', b.available_backends())"
# compile the solve's numba kernels now (once, ~2 s) instead of in the first solve
"$VENV/bin/python" -c "from depthfill.solve.api import warm_up_kernels; print('[setup] compiled solve kernels:', warm_up_kernels())"
