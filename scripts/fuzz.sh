#!/usr/bin/env bash
# Builds the libFuzzer targets (preset `fuzz`: clang, ASan+UBSan) and runs each
# for a bounded time from its seed corpus in fuzz/corpus/. Fails on any crash,
# leak, timeout or property violation; reproducers go to build/fuzz/artifacts/.
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 30)
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECONDS_PER_TARGET="${1:-30}"
cd "$ROOT"
bash scripts/setup.sh fuzz >/dev/null || { echo "fuzz: the build failed"; echo "fuzz: 0 passed, 1 failed"; exit 1; }
mkdir -p build/fuzz/artifacts
passed=0 failed=0
for target in fuzz_solver fuzz_daemon fuzz_cli_config; do
  work="build/fuzz/corpus/$target"
  mkdir -p "$work"
  log="build/fuzz/$target.log"
  # New inputs go to $work (first); the repository's seeds are only read.
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     "build/fuzz/fuzz/$target" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 \
       -print_final_stats=1 -artifact_prefix="build/fuzz/artifacts/$target-" "$work" "fuzz/corpus/$target" >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    corpus=$(grep -oE 'corp: [0-9]+' "$log" | tail -1 | grep -oE '[0-9]+')
    seeds=$(ls "fuzz/corpus/$target" | wc -l)
    echo "ok   $target: $runs runs in ${SECONDS_PER_TARGET} s, corpus $seeds seeds -> $corpus inputs, no crash, leak or property violation"
    passed=$((passed + 1))
  else
    echo "FAIL $target (log $log, reproducer in build/fuzz/artifacts/):"
    grep -E "property violated|ERROR: |SUMMARY|Test unit written" "$log" | head -10 | sed 's/^/     | /'
    failed=$((failed + 1))
  fi
done
echo "fuzz: $passed passed, $failed failed"
[ "$failed" = 0 ]
