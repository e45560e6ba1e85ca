#!/usr/bin/env bash
# Demo step "nerf" (Problem 1): the shipped lego NeRF (data/nerf/lego_fast.pt, the fast grid
# field) rendered as the course's 20-view orbit GIF on the course's orbit (radius 4, height 2,
# focal 2: create_surround_cameras(4.0, ...)), evaluated on the first test views, a short
# training of each recipe (validation PSNR against training time), and vc3d-bench-nerf.
# Default: 1-minute trainings at 64x64 and the benchmark with 2 timed steps; VC3D_DEMO_QUICK=1:
# 5 frames, 4 test views, 30 s trainings at 32x32, no benchmark.
# The course's MLP renders the same way with configs/nerf_lego.yaml (data/nerf/lego_mlp.pt), at
# about 40 s a frame on 2 cores, so the demo leaves its GIF out.
set -euo pipefail
source "$(dirname "$0")/common.bash"
out="$VC3D_OUT/nerf"
mkdir -p "$out"
data="$shared/lego_400"
views=20 test_views=8 minutes=1 size="[64,64]" every=5
if [ "$quick" = "1" ]; then views=5 test_views=4 minutes=0.5 size="[32,32]" every=2; fi
"$VC3D_BIN/vc3d-nerf" render --config configs/nerf_lego_fast.yaml --views "$views" --overwrite \
  --output-dir "$out/render"
if [ -d "$data" ]; then
  "$VC3D_BIN/vc3d-nerf" evaluate --config configs/nerf_lego_fast.yaml --data "$data" --max-views "$test_views" \
    --overwrite --output-dir "$out/evaluate-fast"
  for recipe in nerf_lego_fast nerf_lego; do
    "$VC3D_BIN/vc3d-nerf" train --config "configs/$recipe.yaml" --data "$data" --max-minutes "$minutes" \
      --overwrite --output-dir "$out/train-$recipe" --set "data.image_size=$size" \
      --set training.validate_interval=$every --set training.log_interval=1 --set training.n_val_views=1 \
      --set 'training.checkpoint_minutes=[]'
  done
  # The benchmark renders a test view with the MLP (about 40 s on 2 cores): not in the quick form.
  if [ "$quick" != "1" ]; then
    run_bench "$VC3D_OUT/bench-nerf" vc3d-bench-nerf --data "$data" --eval-views 2 --train-steps 2 --speed-views 1
  fi
else
  echo "nerf: $data missing (set VC3D_SHARED_DATA): no evaluation, training or benchmark" >&2
fi
for run in "$out"/*/; do machine_facts "$run"; done
echo "nerf: wrote $out/render/render_nerf.gif ($views frames)" >&2
