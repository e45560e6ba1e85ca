#!/usr/bin/env bash
# Problem 3 (surface reconstruction): the shipped bunny reconstructed with MLS at degrees 0, 1
# and 2 next to CGAL's Poisson, each with mesh.ply, constraints.ply, PNGs and metrics.json (quality
# against the scanned bun_zipper.ply when ../shared/data is present). VC3D_DEMO_QUICK=1 uses
# resolution 96 and 30k quality samples. The full study is `vc3d-surface-experiment`
# (docs/geometry.md).
set -euo pipefail
out="$VC3D_OUT/surface"
mkdir -p "$out"
root="$(cd "$(dirname "$0")/../.." && pwd)"
scan="$root/../shared/data/bunny/stanford_reconstruction/bun_zipper.ply"
ref=()
[ -f "$scan" ] && ref=(--reference "$scan")
res=128
quick=()
if [ "${VC3D_DEMO_QUICK:-0}" = "1" ]; then
  res=96
  quick=(--set metrics.samples=30000)
fi
for degree in 0 1 2; do
  "$VC3D_BIN/vc3d-reconstruct" --overwrite --degree "$degree" --resolution "$res" "${ref[@]}" "${quick[@]}" \
    --output-dir "$out/mls-degree$degree"
done
"$VC3D_BIN/vc3d-reconstruct" --overwrite --method cgal-poisson "${ref[@]}" "${quick[@]}" --output-dir "$out/cgal-poisson"
