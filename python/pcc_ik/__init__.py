"""pcc-ik in Python: closed-form PCC kinematics and the minimal-change IK solver
for three-segment continuum robots (Li, Myszka and Murray, "The Kinematics of
Constant Curvature Continuum Robots Through Three Segments", IEEE RA-L 9(3),
2024; equation numbers below refer to it).

The same C++ library as `pcc-ik` and `pcc-ikd`. SI units: metres, radians;
quaternions are (w, x, y, z); a configuration is a (3, 3) array with one row
(theta [rad], phi [rad], length [m]) per segment, base to tip.

    import pcc_ik
    config = pcc_ik.load_config("config/default.yaml")
    solver = pcc_ik.Solver(config)
    fk = pcc_ik.fk(config, [0.4, 0.7, 0.5], [0.3, -1.2, 2.0], [0.12, 0.11, 0.09])
    r = solver.solve(fk.position, fk.orientation)
    r.status, r.configuration, r.cost
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from . import _core
from ._core import Actuators, Config, Robot, SegmentLimits, SolverOptions, SolveResult, load_config, parse_config

__all__ = [
    "Actuators", "AllSolutions", "BatchResult", "Config", "FkResult", "Robot", "SegmentLimits", "SolveResult",
    "Solver", "SolverOptions", "TipCircle", "TipSphere", "WorkspaceMap", "actuator_inverse", "actuator_lengths",
    "box_grid", "fk", "load_config", "parse_config", "random_orientations", "status_name", "tip_circle", "tip_sphere",
    "workspace", "STATUS_OK",
]
__version__ = "0.4.0"

ArrayLike = npt.ArrayLike
STATUS_OK = 0  # solve_batch's status code of an exact answer within every limit


def status_name(code: int) -> str:
    """The CLI's word for a status code of `solve_batch` ('ok', 'out_of_reach',
    'no_solution_in_limits', 'invalid', 'budget_exceeded', 'search_stopped',
    'internal_error')."""
    return _core.status_name(int(code))


def _array(value: ArrayLike, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """`value` as a C-contiguous float64 array of `shape` (-1: any length),
    finite, or a ValueError that names the argument."""
    try:
        a = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be an array of numbers: {e}") from None
    if a.ndim != len(shape) or any(want not in (-1, got) for want, got in zip(shape, a.shape)):
        dims = ["N" if s == -1 else str(s) for s in shape]
        want = "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds a non-finite number")
    return a


def _config(config: Any) -> Config:
    if not isinstance(config, Config):
        raise TypeError(f"expected a pcc_ik.Config (pcc_ik.load_config(path)), got {type(config).__name__}")
    return config


def _configurations(value: ArrayLike, name: str) -> tuple[np.ndarray, bool]:
    """A (3, 3) or (N, 3, 3) array of configurations as (N, 9), and whether one was given."""
    if np.ndim(value) == 2:
        return _array(value, name, (3, 3)).reshape(1, 9), True
    return _array(value, name, (-1, 3, 3)).reshape(-1, 9), False


@dataclass(frozen=True)
class FkResult:
    """Forward kinematics, Eqs. (1)-(8): the tip pose in the base frame B.
    Arrays have a leading N axis when N configurations were given."""

    position: np.ndarray     # (3,) or (N, 3) p_BT [m]
    orientation: np.ndarray  # (4,) or (N, 4) unit quaternion (w, x, y, z), w >= 0
    rotation: np.ndarray     # (3, 3) or (N, 3, 3) R_BT
    tips: np.ndarray         # (3, 3) or (N, 3, 3) the tip position of each segment [m], base to tip


def fk(config: Config, theta: ArrayLike, phi: ArrayLike, length: ArrayLike) -> FkResult:
    """Forward kinematics (Eqs. (1)-(8)) of one configuration (three arrays of
    3: theta [rad], phi [rad], length [m] per segment) or of N (three (N, 3)
    arrays). The numbers are those of `pcc-ik fk`, bit for bit. `config` is
    the robot (its limits are not applied: FK is defined for any lengths > 0
    and theta in [0, 2 pi))."""
    _config(config)
    single = np.ndim(theta) == 1
    shape = (3,) if single else (-1, 3)
    t = _array(theta, "theta", shape).reshape(-1, 3)
    p = _array(phi, "phi", shape).reshape(-1, 3)
    L = _array(length, "length", shape).reshape(-1, 3)
    if not (t.shape == p.shape == L.shape):
        raise ValueError(f"theta, phi and length must have one shape, got {t.shape}, {p.shape} and {L.shape}")
    if np.any(L <= 0):
        raise ValueError("length must be > 0 [m]")
    if np.any((t < 0) | (t >= 2 * np.pi)):
        raise ValueError("theta must be in [0, 2 pi) [rad]")
    pos, quat, rot, tips = _core._fk(t, p, L)
    if single:
        return FkResult(pos[0], quat[0], rot[0], tips[0])
    return FkResult(pos, quat, rot, tips)


@dataclass(frozen=True)
class BatchResult:
    """Answers of `Solver.solve_batch`, one per pose."""

    status: np.ndarray         # (N,) uint8 codes: STATUS_OK, else status_name(code) says why
    configuration: np.ndarray  # (N, 3, 3): the answer, or the start when not ok
    cost: np.ndarray           # (N,) J against each pose's start; NaN when not ok
    solve_ns: np.ndarray       # (N,) int64 wall time of each solve [ns]

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool: exact within every limit."""
        return self.status == STATUS_OK


