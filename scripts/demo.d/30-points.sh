#!/usr/bin/env bash
# Demo step "points" (Problem 2): generates a small cube set, runs the four-way experiment
# (Chamfer and Hausdorff losses on clean and noisy targets, and the mean-shape baseline) in a
# short form into "$VC3D_OUT/points/experiment", and vc3d-bench-points (time against points for
# vc3d, Open3D, torch::cdist and a bare kd-tree). Default: 40 cubes (30 training, 10
# evaluation), 8 epochs; VC3D_DEMO_QUICK=1: 24 cubes (12 + 12), 3 epochs, the benchmark's
# --quick sizes. The full recipe is `vc3d-points experiment` (docs/learning.md, about 30 minutes).
set -euo pipefail
source "$(dirname "$0")/common.bash"
out="$VC3D_OUT/points"
mkdir -p "$out"
cubes=40 train=30 eval=10 epochs=8 bench=(--max-n 100000)
if [ "$quick" = "1" ]; then
  cubes=24 train=12 eval=12 epochs=3 bench=(--quick)
fi
"$VC3D_BIN/vc3d-cubes" --overwrite --output-dir "$out/cubes" --num-cubes "$cubes"
"$VC3D_BIN/vc3d-points" experiment --overwrite --config configs/points.yaml --data "$out/cubes" \
  --output-dir "$out/experiment" --threads 1 \
  --set split.train_cubes=$train --set split.eval_cubes=$eval \
  --set train.epochs=$epochs --set train.eval_every=1 --set baseline.steps=100
for run in "$out"/*/; do machine_facts "$run"; done
run_bench "$VC3D_OUT/bench-points" vc3d-bench-points "${bench[@]}"
