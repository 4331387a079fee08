#!/usr/bin/env bash
# Runs the libFuzzer targets built into BUILD/fuzz/ (make fuzz; docs/hardening.md).
#   scripts/run-fuzz.sh BUILD SECONDS [TARGET...]     (default: every target)
# Each target runs SECONDS on its working corpus, BUILD/corpus/<target>/: the committed
# seeds (fuzz/corpus/<target>/) copied in, plus what earlier runs added there, so that runs
# add up. A crash, leak, sanitizer report, timeout (10 s per input) or out-of-memory (2 GB)
# stops the target and leaves the input in BUILD/findings/<target>/ (emptied when the target
# starts: keep what you need, as a regression test under tests/<stage>/fuzz-regressions/). Prints a line per target
# (executions, seconds, corpus size, result) and exits 1 when any target found something.
# FUZZ_JOBS=N runs N targets at a time (default 1); the logs are BUILD/findings/<target>.log.
# FUZZ_SEED=N fixes libFuzzer's seed (CI's smoke: the same mutations on every run; default:
# a random seed, as a campaign wants).
set -uo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:?usage: run-fuzz.sh BUILD SECONDS [TARGET...]}
SECONDS_EACH=${2:?usage: run-fuzz.sh BUILD SECONDS [TARGET...]}
shift 2
TARGETS=("$@")
if [[ ${#TARGETS[@]} -eq 0 ]]; then
  for d in fuzz/corpus/*/; do TARGETS+=("$(basename "$d")"); done
fi
mkdir -p "$BUILD/findings"

run_one() {
  local t=$1 build=$2 secs=$3
  local bin="$build/fuzz/fuzz_$t" corpus="$build/corpus/$t" out="$build/findings/$t"
  local log="$build/findings/$t.log"
  if [[ ! -x $bin ]]; then
    echo "$t: no $bin (build with make fuzz)" >"$log.result"
    return
  fi
  rm -rf "$out"
  mkdir -p "$corpus" "$out"
  cp -n fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null
  local dict=()
  [[ -f fuzz/dict/$t.dict ]] && dict=(-dict="fuzz/dict/$t.dict")
  [[ -n ${FUZZ_SEED:-} ]] && dict+=(-seed="$FUZZ_SEED")
  local start=$SECONDS
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1} \
  LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/scripts/lsan.supp:print_suppressions=0} \
    "$bin" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$out/" "${dict[@]}" "$corpus" </dev/null >"$log" 2>&1
  local rc=$?
  local time=$((SECONDS - start)) execs corpus_n
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$')
  [[ -z $execs ]] && execs=$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#')
  corpus_n=$(find "$corpus" -type f | wc -l)
  local found
  found=$(find "$out" -type f | wc -l)
  if [[ $rc -eq 0 && $found -eq 0 ]]; then
    echo "$t: ${execs:-?} executions in $time s, corpus $corpus_n, no crash" >"$log.result"
  else
    local what
    what=$(grep -m1 -oE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer): [a-zA-Z -]+|runtime error: .*|ALARM: .*|out-of-memory.*|deadly signal|uncaught exception.*|terminate called.*' "$log" | head -1)
    echo "$t: FOUND after ${execs:-?} executions ($time s): ${what:-exit $rc} (input in $out/, log $log)" >"$log.result"
  fi
}
export -f run_one

printf '%s\n' "${TARGETS[@]}" | xargs -P "${FUZZ_JOBS:-1}" -I{} bash -c 'run_one "$@"' _ {} "$BUILD" "$SECONDS_EACH"

status=0
echo "fuzz: ${SECONDS_EACH} s per target"
for t in "${TARGETS[@]}"; do
  cat "$BUILD/findings/$t.log.result"
  grep -q ': FOUND\|: no ' "$BUILD/findings/$t.log.result" && status=1
done
exit $status
