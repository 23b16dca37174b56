#!/usr/bin/env bash
# The paper's experiments on a depthfill dataset, one `depthfill benchmark` command each.
# Usage: benchmarks/paper_experiments.sh [table3|table2|sparse|all] [DATASET] [OUT]
#   DATASET default runs/data/7scenes (val split: frames 500-599); OUT default runs/bench.
# Each command is resumable (frames already predicted are skipped); add --step score to re-score only.
# "ours" needs the trained default network (depthfill/assets/models/compact.pt) or ours:checkpoint=PATH.
set -euo pipefail
cd "$(dirname "$0")/.."
WHAT=${1:-all}
DATA=${2:-runs/data/7scenes}
OUT=${3:-runs/bench}
NAME=$(basename "$DATA")
DF=(.venv/bin/python -m depthfill.cli benchmark --dataset "$DATA" --split val)

if [[ $WHAT == table3 || $WHAT == all ]]; then
  # Table 3: ours vs the classical baselines (FCN not yet available), unobserved pixels.
  "${DF[@]}" --methods ours,smooth,bilateral,fast_bilateral,tgv,garcia,pde,oracle \
    --out "$OUT/table3_$NAME" --paper table3 --panels 3
fi
if [[ $WHAT == table2 || $WHAT == all ]]; then
  # Table 2's boundary-weighting ablation (representation N): B = 1 vs W = (1 - P_occlusion)^3.
  "${DF[@]}" --methods ours:occlusion_weighting=false,ours,oracle:occlusion_weighting=false,oracle \
    --out "$OUT/table2_$NAME" --paper table2
fi
if [[ $WHAT == sparse || $WHAT == all ]]; then
  # The sparse-depth figure: N random raw pixels per frame, accuracy on (sensor-)observed and unobserved pixels.
  "${DF[@]}" --methods ours,smooth --sparse 20,100,500,2000,10000,all --frames "${FRAMES:-30}" \
    --out "$OUT/sparse_$NAME"
fi
