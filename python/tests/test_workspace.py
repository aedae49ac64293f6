"""Workspace maps: seeded orientations, the map against single solves, the
CLI's Zarr store, and the same map from a two-worker Dask LocalCluster for
two chunkings."""

import subprocess

import numpy as np
import pytest

import pcc_ik
from conftest import CONFIGS, PCC_IK, cases


def test_random_orientations_are_seeded_unit_and_uniform():
    q = pcc_ik.random_orientations(4000, 1)
    assert q.shape == (4000, 4) and np.array_equal(q, pcc_ik.random_orientations(4000, 1))
    assert not np.array_equal(q, pcc_ik.random_orientations(4000, 2))
    assert np.abs(np.linalg.norm(q, axis=1) - 1).max() < 1e-15 and np.all(q[:, 0] >= 0)
    # Uniform on SO(3): E[R] = 0; each entry's sample mean has sd sqrt(1/3 / K) = 0.009.
    w, x, y, z = q.T
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    assert np.abs(R.mean(axis=2)).max() < 0.05
    with pytest.raises(ValueError, match="orientations must be an integer >= 1"):
        pcc_ik.random_orientations(0, 1)


def positions(n, seed=0):
    return np.random.default_rng(seed).uniform([-0.25, -0.25, -0.05], [0.25, 0.25, 0.4], (n, 3))


def test_the_map_counts_exact_in_limit_answers(default_config):
    P = positions(12)
    m = pcc_ik.workspace(default_config, P, orientations=10, seed=4)
    solver = pcc_ik.Solver(default_config)
    for i, p in enumerate(P):
        costs = [r.cost for r in (solver.solve(p, q) for q in m.orientations) if r.status == "ok"]
        assert m.reached[i] == len(costs) and m.reachable_share[i] == len(costs) / 10
        assert (np.isnan(m.least_cost[i]) and not costs) or m.least_cost[i] == min(costs)
    assert 0 < m.reached.sum() < 120  # some poses are reached, some are not
    start = pcc_ik.workspace(default_config, P[:3], 10, seed=4, start=np.array(m.start) + [[0.2, 0, 0]] * 3)
    assert not np.array_equal(start.least_cost, m.least_cost[:3], equal_nan=True)


def test_the_map_ignores_the_solvers_time_budget(default_config):
    # 1 us would cut most solves; a map must not depend on the machine's load.
    text = default_config.yaml_text.replace("weights: {bending: 1.0, length: 1.0}",
                                            "weights: {bending: 1.0, length: 1.0}\n  budget_us: 1")
    budgeted = pcc_ik.parse_config(text, "budgeted")
    assert budgeted.solver.budget_us == 1.0
    P = positions(8, seed=3)
    a = pcc_ik.workspace(default_config, P, 6, seed=2)
    b = pcc_ik.workspace(budgeted, P, 6, seed=2)
    assert np.array_equal(a.reached, b.reached) and np.array_equal(a.least_cost, b.least_cost, equal_nan=True)
    assert a.reached.sum() > 0


def test_the_map_does_not_depend_on_threads(default_config):
    P = positions(max(16, cases() // 10), seed=1)
    one = pcc_ik.workspace(default_config, P, 12, seed=5, threads=1)
    two = pcc_ik.workspace(default_config, P, 12, seed=5, threads=2)
    assert np.array_equal(one.reached, two.reached) and np.array_equal(one.least_cost, two.least_cost, equal_nan=True)


def test_the_cli_writes_the_same_map_as_zarr(default_config, tmp_path):
    import zarr

    lower, upper, counts = [-0.2, -0.1, 0.0], [0.2, 0.1, 0.35], [5, 3, 4]
    out = tmp_path / "map.zarr"
    p = subprocess.run([str(PCC_IK), "workspace", "--config", str(CONFIGS["default"]), "--lower", "-0.2,-0.1,0",
                        "--upper", "0.2,0.1,0.35", "--counts", "5,3,4", "--orientations", "9", "--seed", "3",
                        "--threads", "2", "--output", str(out)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    g = zarr.open_group(str(out), mode="r")
    m = pcc_ik.workspace(default_config, pcc_ik.box_grid(lower, upper, counts), 9, seed=3)
    assert np.array_equal(g["positions"][:].reshape(-1, 3), m.positions)
    assert np.array_equal(g["orientations"][:], m.orientations)
    assert np.array_equal(g["reached"][:].ravel(), m.reached)
    assert np.array_equal(g["reachable_share"][:].ravel(), m.reachable_share)
    assert np.array_equal(g["least_cost"][:].ravel(), m.least_cost, equal_nan=True)
    assert g.attrs["seed"] == 3 and g.attrs["counts"] == counts
    again = subprocess.run([str(PCC_IK), "workspace", "--config", str(CONFIGS["default"]), "--lower", "0,0,0",
                            "--upper", "0,0,0", "--counts", "1,1,1", "--output", str(out)],
                           capture_output=True, text=True)
    assert again.returncode == 1 and "exists" in again.stderr
    bad = subprocess.run([str(PCC_IK), "workspace", "--config", str(CONFIGS["default"]), "--lower", "0,0",
                          "--upper", "0,0,0", "--counts", "1,1,1", "--output", str(tmp_path / "x.zarr")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "--lower takes three numbers" in bad.stderr


def test_dask_gives_the_same_map_for_two_chunkings(default_config, tmp_path):
    import zarr
    from dask.distributed import Client, LocalCluster

    import pcc_ik.dask

    P = positions(max(40, cases() // 5), seed=2)
    single = pcc_ik.workspace(default_config, P, 8, seed=6)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        a = pcc_ik.dask.workspace(default_config, P, 8, seed=6, client=client, chunk=7)
        b = pcc_ik.dask.workspace(default_config, P, 8, seed=6, client=client, chunk=16,
                                  store=str(tmp_path / "map.zarr"))
    for m in (a, b):
        assert np.array_equal(m.reached, single.reached)
        assert np.array_equal(m.reachable_share, single.reachable_share)
        assert np.array_equal(m.least_cost, single.least_cost, equal_nan=True)
        assert np.array_equal(m.positions, P)
    g = zarr.open_group(str(tmp_path / "map.zarr"), mode="r")
    assert np.array_equal(g["reached"][:], single.reached) and g["reached"].chunks == (16,)
    assert np.array_equal(g["orientations"][:], single.orientations)


def test_a_slice_plot_is_written(default_config, tmp_path):
    import pcc_ik.plot

    counts = [6, 3, 5]
    m = pcc_ik.workspace(default_config, pcc_ik.box_grid([-0.2, -0.2, 0], [0.2, 0.2, 0.35], counts), 6, seed=1)
    path = pcc_ik.plot.workspace_slice(m, counts, str(tmp_path / "slice.png"), axis="y")
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    with pytest.raises(ValueError, match="do not match"):
        pcc_ik.plot.workspace_slice(m, [2, 2, 2], str(tmp_path / "x.png"))
