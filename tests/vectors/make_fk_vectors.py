#!/usr/bin/env python3
"""Regenerates tests/vectors/fk_vectors.json: FK test vectors shared by the C++
(test_segment) and Python (tools/tests) suites. The expected poses come from
`pcc-ik fk`. Usage: make_fk_vectors.py BUILD_DIR > tests/vectors/fk_vectors.json"""
import json
import random
import subprocess
import sys
from math import pi

rng = random.Random(20240301)
cases = [
    [(0.0, 0.0, 0.12), (0.0, 0.0, 0.12), (0.0, 0.0, 0.09)],                   # straight home pose
    [(1e-9, 0.4, 0.12), (1e-7, -2.0, 0.12), (1e-5, 1.0, 0.09)],               # near straight
    [(0.6, 0.0, 0.12), (0.6, pi, 0.12), (0.3, pi / 2, 0.09)],                 # S-shape, then a bend
    [(pi / 2, 0.0, 0.12), (pi / 2, 0.0, 0.12), (0.0, 0.0, 0.09)],             # half turn in a plane
    [(3.0, 1.0, 0.1), (2.5, -2.5, 0.15), (1.0, 3.14, 0.06)],                  # large bends
    [(0.5, 0.3, 0.1)],                                                         # one segment
    [(0.5, 0.3, 0.1), (0.7, -1.2, 0.08)],                                      # two segments
]
for _ in range(25):
    cases.append([(rng.uniform(0, 3.0), rng.uniform(-pi, pi), rng.uniform(0.05, 0.2)) for _ in range(3)])
lines = [json.dumps({"segments": [{"theta": t, "phi": p, "length": L} for t, p, L in c]}) for c in cases]
out = subprocess.run([f"{sys.argv[1]}/pcc-ik", "fk"], input="\n".join(lines) + "\n", capture_output=True, text=True,
                     check=True)
vectors = []
for line, res in zip(lines, out.stdout.splitlines()):
    r = json.loads(res)
    vectors.append({"segments": json.loads(line)["segments"], "position": r["position"],
                    "orientation": r["orientation"], "tips": r["tips"]})
json.dump({"description": "FK test vectors (SI units; orientation is a unit quaternion w, x, y, z with w >= 0), "
                          "checked by both test suites", "vectors": vectors}, sys.stdout, indent=1)
print()
