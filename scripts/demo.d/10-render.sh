#!/usr/bin/env bash
# Problem 1 (rendering): the box's grid_vis, ray_vis, point_vis, depth_vis and 20-view orbit GIF.
# VC3D_DEMO_QUICK=1 renders a 128x128 orbit of 8 views with 32 samples per ray instead.
set -euo pipefail
out="$VC3D_OUT/render"
mkdir -p "$out"
root="$(cd "$(dirname "$0")/../.." && pwd)"
if [ "${VC3D_DEMO_QUICK:-0}" = "1" ]; then
  "$VC3D_BIN/vc3d-render" --config "$root/configs/box.yaml" --output-dir "$out/box" \
    --set 'data.image_size=[128,128]' --set output.n_views=8 --set sampler.n_pts_per_ray=32
else
  "$VC3D_BIN/vc3d-render" --config "$root/configs/box.yaml" --output-dir "$out/box"
  "$VC3D_BIN/vc3d-render" --config "$root/configs/sphere.yaml" --output-dir "$out/sphere"
fi
