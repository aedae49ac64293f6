"""A notebook-style tour of pcc_ik (pip install './python[dask,plot]'):
forward kinematics, one solve, a tracked trajectory in one batch call, and a
workspace map on a Dask cluster, with a slice of it as a PNG.

    python examples/python_workspace.py --config config/default.yaml --out out/python
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import pcc_ik
import pcc_ik.plot

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--config", default="config/default.yaml")
parser.add_argument("--out", default="out/python")
parser.add_argument("--counts", default="21,3,19", help="grid points per axis, NX,NY,NZ")
parser.add_argument("--orientations", type=int, default=64)
parser.add_argument("--dask", action="store_true", help="map on a two-worker LocalCluster")
args = parser.parse_args()
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)

# %% The robot and forward kinematics (Eqs. (1)-(8)).
config = pcc_ik.load_config(args.config)
print("segments:", config.robot.segments)
bent = np.array([[0.4, 0.3, 0.12], [0.7, -1.2, 0.11], [0.5, 2.0, 0.09]])  # (theta, phi, L) per segment
tip = pcc_ik.fk(config, bent[:, 0], bent[:, 1], bent[:, 2])
print("tip position [m]:", tip.position, "orientation (w, x, y, z):", tip.orientation)

# %% One solve from straight: the least-change exact solution within the limits.
solver = pcc_ik.Solver(config)
r = solver.solve(tip.position, tip.orientation)
print(r.status, "J =", r.cost, "certificate:", r.certificate)
again = pcc_ik.fk(config, r.configuration[:, 0], r.configuration[:, 1], r.configuration[:, 2])
print("FK of the answer misses the target by", np.linalg.norm(again.position - tip.position), "m")

# %% A trajectory in one call: each pose from the answer to the one before.
t = np.linspace(0.0, 1.0, 500)
path = np.repeat(bent[None], len(t), axis=0)
path[:, :, 0] += 0.2 * np.sin(2 * np.pi * t)[:, None]
poses = pcc_ik.fk(config, path[:, :, 0], path[:, :, 1], path[:, :, 2])
track = solver.solve_batch(poses.position, poses.orientation, previous=r.configuration, chain=True)
print(f"trajectory: {track.ok.sum()} of {len(t)} ok, median solve {np.median(track.solve_ns) / 1e3:.1f} us")

# %% A workspace map over a vertical slab: the share of orientations reached.
counts = [int(n) for n in args.counts.split(",")]
grid = pcc_ik.box_grid([-0.3, -0.02, -0.1], [0.3, 0.02, 0.42], counts)
start = time.perf_counter()
if args.dask:
    import pcc_ik.dask
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as c:
        m = pcc_ik.dask.workspace(config, grid, orientations=args.orientations, seed=1, client=c, chunk=256,
                                  store=str(out / "workspace.zarr"))
else:
    m = pcc_ik.workspace(config, grid, orientations=args.orientations, seed=1, threads=2)
seconds = time.perf_counter() - start
print(f"map: {len(grid)} positions x {args.orientations} orientations in {seconds:.1f} s, "
      f"{int(m.reached.sum())} poses reached")
png = pcc_ik.plot.workspace_slice(m, counts, str(out / "workspace_slice.png"), axis="y",
                                  title=f"{Path(args.config).name}: orientations reached, y = 0")
print("wrote", png)
