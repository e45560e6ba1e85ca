#!/usr/bin/env bash
# Demo step "nerf" (Problem 1): renders the shipped lego NeRF (data/nerf/lego_fast.pt, the fast
# grid field) as the course's 20-view orbit GIF, no dataset needed. VC3D_DEMO_QUICK=1: 5 frames.
# The course's MLP renders the same way with configs/nerf_lego.yaml (data/nerf/lego_mlp.pt), at
# about 40 s a frame on 2 cores, so the demo leaves it out.
set -euo pipefail
out="$VC3D_OUT/nerf"
mkdir -p "$out"
views=20
if [ "${VC3D_DEMO_QUICK:-0}" = "1" ]; then views=5; fi
"$VC3D_BIN/vc3d-nerf" render --config configs/nerf_lego_fast.yaml --views "$views" --overwrite --output-dir "$out"
echo "nerf: wrote $out/render_nerf.gif ($views frames)" >&2
