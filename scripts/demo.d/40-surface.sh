#!/usr/bin/env bash
# Problem 3 (surface reconstruction): the shipped bunny reconstructed with MLS at degrees 0, 1
# and 2 next to the reference methods (CGAL's Poisson, PCL's greedy projection, and in the full
# form PCL's Poisson and MLS + greedy projection) by vc3d-surface-experiment, each with mesh.ply,
# constraints.ply, PNGs and quality against the scanned bun_zipper.ply; then vc3d-bench-surface
# (time against Chamfer). VC3D_DEMO_QUICK=1: the experiment's and the benchmark's --quick forms
# with 30k quality samples.
set -euo pipefail
source "$(dirname "$0")/common.bash"
out="$VC3D_OUT/surface"
mkdir -p "$out"
scan="$shared/bunny/stanford_reconstruction/bun_zipper.ply"
if [ ! -f "$scan" ]; then
  echo "surface: $scan missing (set VC3D_SHARED_DATA): reconstructions without quality" >&2
  for degree in 0 1 2; do
    "$VC3D_BIN/vc3d-reconstruct" --overwrite --degree "$degree" --output-dir "$out/mls-degree$degree"
  done
  exit 0
fi
if [ "$quick" = "1" ]; then
  "$VC3D_BIN/vc3d-surface-experiment" --quick --overwrite --reference "$scan" --set metrics.samples=30000 \
    --output-dir "$out/experiment"
  for method in pcl-poisson pcl-mls-greedy; do
    "$VC3D_BIN/vc3d-reconstruct" --overwrite --method "$method" --reference "$scan" --set metrics.samples=30000 \
      --output-dir "$out/$method"
  done
  bench=(--quick --samples 30000)
else
  "$VC3D_BIN/vc3d-surface-experiment" --overwrite --reference "$scan" --output-dir "$out/experiment"
  bench=(--samples 50000)
fi
for run in "$out"/*/; do machine_facts "$run"; done
run_bench "$VC3D_OUT/bench-surface" vc3d-bench-surface --reference "$scan" "${bench[@]}"
