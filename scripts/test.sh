#!/usr/bin/env bash
# The test command: installs what is missing, builds, and runs every test suite:
# ctest on the release build (with the fuzz corpora replayed), pytest for
# tools/ (against the release build), pytest for the pcc_ik Python package (a
# fresh virtualenv, pip install ./python), the install checks (cmake
# --install, the consumer project, the .deb, the systemd unit:
# tests/install/check_install.sh), then ctest on the ASan+UBSan build (a tenth
# of the cases, the corpora replayed there too) and the receive-to-tick
# hand-overs under ThreadSanitizer (preset tsan). A timed libFuzzer run
# (scripts/fuzz.sh) only when --fuzz-seconds is given.
# Every suite runs even when one before it fails; one summary line per suite,
# with its time. docs/testing.md says what each covers and how long it takes.
# Safe to run again.
# Usage: scripts/test.sh [--quick] [--no-sanitize] [--cases N] [--fuzz-seconds S]
#   --quick   ctest (release, 200 cases), pytest (tools, without the tests
#             marked slow) and the Python package (its virtualenv kept when
#             there is one): the inner loop
#   N random cases per property (default 2000; the sanitizer build gets N/10,
#   at least 100); S seconds per libFuzzer target (default: no timed run).
#   Builds go through ccache when it is installed (PCC_NO_CCACHE=1: not).
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SANITIZE=1
QUICK=0
CASES=2000
FUZZ_SECONDS=0
while (($#)); do
  case "$1" in
    --quick) QUICK=1 SANITIZE=0 CASES=200 ;;
    --no-sanitize) SANITIZE=0 ;;
    --cases) CASES="${2:?--cases needs a number}"; shift ;;
    --fuzz-seconds) FUZZ_SECONDS="${2:?--fuzz-seconds needs a number}"; shift ;;
    -h|--help) sed -n 2,20p "$0"; exit 0 ;;
    *) echo "scripts/test.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done
cd "$ROOT"
# The tests' own needs (a browser for the web view test): setup.sh installs them too.
export PCC_TEST_DEPS=1
# A slot of this machine's own for this run, held while it runs: its LCM ports
# (every test's port plus PCC_TEST_PORT_OFFSET) and its temporary files
# (TMPDIR: gtest's TempDir, pytest's tmp_path, mktemp). Two test commands on
# one machine at once (two clones) never meet on the bus or in /tmp.
SLOT=""
for s in $(seq 0 15); do
  exec {SLOT_FD}>"/tmp/pcc-ik-test-slot-$s.lock"
  if flock -n "$SLOT_FD"; then SLOT=$s; break; fi
  exec {SLOT_FD}>&-
done
[ -n "$SLOT" ] || { echo "scripts/test.sh: all 16 test slots are in use (/tmp/pcc-ik-test-slot-*.lock)" >&2; exit 1; }
export PCC_TEST_PORT_OFFSET=$((SLOT * 400))
TMPDIR="$(mktemp -d "/tmp/pcc-ik-test-$SLOT.XXXXXX")"
export TMPDIR
trap 'rm -rf "$TMPDIR"' EXIT
echo "== test slot $SLOT: LCM ports moved by $PCC_TEST_PORT_OFFSET, TMPDIR=$TMPDIR"
# The compiler cache for every build below (scripts/ccache_env.sh), once
# setup.sh has installed it.
bash scripts/setup.sh --packages-only || exit 1
source "$ROOT/scripts/ccache_env.sh"
LOGS="$ROOT/build/test-logs"
mkdir -p "$LOGS"
SUMMARY=()
TOTAL_PASSED=0 TOTAL_FAILED=0 TOTAL_SKIPPED=0 ANY_FAILED=0

# count WORD LOG: the number before WORD on the log's result line.
count() { grep -oE "[0-9]+ $1" "$2" | tail -1 | grep -oE '^[0-9]+' || echo 0; }

# suite NAME KIND COMMAND...: runs it, logs to build/test-logs/NAME.log, and
# reads passed/failed/skipped from the runner's own closing lines.
suite() {
  local name="$1" kind="$2"; shift 2
  local log="$LOGS/$name.log" start=$SECONDS rc passed=0 failed=0 skipped=0
  echo "== $name: $*"
  "$@" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  case "$kind" in
    ctest)
      local total; total=$(sed -nE 's/.*tests passed, ([0-9]+) tests? failed out of ([0-9]+).*/\1 \2/p' "$log" | tail -1)
      if [ -n "$total" ]; then
        failed=${total% *}; skipped=$(grep -c '\*\*\*Skipped' "$log"); passed=$(( ${total#* } - failed - skipped ))
      fi ;;
    pytest)
      passed=$(count passed "$log"); failed=$(( $(count failed "$log") + $(count error "$log") ))
      skipped=$(count skipped "$log") ;;
    plain)
      passed=$(count passed "$log"); failed=$(count failed "$log") ;;
  esac
  # A runner that failed without a failing test (build error, crash) counts as one failure.
  if [ "$rc" != 0 ] && [ "$failed" = 0 ]; then failed=1; fi
  [ "$rc" = 0 ] || ANY_FAILED=1
  TOTAL_PASSED=$((TOTAL_PASSED + passed)) TOTAL_FAILED=$((TOTAL_FAILED + failed)) TOTAL_SKIPPED=$((TOTAL_SKIPPED + skipped))
  SUMMARY+=("$(printf '%-18s %4d passed, %3d failed, %3d skipped  %5d s  %s' "$name" "$passed" "$failed" "$skipped" \
               $((SECONDS - start)) "$([ "$rc" = 0 ] && echo ok || echo "FAILED (exit $rc, log $log)")")")
}

# Builds a preset with the case count set every time (a cache variable: an
# earlier --cases must not stick), then runs its ctest.
ctest_preset() {
  bash scripts/setup.sh "$1" && cmake --preset "$1" -DPCC_TEST_CASES="$2" >/dev/null &&
    cmake --build --preset "$1" -j"$(nproc)" && ctest --preset "$1" -j"$(nproc)"
}
SANITIZE_CASES=$(( CASES / 10 > 100 ? CASES / 10 : 100 ))

suite ctest-release ctest ctest_preset release "$CASES"
# --quick leaves out the tests marked slow (fresh venvs, chromium, pairs of real runs).
PYTEST_MARK=(); [ "$QUICK" = 1 ] && PYTEST_MARK=(-m "not slow")
suite pytest pytest env PCC_BUILD_DIR="$ROOT/build/release" .venv/bin/python -m pytest -q "${PYTEST_MARK[@]}" tools/tests
suite python pytest env PCC_KEEP_VENV="$QUICK" bash scripts/python_suite.sh "$ROOT/build/release"
if [ "$QUICK" = 0 ]; then
  suite install plain bash tests/install/check_install.sh "$ROOT/build/release"
fi
if [ "$SANITIZE" = 1 ]; then
  suite ctest-sanitize ctest ctest_preset sanitize "$SANITIZE_CASES"
  suite ctest-tsan ctest ctest_preset tsan "$SANITIZE_CASES"  # test_mailbox alone (the tsan build preset's target)
fi
if [ "$FUZZ_SECONDS" != 0 ]; then
  suite fuzz plain bash scripts/fuzz.sh "$FUZZ_SECONDS"
fi

echo "== summary (logs in $LOGS)"
printf '%s\n' "${SUMMARY[@]}"
echo "total: $TOTAL_PASSED passed, $TOTAL_FAILED failed, $TOTAL_SKIPPED skipped"
exit $ANY_FAILED
