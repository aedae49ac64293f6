#!/usr/bin/env bash
# The test command: installs what is missing, builds, and runs every test suite
# (ctest on the release build, pytest for tools/, then ctest on the ASan+UBSan
# build). Safe to run again.
# Usage: scripts/test.sh [--no-sanitize] [--cases N]   (N random cases per property, default 2000)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SANITIZE=1
CASES=2000
while (($#)); do
  case "$1" in
    --no-sanitize) SANITIZE=0 ;;
    --cases) CASES="$2"; shift ;;
    -h|--help) sed -n 2,5p "$0"; exit 0 ;;
    *) echo "scripts/test.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done
cd "$ROOT"
run_suite() {
  local preset="$1"
  bash scripts/setup.sh "$preset"
  # The case count is a cache variable: set it every time, so that an earlier
  # --cases does not stick.
  cmake --preset "$preset" -DPCC_TEST_CASES="$CASES" >/dev/null
  echo "== ctest ($preset) =="
  ctest --preset "$preset" -j"$(nproc)"
}

run_suite release
echo "== pytest (tools/tests: pcc-replay, against the release build) =="
PCC_BUILD_DIR="$ROOT/build/release" .venv/bin/python -m pytest -q tools/tests
if [ "$SANITIZE" = 1 ]; then
  run_suite sanitize
fi
