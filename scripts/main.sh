#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs pcc-ik on the
# bundled example (forward kinematics of examples/fk_example.jsonl).
# Safe to run again.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh release
echo "== pcc-ik fk < examples/fk_example.jsonl =="
./build/release/pcc-ik fk --input examples/fk_example.jsonl
