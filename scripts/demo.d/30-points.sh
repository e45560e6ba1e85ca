#!/usr/bin/env bash
# Demo step "points" (Problem 2): generates a small cube set and trains a short model with each
# loss (Chamfer, Hausdorff) on the clean variant into "$VC3D_OUT/points". Default: 40 cubes
# (30 training, 10 evaluation), 8 epochs (about 35 s); VC3D_DEMO_QUICK=1: 24 cubes, 3 epochs.
# The full recipe is `vc3d-points experiment` (docs/learning.md, about 10 minutes).
set -euo pipefail
out="$VC3D_OUT/points"
mkdir -p "$out"
cubes=40 train=30 eval=10 epochs=8
if [ "${VC3D_DEMO_QUICK:-0}" = "1" ]; then
  cubes=24 train=12 eval=12 epochs=3
fi
"$VC3D_BIN/vc3d-cubes" --overwrite --output-dir "$out/cubes" --num-cubes "$cubes"
for loss in chamfer hausdorff; do
  "$VC3D_BIN/vc3d-points" train --overwrite --config configs/points.yaml --data "$out/cubes" --variant clean \
    --loss "$loss" --output-dir "$out/clean_$loss" --threads 1 \
    --set split.train_cubes=$train --set split.eval_cubes=$eval \
    --set train.epochs=$epochs --set train.eval_every=$epochs
done
