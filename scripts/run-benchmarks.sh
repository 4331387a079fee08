#!/usr/bin/env bash
# Runs every benchmark and writes its JSON to bench/results/<name>.json.
# Usage: scripts/run-benchmarks.sh [BUILD_DIR]
# The benchmarks repeat their runs and report medians; the machine is in each JSON.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
mkdir -p bench/results
export OMP_WAIT_POLICY=passive
for b in "$build"/bench/bench_*; do
  [ -x "$b" ] || continue
  name=$(basename "$b")
  echo "== $name"
  "$b" "bench/results/$name.json" > /dev/null
  echo "   -> bench/results/$name.json"
done
