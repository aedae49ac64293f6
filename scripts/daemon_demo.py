#!/usr/bin/env python3
"""Minimal live demo of pcc-ikd (until the replay tool lands): streams 2 s of
1 kHz targets along a smooth configuration-space path (poses by `pcc-ik fk`, so
every target is reachable), records the daemon's answers and heartbeats, and
prints a short summary. Usage: daemon_demo.py BUILD_DIR LCM_URL"""
import json
import subprocess
import sys
import time
from math import cos, pi, sin

build, url = sys.argv[1], sys.argv[2]
sys.path.insert(0, f"{build}/lcmgen")
import lcm  # noqa: E402
from pcc import configuration_t, status_t, target_pose_t  # noqa: E402

RATE, SECONDS = 1000, 2.0
n = int(RATE * SECONDS)
lines = []
for k in range(n):
    t = k / n
    segs = [
        {"theta": 0.3 + 0.3 * sin(2 * pi * t), "phi": 0.3, "length": 0.12 + 0.02 * sin(2 * pi * t)},
        {"theta": 0.4, "phi": 2.0, "length": 0.12},
        {"theta": 0.5 + 0.2 * cos(2 * pi * t), "phi": -1.5, "length": 0.09},
    ]
    lines.append(json.dumps({"segments": segs}))
fk = subprocess.run([f"{build}/pcc-ik", "fk"], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
poses = [json.loads(s) for s in fk.stdout.splitlines()]

lc = lcm.LCM(url)
configs, statuses = [], []
lc.subscribe("PCC_CONFIGURATION", lambda ch, d: configs.append(configuration_t.decode(d)))
lc.subscribe("PCC_STATUS", lambda ch, d: statuses.append(status_t.decode(d)))
deadline = time.time() + 5
while not configs and time.time() < deadline:
    lc.handle_timeout(50)
if not configs:
    sys.exit("daemon_demo: pcc-ikd does not answer on " + url)

start = time.time()
for k, p in enumerate(poses):
    m = target_pose_t()
    m.utime, m.seq = int(time.time() * 1e6), k
    m.position, m.orientation = p["position"], p["orientation"]
    lc.publish("PCC_TARGET", m.encode())
    while (wait := start + (k + 1) / RATE - time.time()) > 0:
        lc.handle_timeout(max(0, int(wait * 1000)))  # ms; keeps this process off the CPU
end = time.time() + 0.3
while time.time() < end:
    lc.handle_timeout(10)

answered = {c.target_seq for c in configs if c.target_seq >= 0 and c.status == 0}
first = {}
for c in configs:  # the first answer to each target
    if c.status == 0 and c.target_seq >= 0 and c.target_seq not in first:
        first[c.target_seq] = c
lat = sorted(c.utime - c.solve_start_utime for c in first.values())
names = {0: "OK", 1: "NO_TARGET", 2: "STALE_TARGET", 3: "UNREACHABLE", 4: "INVALID_TARGET"}
counts = {}
for c in configs:
    counts[names.get(c.status, c.status)] = counts.get(names.get(c.status, c.status), 0) + 1
during = [h for h in statuses if h.solve_p50_us > 0]  # heartbeats while the stream ran
s = during[len(during) // 2] if during else (statuses[-1] if statuses else None)
print(f"sent {n} targets at {RATE} Hz; {len(answered)} answered OK (the latest target wins when two arrive"
      f" within one tick); {len(configs)} configurations received")
print("statuses:", ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
if lat:
    print(f"solve-to-publish latency (us): p50 {lat[len(lat) // 2]}, p99 {lat[int(0.99 * (len(lat) - 1))]}, max {lat[-1]}")
if s:
    print(f"heartbeat (mid-stream): rate {s.rate_hz:.1f} Hz, missed ticks {s.missed_ticks}, tick jitter p50 {s.jitter_p50_us:.1f} us,"
          f" p99 {s.jitter_p99_us:.1f} us, max {s.jitter_max_us:.1f} us; solve p50 {s.solve_p50_us:.1f} us,"
          f" p99 {s.solve_p99_us:.1f} us")
