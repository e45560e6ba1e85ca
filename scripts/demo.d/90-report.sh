#!/usr/bin/env bash
# Builds the report from every run folder the demo steps wrote, with the course's reference
# pictures (ta_images) when the shared data is present, and prints its path and size.
set -euo pipefail
source "$(dirname "$0")/common.bash"
runs=$(find "$VC3D_OUT" -mindepth 1 -maxdepth 1 -type d ! -name report | sort | paste -sd, -)
if [ -z "$runs" ]; then
  echo "demo: no run folders under $VC3D_OUT" >&2
  exit 1
fi
reference=()
ta="$shared/reference/3dvc_hw2/ta_images"
[ -d "$ta" ] && reference=(--set "reference_dir=$ta")
html=$("$VC3D_BIN/vc3d-report" --runs "$runs" "${reference[@]}" --output-dir "$VC3D_OUT/report")
echo "demo: report at $html ($(du -k "$html" | cut -f1) KiB)"
