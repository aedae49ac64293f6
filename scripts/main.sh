#!/usr/bin/env bash
# The main job: installs what is missing, builds, runs pcc-ik on the bundled
# examples, then `pcc-replay run`: starts pcc-ikd on config/tendon.yaml (the
# default robot with tendons and its motion caps),
# replays a generated 5 s, 1 kHz trajectory against it, stops it and prints the
# report (plots in out/plots). Safe to run again.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# Only what the job runs (the tests and benchmarks are the test command's).
bash scripts/setup.sh release pcc-ik pcc-ikd pcc-timer-floor
B=build/release
echo "== pcc-ik fk --input examples/fk_example.jsonl =="
$B/pcc-ik fk --input examples/fk_example.jsonl
echo "== pcc-ik solve --config config/default.yaml --input examples/solve_example.jsonl =="
$B/pcc-ik solve --config config/default.yaml --input examples/solve_example.jsonl
# On a port of its own, so that the demo cannot meet a stream on LCM's default URL.
echo "== pcc-replay run --config config/tendon.yaml --shape circle --duration 5 =="
.venv/bin/pcc-replay run --config config/tendon.yaml --shape circle --rate 1000 --duration 5 --out out \
  --lcm-url "${PCC_DEMO_LCM_URL:-udpm://239.255.76.67:7690?ttl=0}" --check-caps --max-pose-error 1e-9
