"""pcc_ik.Solver.solve_batch against the C++ bench_solver on the same solves,
side by side in one run (this machine's speed drifts: alternate rounds).

    build/pyvenv/bin/python bench/bench_python.py [--bench build/release/bench/bench_solver] [--rounds 3]

Classes (bench_solver writes their cases, PCC_BENCH_CASES_DIR):
  tracking        BM_MinimalChangeSolve: 4000 steps of a 1 kHz stream, each from
                  the answer before (solve_batch(chain=True));
  far_extensible  BM_FarJump/Extensible: 200 far jumps, each from its own previous.
Per pose: C++ is bench_solver's mean_ns (the solver's own clock, per solve);
Python is the batch call's wall time / N, which includes the binding, the
array conversions and (threads = 2) starting a thread. Each round runs C++
then Python; the table gives the median over rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import pcc_ik

REPO = Path(__file__).resolve().parents[1]
FILTERS = {"tracking": "^BM_MinimalChangeSolve$", "far_extensible": "^BM_FarJump/Extensible/"}


def cpp_round(bench: Path, cases_dir: str) -> dict[str, float]:
    out = subprocess.run([str(bench), "--benchmark_filter=" + "|".join(FILTERS.values()), "--benchmark_format=json"],
                         env={**os.environ, "PCC_BENCH_CASES_DIR": cases_dir}, capture_output=True, text=True,
                         check=True)
    rows = json.loads(out.stdout)["benchmarks"]
    means = {}
    for name, pattern in FILTERS.items():
        prefix = pattern.strip("^$")
        row = next(r for r in rows if r["name"].startswith(prefix))
        means[name] = float(row["mean_ns"])
    return means


def load(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lines = [json.loads(l) for l in path.read_text().splitlines()]
    P = np.array([l["position"] for l in lines])
    Q = np.array([l["orientation"] for l in lines])
    prev = np.array([l["previous"] for l in lines if "previous" in l])
    return P, Q, prev


def python_round(solver: pcc_ik.Solver, cases: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
                 ) -> dict[str, float]:
    out = {}
    P, Q, start = cases["tracking"]
    t0 = time.perf_counter_ns()
    r = solver.solve_batch(P, Q, previous=start[0], chain=True)
    out["tracking"] = (time.perf_counter_ns() - t0) / len(P)
    assert r.ok.all()
    P, Q, prev = cases["far_extensible"]
    for threads in (1, 2):
        t0 = time.perf_counter_ns()
        r = solver.solve_batch(P, Q, previous=prev, threads=threads)
        out[f"far_extensible/{threads}"] = (time.perf_counter_ns() - t0) / len(P)
        assert r.ok.all()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", default=str(REPO / "build" / "release" / "bench" / "bench_solver"))
    ap.add_argument("--config", default=str(REPO / "config" / "default.yaml"))
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    solver = pcc_ik.Solver(pcc_ik.load_config(args.config))
    cpp: list[dict[str, float]] = []
    py: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory() as d:
        for k in range(args.rounds):
            cpp.append(cpp_round(Path(args.bench), d))
            if k == 0:
                cases = {name: load(Path(d) / f"{name}.jsonl") for name in FILTERS}
            py.append(python_round(solver, cases))

    def med(rows: list[dict[str, float]], key: str) -> float:
        return statistics.median(r[key] for r in rows)

    print(f"| class [us per pose] | C++ bench_solver | solve_batch, 1 thread | ratio | solve_batch, 2 threads | "
          f"speed-up 2 / 1 |")
    print("| --- | --- | --- | --- | --- | --- |")
    t_cpp, t_py = med(cpp, "tracking"), med(py, "tracking")
    print(f"| tracking (chain) | {t_cpp / 1e3:.2f} | {t_py / 1e3:.2f} | {t_py / t_cpp:.3f} | (one thread) | |")
    f_cpp, f1, f2 = med(cpp, "far_extensible"), med(py, "far_extensible/1"), med(py, "far_extensible/2")
    print(f"| far jumps | {f_cpp / 1e3:.1f} | {f1 / 1e3:.1f} | {f1 / f_cpp:.3f} | {f2 / 1e3:.1f} | {f1 / f2:.2f} |")
    print(f"rounds: {args.rounds}; per round, C++ mean_ns then Python wall / N "
          f"(tracking {[round(r['tracking']) for r in py]}, C++ {[round(r['tracking']) for r in cpp]})")


if __name__ == "__main__":
    main()
