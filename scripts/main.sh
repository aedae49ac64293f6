#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs pcc-ik on the
# bundled examples (forward kinematics, then minimal-change IK tracking of a
# few poses on config/default.yaml). Safe to run again.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh release
echo "== pcc-ik fk --input examples/fk_example.jsonl =="
./build/release/pcc-ik fk --input examples/fk_example.jsonl
echo "== pcc-ik solve --config config/default.yaml --input examples/solve_example.jsonl =="
./build/release/pcc-ik solve --config config/default.yaml --input examples/solve_example.jsonl