@dataclass(frozen=True)
class AllSolutions:
    """Every isolated exact solution of an all-inextensible robot."""

    status: str
    configurations: list[np.ndarray]  # each (3, 3)
    cost: list[float]
    within_limits: list[bool]
    best: Optional[int]  # index of the least-J solution within limits
    error: Optional[str]


class Solver(_core._Solver):
    """The minimal-change three-segment IK solver of the configuration: of all
    exact solutions for a tip pose (the tip sphere of Eq. (48) and the
    three-parameter family of Sec. V, Eqs. (43)-(46)), the one closest to the
    previous configuration in J = sum_i w_b |b_i - b'_i|^2 + w_L ((L_i - L'_i) /
    L_nom,i)^2, within the robot's limits and the actuator limits. Stateless
    between calls; one Solver may be used from several threads."""

    def __init__(self, config: Config) -> None:
        super().__init__(_config(config))
        self._initial = np.ascontiguousarray(config.robot.initial, dtype=np.float64).reshape(9)
        self._config = config

    @property
    def config(self) -> Config:
        return self._config

    def _previous(self, previous: Optional[ArrayLike]) -> np.ndarray:
        if previous is None:
            return self._initial
        return _array(previous, "previous", (3, 3)).reshape(9)

    def solve(self, position: ArrayLike, orientation: ArrayLike, previous: Optional[ArrayLike] = None) -> SolveResult:
        """One target: position p_BT [m] (3,), orientation a unit quaternion
        (w, x, y, z) (4,), from `previous` ((3, 3); robot.initial when None).
        The answer equals `pcc-ik solve` for the same line with that previous."""
        return self._solve(_array(position, "position", (3,)), _array(orientation, "orientation", (4,)),
                           self._previous(previous))

    def solve_all(self, position: ArrayLike, orientation: ArrayLike,
                  previous: Optional[ArrayLike] = None) -> AllSolutions:
        """Robots whose three lengths are all fixed: every isolated exact
        solution (status 'invalid' for other robots), as `pcc-ik solve --all`."""
        d = self._solve_all(_array(position, "position", (3,)), _array(orientation, "orientation", (4,)),
                            self._previous(previous))
        sols = d["solutions"]
        return AllSolutions(d["status"], [s["configuration"] for s in sols], [s["cost"] for s in sols],
                            [s["within_limits"] for s in sols], d["best"], d["error"])

    def solve_batch(self, positions: ArrayLike, orientations: ArrayLike, previous: Optional[ArrayLike] = None,
                    chain: bool = False, threads: int = 1) -> BatchResult:
        """N targets at once, without the GIL, on `threads` threads: positions
        (N, 3) [m], orientations (N, 4) (w, x, y, z). `previous`: None
        (robot.initial for every pose), one (3, 3) configuration for every
        pose, or (N, 3, 3), one per pose. `chain=True` solves a trajectory step
        by step, each pose from the answer to the one before (the first from
        `previous`), as `pcc-ik solve` tracks a file; it runs on one thread.
        Each answer equals `solve` of that pose from its start, for any
        thread count."""
        p = _array(positions, "positions", (-1, 3))
        q = _array(orientations, "orientations", (-1, 4))
        if p.shape[0] != q.shape[0]:
            raise ValueError(f"positions and orientations must have one length, got {p.shape[0]} and {q.shape[0]}")
        if not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
        if chain and threads != 1:
            raise ValueError("chain=True solves one pose after another: threads must be 1")
        n = p.shape[0]
        if previous is None:
            prev, shared = self._initial.reshape(1, 9), True
        else:
            prev, shared = _configurations(previous, "previous")
            if not shared and prev.shape[0] != n:
                raise ValueError(f"previous must be (3, 3) or ({n}, 3, 3), got {np.shape(previous)}")
            if chain and not shared:
                raise ValueError("chain=True starts from one configuration: previous must be (3, 3)")
        start = 2 if chain else (0 if shared else 1)  # pcc::BatchStart
        status, configuration, cost, solve_ns = self._solve_batch(p, q, np.ascontiguousarray(prev), start, int(threads))
        return BatchResult(status, configuration, cost, solve_ns)


