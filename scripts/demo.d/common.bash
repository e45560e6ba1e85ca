# Helpers the demo steps source (not a step itself: demo.sh runs only *.sh).
# machine_facts DIR: writes DIR/machine.json (cores, CPU model, whether this is the quick form),
#   which the report prints beside every figure made from that run.
# run_bench DIR TOOL ARGS...: runs a benchmark that prints JSON and saves it as a run folder:
#   DIR/command.txt (the command), DIR/result.json (its output), DIR/machine.json.
shared="${VC3D_SHARED_DATA:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)/../shared/data}"
quick="${VC3D_DEMO_QUICK:-0}"

machine_facts() {
  local cpu
  cpu=$(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | sed 's/.*: //' || true)
  printf '{"cores": %s, "cpu": "%s", "quick": %s}\n' "$(nproc)" "${cpu//\"/}" \
    "$([ "$quick" = "1" ] && echo true || echo false)" > "$1/machine.json"
}

run_bench() {
  local dir=$1 tool=$2
  shift 2
  if [ ! -x "$VC3D_BIN/$tool" ]; then
    echo "demo: $VC3D_BIN/$tool not built (make demo builds it): no $(basename "$dir") run" >&2
    return 0
  fi
  mkdir -p "$dir"
  echo "$tool $*" > "$dir/command.txt"
  nice "$VC3D_BIN/$tool" "$@" > "$dir/result.json.tmp"
  mv "$dir/result.json.tmp" "$dir/result.json"
  machine_facts "$dir"
}
