"""Workspace maps on a Dask cluster: `pcc_ik.dask.workspace` is
`pcc_ik.workspace` with the positions cut into chunks, one `solve` pass per
chunk on a worker, the result written to a Zarr store. Each position's answer
depends only on that position, the orientations and the start, so the map is
the same as the single-process call for any chunking and any cluster.

    from dask.distributed import Client, LocalCluster
    client = Client(LocalCluster(n_workers=2, threads_per_worker=1))
    m = pcc_ik.dask.workspace(config, positions, orientations=256, seed=1,
                              client=client, chunk=4096, store="map.zarr")

On a lab's cluster, give `client=Client("tcp://scheduler:8786")`, or a
`dask_jobqueue.SLURMCluster(...)`'s client (docs/python.md). Needs the
`dask` extra: `pip install './python[dask]'`.
"""

from __future__ import annotations

from typing import Any, Optional, Union

import numpy as np

from . import Config, Solver, WorkspaceMap, _array, _config, _workspace_orientations

__all__ = ["workspace"]


def _chunk_map(positions: np.ndarray, yaml_text: str, source: str, orientations: np.ndarray, start: np.ndarray,
               threads: int) -> np.ndarray:
    """One chunk on a worker: (n, 3) positions -> (n, 2) [reached, least_cost]."""
    from . import parse_config

    solver = Solver(parse_config(yaml_text, source))
    p = np.ascontiguousarray(positions, dtype=np.float64)
    reached, least = solver._workspace(p, orientations, start, threads)
    return np.stack([reached.astype(np.float64), least], axis=1)


def workspace(config: Config, positions: Any, orientations: Union[int, Any] = 64, seed: int = 0,
              start: Optional[Any] = None, client: Any = None, chunk: int = 1024, threads_per_task: int = 1,
              store: Optional[str] = None) -> WorkspaceMap:
    """`pcc_ik.workspace` on Dask. `positions`: (M, 3) [m], a NumPy or Dask
    array; `chunk`: positions per task; `client`: a `dask.distributed.Client`
    (None: Dask's current scheduler). With `store`, the arrays `positions`,
    `reached`, `reachable_share`, `least_cost` and `orientations` are written
    to that Zarr store (a path) by the workers, and read back for the result."""
    import dask.array as da

    cfg = _config(config)
    if not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be an integer >= 1, got {chunk!r}")
    if isinstance(positions, da.Array):
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise ValueError(f"positions must have shape (N, 3), got {positions.shape}")
        p = positions.astype(np.float64).rechunk((int(chunk), 3))
    else:
        p = da.from_array(_array(positions, "positions", (-1, 3)), chunks=(int(chunk), 3))
    q = _workspace_orientations(orientations, seed)
    s = np.ascontiguousarray(cfg.robot.initial if start is None else _array(start, "start", (3, 3))).reshape(9)
    out = p.map_blocks(_chunk_map, cfg.yaml_text, cfg.source, q, s, int(threads_per_task),
                       chunks=(p.chunks[0], (2,)), dtype=np.float64, meta=np.empty((0, 2)))
    reached = out[:, 0].astype(np.int32)
    least = out[:, 1]
    share = out[:, 0] / q.shape[0]
    compute_kw = {} if client is None else {"scheduler": client}
    if store is None:
        p_np, r_np, s_np, l_np = da.compute(p, reached, share, least, **compute_kw)
    else:
        import zarr

        root = zarr.open_group(store, mode="w")
        root.attrs.update({"config": cfg.source, "seed": int(seed), "orientations": int(q.shape[0]),
                           "units": {"positions": "m", "least_cost": "J (solver cost)"}})
        root.create_array("orientations", data=q)
        root.create_array("start", data=s.reshape(3, 3))
        targets = [(p, "positions"), (reached, "reached"), (share, "reachable_share"), (least, "least_cost")]
        arrays = [da.to_zarr(a, store, component=name, overwrite=True, compute=False) for a, name in targets]
        da.compute(*arrays, **compute_kw)
        p_np, r_np, s_np, l_np = (np.asarray(zarr.open_array(store, path=name, mode="r")[:]) for _, name in targets)
    return WorkspaceMap(np.asarray(p_np), np.asarray(r_np, dtype=np.int32), np.asarray(s_np), np.asarray(l_np), q,
                        s.reshape(3, 3), int(seed))
