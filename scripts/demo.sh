#!/usr/bin/env bash
# The demo: runs every capability on its embedded default, then builds the report.
# Usage: scripts/demo.sh BUILD_DIR OUTPUT_DIR   (VC3D_DEMO_QUICK=1 for the short form CI runs)
# Each step is a script in scripts/demo.d/, run in name order with VC3D_BIN (the tools) and
# VC3D_OUT (the output root) set; each writes into "$VC3D_OUT/<its name>/".
set -euo pipefail
build=$(realpath -m "${1:-build}")
out=$(realpath -m "${2:-outputs}")
cd "$(dirname "$0")/.."
mkdir -p "$out"
export VC3D_BIN="$build/bin" VC3D_OUT="$out"
start=$SECONDS
for step in scripts/demo.d/*.sh; do
  [ -e "$step" ] || continue
  t0=$SECONDS
  echo "== demo: $(basename "$step" .sh)" >&2
  bash "$step"
  echo "== demo: $(basename "$step" .sh) took $((SECONDS - t0)) s" >&2
done
echo "== demo: done in $((SECONDS - start)) s" >&2
