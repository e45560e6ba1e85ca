#!/usr/bin/env bash
# Builds the report from every run folder the demo steps wrote.
set -euo pipefail
runs=$(find "$VC3D_OUT" -mindepth 1 -maxdepth 1 -type d ! -name report | sort | paste -sd, -)
if [ -z "$runs" ]; then
  echo "demo: no run folders under $VC3D_OUT" >&2
  exit 1
fi
html=$("$VC3D_BIN/vc3d-report" --runs "$runs" --output-dir "$VC3D_OUT/report")
echo "demo: report at $html"
