"""Plots of workspace maps (matplotlib; the `plot` extra)."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from . import WorkspaceMap

__all__ = ["workspace_slice"]

_AXES = {"x": 0, "y": 1, "z": 2}


def workspace_slice(m: WorkspaceMap, counts: Sequence[int], path: str, axis: str = "y",
                    index: Optional[int] = None, title: Optional[str] = None) -> str:
    """Writes a PNG of one slice of a map over a box grid (`pcc_ik.box_grid(...,
    counts)`): the reachable share of the orientations at every grid point of
    the plane `axis` = its `index`-th value (the middle one by default), as an
    image over the other two axes [m]. Returns `path`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if axis not in _AXES:
        raise ValueError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    c = [int(n) for n in counts]
    if len(c) != 3 or c[0] * c[1] * c[2] != m.positions.shape[0]:
        raise ValueError(f"counts {counts!r} do not match the map's {m.positions.shape[0]} positions")
    a = _AXES[axis]
    i = c[a] // 2 if index is None else int(index)
    if not 0 <= i < c[a]:
        raise ValueError(f"index must be in [0, {c[a]}), got {index!r}")
    share = np.take(m.reachable_share.reshape(c), i, axis=a)
    pos = np.take(m.positions.reshape(c + [3]), i, axis=a)
    u, v = [k for k in range(3) if k != a]
    names = "xyz"
    extent = (pos[0, 0, u], pos[-1, 0, u], pos[0, 0, v], pos[0, -1, v])
    fig, ax = plt.subplots(figsize=(6, 5), dpi=120)
    im = ax.imshow(share.T, origin="lower", extent=extent, vmin=0.0, vmax=1.0, cmap="viridis", aspect="equal",
                   interpolation="nearest")
    fig.colorbar(im, ax=ax, label=f"share of {m.orientations.shape[0]} orientations reached")
    ax.set_xlabel(f"{names[u]} [m]")
    ax.set_ylabel(f"{names[v]} [m]")
    ax.set_title(title or f"workspace, {names[a]} = {pos[0, 0, a]:.3f} m (seed {m.seed})")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
