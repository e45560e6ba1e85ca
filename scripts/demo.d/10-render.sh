#!/usr/bin/env bash
# Problem 1 (rendering): the box's grid_vis, ray_vis, point_vis, depth_vis and 20-view orbit GIF
# (compared in the report with the course's ta_images), the sphere, the course's box fit
# (train_box.yaml) with the fitted parameters in scene.json, and vc3d-bench-render (PSNR and
# rays/s against samples per ray). VC3D_DEMO_QUICK=1: the box at 128x128 with 32 samples per ray (20 views, so that the
# orbit still pairs with the course's GIF), a 30-epoch
# fit (2048 rays per step, lr 0.01; it reaches the same box as the full recipe), a 32x32 benchmark
# without the speed sweep. The full form runs the benchmark at 64x64, one repetition.
set -euo pipefail
source "$(dirname "$0")/common.bash"
out="$VC3D_OUT/render"
mkdir -p "$out"
root="$(cd "$(dirname "$0")/../.." && pwd)"
if [ "$quick" = "1" ]; then
  "$VC3D_BIN/vc3d-render" --config "$root/configs/box.yaml" --overwrite --output-dir "$out/box" \
    --set 'data.image_size=[128,128]' --set sampler.n_pts_per_ray=32
  "$VC3D_BIN/vc3d-render" --config "$root/configs/train_box.yaml" --overwrite --output-dir "$out/train_box" \
    --set training.num_epochs=30 --set training.batch_size=2048 --set training.lr=0.01 --set output.n_views=4
  run_bench "$VC3D_OUT/bench-render" vc3d-bench-render --size 32 --repeats 1 --no-speed
else
  "$VC3D_BIN/vc3d-render" --config "$root/configs/box.yaml" --overwrite --output-dir "$out/box"
  "$VC3D_BIN/vc3d-render" --config "$root/configs/sphere.yaml" --overwrite --output-dir "$out/sphere"
  # The course's fit (1000 epochs at lr 5e-4) takes minutes; 100 epochs at lr 1e-2 reach the
  # same box within 0.005 (docs/rendering.md).
  "$VC3D_BIN/vc3d-render" --config "$root/configs/train_box.yaml" --overwrite --output-dir "$out/train_box" \
    --set training.num_epochs=100 --set training.batch_size=2048 --set training.lr=0.01
  run_bench "$VC3D_OUT/bench-render" vc3d-bench-render --size 64 --repeats 1
fi
for run in "$out"/*/; do machine_facts "$run"; done
cat "$out/"*/scene.json >&2
