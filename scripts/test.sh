#!/usr/bin/env bash
# The test command: installs what is missing, builds, and runs every test suite
# (ctest on the release build, pytest for tools/, then ctest on the ASan+UBSan
# build). Safe to run again.
# Usage: scripts/test.sh [--no-sanitize] [--cases N]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SANITIZE=1
CASES=""
while (($#)); do
  case "$1" in
    --no-sanitize) SANITIZE=0 ;;
    --cases) CASES="$2"; shift ;;
    -h|--help) sed -n 2,4p "$0"; exit 0 ;;
    *) echo "scripts/test.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done
cd "$ROOT"
EXTRA=()
[ -n "$CASES" ] && EXTRA=(-DPCC_TEST_CASES="$CASES")

run_suite() {
  local preset="$1"
  bash scripts/setup.sh "$preset"
  [ ${#EXTRA[@]} -gt 0 ] && cmake --preset "$preset" "${EXTRA[@]}" >/dev/null && cmake --build --preset "$preset"
  echo "== ctest ($preset) =="
  ctest --preset "$preset" -j"$(nproc)"
}

run_suite release
echo "== pytest (tools/tests: pcc-replay, against the release build) =="
PCC_BUILD_DIR="$ROOT/build/release" .venv/bin/python -m pytest -q tools/tests
if [ "$SANITIZE" = 1 ]; then
  run_suite sanitize
fi
