#!/usr/bin/env bash
# A/B benchmark of two builds of anatex on the same machine, alternating A and B so that
# both see the same load (the machines are shared: compare only within one run).
# Usage: scripts/ab-bench.sh OLD_BUILD NEW_BUILD OUT_DIR [ROUNDS=3]
#   OLD_BUILD, NEW_BUILD: folders with bin/anatex and bench/bench_* (a build tree or a copy)
# Runs per round, A then B:
#   bench_synth at $SIZES (default 64 128) with the average schedule on gravel and on ihc (../shared exemplars,
#     else the bench's synthetic one), one repeat each;
#   bench_guided on the scm phantom at 1 mm, orient full, one seed;
#   bench_demo, one run, with that build's anatex.
# Writes every run's JSON to OUT_DIR/<bench>_<A|B>_<round>.json; bench JSONs carry the
# seconds, peak MB and the machine. Summarise with scripts/ab-summary.py OUT_DIR.
set -euo pipefail
A=$1 B=$2 OUT=$3 ROUNDS=${4:-3}
mkdir -p "$OUT"
export OMP_WAIT_POLICY=passive ANATEX_BENCH_REPEATS=1
shared="$(cd "$(dirname "$0")/.." && pwd)/../shared/data/exemplars"
for r in $(seq 1 "$ROUNDS"); do
  for side in A B; do
    dir=$A; [[ $side == B ]] && dir=$B
    for ex in gravel ihc; do
      if [[ -f "$shared/$ex.png" ]]; then export ANATEX_BENCH_EXEMPLAR="$shared/$ex.png"; else unset ANATEX_BENCH_EXEMPLAR; fi
      ANATEX_BENCH_SCHEDULE=average "$dir/bench/bench_synth" "$OUT/synth_${ex}_${side}_$r.json" ${SIZES:-64 128} >/dev/null
    done
    unset ANATEX_BENCH_EXEMPLAR
    "$dir/bench/bench_guided" "$OUT/guided_${side}_$r.json" 1 "" scm 1 full >/dev/null
    "$dir/bench/bench_demo" "$OUT/demo_${side}_$r.json" 1 "$dir/bin/anatex" >/dev/null
    echo "round $r $side done" >&2
  done
done
