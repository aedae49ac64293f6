#!/usr/bin/env bash
# The pcc_ik suite: a fresh virtualenv (build/pyvenv, made anew each run), the
# pinned test requirements (python/requirements.txt), `pip install
# './python[dask,plot]'` (the C++ build is kept in python/build/, so a second
# run compiles only what changed), then pytest python/tests against the
# release build's pcc-ik (PCC_BUILD_DIR).
# Usage: scripts/python_suite.sh [BUILD_DIR]   (default build/release)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${1:-$ROOT/build/release}"
VENV="$ROOT/build/pyvenv"
PY="${PYTHON:-python3}"
PIP=("$VENV/bin/python" -m pip install -q --disable-pip-version-check)
# PCC_KEEP_VENV=1 (scripts/test.sh --quick) keeps an existing one.
if [ "${PCC_KEEP_VENV:-0}" != 1 ] || [ ! -x "$VENV/bin/python" ]; then
  rm -rf "$VENV"
  "$PY" -m venv "$VENV"
fi
"${PIP[@]}" -r "$ROOT/python/requirements.txt"  # seconds when a kept venv has them all
echo "[python] pip install ./python[dask,plot] (nanobind module over the C++ library)"
if [ "${PCC_KEEP_VENV:-0}" = 1 ]; then
  # The inner loop: the kept venv has the pinned build backend; no isolated build env to make.
  "${PIP[@]}" --no-build-isolation "$ROOT/python[dask,plot]"
else
  "${PIP[@]}" "$ROOT/python[dask,plot]"
fi
cd "$ROOT/python/tests"  # not the clone's python/: the installed package is the one tested
PCC_BUILD_DIR="$BUILD" PCC_TEST_CASES="${PCC_TEST_CASES:-300}" "$VENV/bin/python" -m pytest -q -p no:cacheprovider .
