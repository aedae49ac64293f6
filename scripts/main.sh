#!/usr/bin/env bash
# The main job: installs what is missing, builds, runs pcc-ik on the bundled
# examples, then starts pcc-ikd on config/default.yaml, streams 2 s of targets
# at it and prints a summary. Safe to run again.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh release
B=build/release
echo "== pcc-ik fk --input examples/fk_example.jsonl =="
$B/pcc-ik fk --input examples/fk_example.jsonl
echo "== pcc-ik solve --config config/default.yaml --input examples/solve_example.jsonl =="
$B/pcc-ik solve --config config/default.yaml --input examples/solve_example.jsonl

# The daemon on the bundled configuration, on a demo port of its own so that it
# cannot meet a production stream on LCM's default URL.
URL="${PCC_DEMO_LCM_URL:-udpm://239.255.76.67:7690?ttl=0}"
echo "== pcc-ikd --config config/default.yaml --lcm-url '$URL' =="
$B/pcc-ikd --config config/default.yaml --lcm-url "$URL" &
PID=$!
trap 'kill $PID 2>/dev/null || true' EXIT
.venv/bin/python scripts/daemon_demo.py "$B" "$URL"
kill -TERM $PID
wait $PID
trap - EXIT
