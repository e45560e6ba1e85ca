#!/usr/bin/env bash
# The demo: runs every capability on its embedded default, then builds the report.
# Usage: scripts/demo.sh BUILD_DIR OUTPUT_DIR   (VC3D_DEMO_QUICK=1 for the short form CI runs)
set -euo pipefail
build=${1:-build}
out=${2:-outputs}
bin="$build/bin"
mkdir -p "$out"
export VC3D_BIN="$bin" VC3D_OUT="$out"
for step in scripts/demo.d/*.sh; do
  [ -e "$step" ] || continue
  echo "== demo: $(basename "$step" .sh)" >&2
  bash "$step"
done
