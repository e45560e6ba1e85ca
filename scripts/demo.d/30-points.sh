#!/usr/bin/env bash
# Demo step "points": generates a cube set and trains a short model with each loss (Chamfer,
# Hausdorff) into "$VC3D_OUT/points". VC3D_DEMO_QUICK=1: 24 cubes at 16 views, 3 epochs (about a
# minute); otherwise the full 100-cube set and the four-way experiment at configs/points.yaml.
set -euo pipefail
out="$VC3D_OUT/points"
mkdir -p "$out"
if [ "${VC3D_DEMO_QUICK:-0}" = "1" ]; then
  "$VC3D_BIN/vc3d-cubes" --output-dir "$out/cubes" --num-cubes 24
  for loss in chamfer hausdorff; do
    "$VC3D_BIN/vc3d-points" train --config configs/points.yaml --data "$out/cubes" --variant clean \
      --loss "$loss" --output-dir "$out/clean_$loss" --threads 1 \
      --set split.train_cubes=12 --set split.eval_cubes=12 --set train.epochs=3 --set train.eval_every=3
  done
else
  "$VC3D_BIN/vc3d-cubes" --output-dir "$out/cubes"
  "$VC3D_BIN/vc3d-points" experiment --config configs/points.yaml --data "$out/cubes" \
    --output-dir "$out/experiment" --threads 1
fi