def actuator_lengths(config: Config, configuration: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The actuator map (docs/actuators.md): tendon or chamber lengths [m] and
    their displacements [m] against the straight robot at nominal lengths, for
    one configuration (3, 3) -> (A,), (A,) or N (N, 3, 3) -> (N, A), (N, A)."""
    q, single = _configurations(configuration, "configuration")
    if _config(config).actuators.count == 0:
        raise ValueError(f"{config.source} has no actuators section")
    lengths, displacement = _core._actuator_forward(config, np.ascontiguousarray(q))
    return (lengths[0], displacement[0]) if single else (lengths, displacement)


def actuator_inverse(config: Config, lengths: ArrayLike) -> tuple[np.ndarray, float]:
    """The configuration (3, 3) from measured actuator lengths [m] (one per
    actuator, in the configured order), by linear least squares on the
    offset-line map, and the RMS residual [m]. ValueError when the lengths
    cannot determine a configuration."""
    cfg = _config(config)
    if cfg.actuators.count == 0:
        raise ValueError(f"{cfg.source} has no actuators section")
    l = _array(lengths, "lengths", (cfg.actuators.count,))
    status, configuration, residual = _core._actuator_inverse(cfg, l)
    if status != "ok":
        raise ValueError(f"the actuators cannot determine a configuration: {status}")
    return configuration, residual


def _rotation(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.ascontiguousarray([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _frames(position: ArrayLike, orientation: ArrayLike, base_position: Optional[ArrayLike],
            base_orientation: Optional[ArrayLike]) -> tuple[np.ndarray, ...]:
    pb = _array(position, "position", (3,))
    qb = _array(orientation, "orientation", (4,))
    pa = np.zeros(3) if base_position is None else _array(base_position, "base_position", (3,))
    qa = np.array([1.0, 0, 0, 0]) if base_orientation is None else _array(base_orientation, "base_orientation", (4,))
    for name, q in (("orientation", qb), ("base_orientation", qa)):
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise ValueError(f"{name} must be a unit quaternion (w, x, y, z), |q| = {np.linalg.norm(q)}")
    return _rotation(qa), pa, _rotation(qb), pb


@dataclass(frozen=True)
class TipSphere:
    """The tip sphere, Eq. (48): tips 1 and 2 of every three-segment robot from
    frame a to frame b are equidistant from `center`. status (Sec. VI-B):
    'ok', 'coincident_ends' (radius 0), 'coplanar' (the tips lie in the plane
    through d_a with normal `plane_normal`), 'singular'."""

    status: str
    center: np.ndarray
    radius: float
    plane_normal: np.ndarray


@dataclass(frozen=True)
class TipCircle:
    """The tip circle, Eq. (42): the middle tips of every two-segment robot
    from frame a to frame b. status 'ok' or a degenerate case of Sec. VI-A."""

    status: str
    center: np.ndarray
    normal: np.ndarray
    radius: float


def tip_sphere(position: ArrayLike, orientation: ArrayLike, base_position: Optional[ArrayLike] = None,
               base_orientation: Optional[ArrayLike] = None) -> TipSphere:
    """The tip sphere (Eq. (48)) of the three-segment robots from the base
    frame a (identity at the origin by default) to the tip frame b."""
    Ra, pa, Rb, pb = _frames(position, orientation, base_position, base_orientation)
    return TipSphere(*_core._tip_sphere(Ra, pa, Rb, pb))


def tip_circle(position: ArrayLike, orientation: ArrayLike, base_position: Optional[ArrayLike] = None,
               base_orientation: Optional[ArrayLike] = None) -> TipCircle:
    """The tip circle (Eq. (42)) of the two-segment robots from frame a to
    frame b (Eq. (32) must hold for b to be reachable by two segments)."""
    Ra, pa, Rb, pb = _frames(position, orientation, base_position, base_orientation)
    return TipCircle(*_core._tip_circle(Ra, pa, Rb, pb))


def random_orientations(count: int, seed: int) -> np.ndarray:
    """`count` orientations uniform on SO(3) from `seed` (Shoemake's method on
    a splitmix64 stream, computed in C++): (count, 4) quaternions (w, x, y, z)
    with w >= 0, the same on every machine, in `workspace` and `pcc-ik
    workspace` alike."""
    if not isinstance(count, (int, np.integer)) or count < 1:
        raise ValueError(f"orientations must be an integer >= 1, got {count!r}")
    if not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise ValueError(f"seed must be an integer in [0, 2**64), got {seed!r}")
    return _core._random_orientations(int(count), int(seed))


def box_grid(lower: ArrayLike, upper: ArrayLike, counts: Sequence[int]) -> np.ndarray:
    """The points of a box grid [m], counts = (nx, ny, nz), as (nx * ny * nz, 3)
    with x slowest (reshape a map's arrays to (nx, ny, nz)); coordinate
    lower + (upper - lower) * i / (n - 1), the same doubles as `pcc-ik
    workspace --lower --upper --counts`."""
    lo = _array(lower, "lower", (3,))
    hi = _array(upper, "upper", (3,))
    if np.any(hi < lo):
        raise ValueError("upper must not be below lower on any axis")
    c = [int(n) for n in counts]
    if len(c) != 3 or any(n < 1 or n > 4096 for n in c):
        raise ValueError(f"counts must be three integers in [1, 4096], got {counts!r}")
    return _core._box_grid(lo, hi, c[0], c[1], c[2])


@dataclass(frozen=True)
class WorkspaceMap:
    """A workspace map: for each position, the share of the orientations that
    the robot reaches exactly within every limit (solved from `start`)."""

    positions: np.ndarray       # (M, 3) [m]
    reached: np.ndarray         # (M,) int32: orientations reached
    reachable_share: np.ndarray # (M,) reached / K
    least_cost: np.ndarray      # (M,) least J from `start` among the reached ones; NaN when none
    orientations: np.ndarray    # (K, 4) the orientations tried
    start: np.ndarray           # (3, 3)
    seed: int


def _workspace_orientations(orientations: Union[int, ArrayLike], seed: int) -> np.ndarray:
    """K seeded orientations (an int) or the given (K, 4) unit quaternions."""
    if isinstance(orientations, (int, np.integer)):
        return random_orientations(int(orientations), seed)
    q = _array(orientations, "orientations", (-1, 4))
    if np.any(np.abs(np.linalg.norm(q, axis=1) - 1.0) > 1e-3):
        raise ValueError("orientations must be unit quaternions (w, x, y, z)")
    return q


def workspace(config: Config, positions: ArrayLike, orientations: Union[int, ArrayLike] = 64, seed: int = 0,
              start: Optional[ArrayLike] = None, threads: int = 1) -> WorkspaceMap:
    """The workspace map of `positions` (M, 3) [m]: for each, how many of K
    orientations (an int: uniform on SO(3) from `seed`; or a (K, 4) array)
    the robot reaches exactly within every limit, solved from `start`
    ((3, 3); robot.initial when None), and the least-change cost J from
    `start` among them. solver.budget_us is not applied (a map must not
    depend on the machine's load). The result does not depend on `threads`,
    and `pcc_ik.dask.workspace` gives the same for any chunking."""
    cfg = _config(config)
    p = _array(positions, "positions", (-1, 3))
    q = _workspace_orientations(orientations, seed)
    s = np.ascontiguousarray(cfg.robot.initial if start is None else _array(start, "start", (3, 3)))
    if not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    solver = Solver(cfg)
    reached, least = solver._workspace(p, q, s.reshape(9), int(threads))
    return WorkspaceMap(p, reached, reached / q.shape[0], least, q, s, int(seed))
