"""`pcc-replay view [LOG]`: a 3-D view of the arm in Rerun, live from the
bus or from an lcm-logger log on the log's time line.

Entities (metres, base frame B): `robot/backbone` (a line strip per segment,
base to tip, coloured per segment), `robot/tips` (each segment's tip frame),
`robot/trail` (the tip's path, at the scene's rate), `robot/actuators` (the tendons or chambers as
offset lines, coloured green to red by how close each is to its limit),
`target` (the target's position and axes), `status` (the status text); time
series under `series/` (solve time, latency, position error, every actuator
length). The 3-D scene is logged at most `scene_hz` times a second of the
time line (30 by default); every message goes to the time series."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import lcm
import numpy as np

from . import ReplayError, scene
from .kinematics import matrix_from_quaternion
from .lcmtypes import STATUS_NAMES, actuator_command_t, configuration_t, status_t, target_pose_t

TIMELINE = "lcm_time"  # the log's event times (receive times when live); Rerun adds its own log_time
TRAIL = 500  # tip positions kept in robot/trail


def _rerun():
    try:
        import rerun as rr
    except ImportError:
        raise ReplayError("pcc-replay view needs the rerun-sdk package: pip install './tools[view]'")
    return rr


@dataclass
class ViewState:
    """What the view has seen: the newest target and actuator command, the tip trail."""
    settings: Any
    scene_hz: float = 30.0
    target: Optional[target_pose_t] = None
    actuators: Optional[actuator_command_t] = None
    trail: List[np.ndarray] = field(default_factory=list)
    last_scene_us: int = -(2**62)
    scenes: int = 0
    configurations: int = 0
    series: Dict[str, List[Tuple[int, float]]] = field(default_factory=dict)  # entity -> (t [us], value), unsent

    def add(self, entity: str, t_us: int, value: float) -> None:
        self.series.setdefault(entity, []).append((t_us, value))

    def flush(self, rr) -> None:
        """The time series, a column per entity (one send per batch, not per
        message: what keeps the view up with 1 kHz)."""
        for entity, rows in self.series.items():
            if rows:
                t, v = zip(*rows)
                stamps = np.array(t, dtype=np.int64).astype("datetime64[us]")
                rr.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, timestamp=stamps)],
                                columns=rr.Scalars.columns(scalars=np.array(v)))
                rows.clear()


def _limit_colors(displacements, actuators) -> np.ndarray:
    """Green at the middle of an actuator's range, red at its limit."""
    out = []
    for d, a in zip(displacements, actuators):
        lo, hi = a["displacement_min"], a["displacement_max"]
        if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
            u = min(1.0, abs(d - 0.5 * (lo + hi)) / (0.5 * (hi - lo)))
        else:
            u = 0.0
        out.append((u, 1.0 - u, 0.1))
    return np.array(out)


def log_message(rr, st: ViewState, channel: str, m, t_us: int) -> None:
    """One decoded message at time t_us [us since the epoch] on the time line."""
    s = st.settings
    if isinstance(m, target_pose_t) and channel == s.channel_target:
        st.target = m
        return
    if isinstance(m, actuator_command_t) and channel == s.channel_actuators:
        st.actuators = m
        for j, length in enumerate(m.length):
            name = s.actuators[j]["name"] if j < len(s.actuators) else str(j)
            st.add(f"series/actuator_length/{name}", t_us, float(length))
        return
    if isinstance(m, status_t) and channel == s.channel_status:
        st.add("series/solve_p99_us", t_us, float(m.solve_p99_us))
        return
    if not (isinstance(m, configuration_t) and channel == s.channel_configuration):
        return
    st.configurations += 1
    if m.solve_ns > 0:
        st.add("series/solve_us", t_us, m.solve_ns * 1e-3)
    if m.target_utime > 0 and m.utime > 0:
        st.add("series/latency_us", t_us, float(m.utime - m.target_utime))
    st.add("series/position_error_m", t_us, float(m.position_error))
    if (t_us - st.last_scene_us) * 1e-6 < 1.0 / st.scene_hz:
        return
    st.last_scene_us = t_us
    st.scenes += 1
    st.flush(rr)
    rr.set_time(TIMELINE, timestamp=np.datetime64(int(t_us), "us"))
    segments = list(zip(m.theta, m.phi, m.length))
    bb = scene.backbone(segments)
    st.trail.append(bb.strips[-1][-1])  # the tip, at the scene's rate
    del st.trail[:-TRAIL]
    rr.log("robot/backbone", rr.LineStrips3D([s_.astype(np.float32) for s_ in bb.strips], radii=0.003,
                                             colors=[tuple(int(255 * c) for c in col) for col in scene.SEGMENT_COLORS]))
    rr.log("robot/tips", rr.Arrows3D(origins=np.repeat([p for _, p in bb.tips], 3, axis=0),
                                     vectors=np.concatenate([0.02 * R.T for R, _ in bb.tips]),
                                     colors=[(255, 0, 0), (0, 255, 0), (0, 0, 255)] * len(bb.tips)))
    rr.log("robot/trail", rr.LineStrips3D([np.array(st.trail, dtype=np.float32)], radii=0.001))
    name = STATUS_NAMES.get(m.status, str(m.status))
    rr.log("status", rr.TextDocument(f"{name}  seq {m.target_seq}  tick {m.tick}  "
                                     f"error {m.position_error:.3g} m"))
    if st.target is not None:
        p = np.array(st.target.position)
        R = matrix_from_quaternion(st.target.orientation)
        rr.log("target", rr.Points3D([p], radii=0.005, colors=[(214, 39, 40)]))
        rr.log("target/axes", rr.Arrows3D(origins=[p, p, p], vectors=0.03 * R.T,
                                          colors=[(255, 0, 0), (0, 255, 0), (0, 0, 255)]))
    if s.actuators and st.actuators is not None and len(st.actuators.displacement) == len(s.actuators):
        lines = scene.offset_lines(segments, s.actuators)
        rr.log("robot/actuators", rr.LineStrips3D([ln.astype(np.float32) for ln in lines], radii=0.0008,
                                                  colors=_limit_colors(st.actuators.displacement, s.actuators)))


def _decode(data: bytes):
    from .export import type_of
    cls = type_of(data)
    if cls is None:
        return None
    try:
        return cls.decode(data)
    except ValueError:
        return None


def blueprint():
    """The layout: the arm large, beside the status and the time series."""
    import rerun.blueprint as rrb
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="arm (base frame B, m)", origin="/", contents=["robot/**", "target/**"]),
            rrb.Vertical(
                rrb.TextDocumentView(name="status", origin="status"),
                rrb.TimeSeriesView(name="position error [m]", origin="series/position_error_m"),
                rrb.TimeSeriesView(name="solve and latency [us]", origin="series",
                                   contents=["series/solve_us", "series/latency_us", "series/solve_p99_us"]),
                rrb.TimeSeriesView(name="actuator lengths [m]", origin="series/actuator_length"),
                row_shares=[1, 2, 2, 3]),
            column_shares=[3, 2]),
        collapse_panels=True)


def start(rr, save: Optional[str], web: bool, web_port: int, spawn: bool, grpc_port: int = 9876) -> Optional[str]:
    """The recording's sink: a file, Rerun's web viewer, or a spawned viewer.
    Returns the web viewer's address when serving one."""
    rr.init("pcc-ik", spawn=False)
    rr.send_blueprint(blueprint())
    if save:
        rr.save(save)
        return None
    if web:
        from urllib.parse import quote
        try:
            uri = rr.serve_grpc(grpc_port=grpc_port)
            rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=uri)
        except RuntimeError as e:  # a port in use
            raise ReplayError(f"cannot serve the web viewer (--web-port {web_port}, --grpc-port {grpc_port}): {e}")
        return f"http://localhost:{web_port}/?url={quote(uri, safe='')}"  # the page that opens this recording
    if spawn:
        rr.spawn()
    return None


def view_log(settings, log_path: str, scene_hz: float = 30.0, rr=None) -> ViewState:
    """The whole log on its own time line (event timestamps)."""
    rr = rr or _rerun()
    st = ViewState(settings, scene_hz)
    try:
        log = lcm.EventLog(log_path, "r")
    except (IOError, OSError) as e:
        raise ReplayError(f"{log_path}: not an LCM log ({e})")
    for ev in log:
        m = _decode(ev.data)
        if m is not None:
            log_message(rr, st, ev.channel, m, int(ev.timestamp))
    log.close()
    st.flush(rr)
    return st


def view_live(settings, url: str, scene_hz: float = 30.0, duration_s: Optional[float] = None, rr=None) -> ViewState:
    """The bus, live, on the receive time line, until interrupted (or duration_s)."""
    rr = rr or _rerun()
    st = ViewState(settings, scene_hz)
    try:
        lc = lcm.LCM(url)
    except (RuntimeError, ValueError) as e:
        raise ReplayError(f"LCM is not usable at '{url}': {e}")
    def on(channel: str, data: bytes) -> None:
        m = _decode(data)
        if m is not None:
            log_message(rr, st, channel, m, time.time_ns() // 1000)
    for ch in {settings.channel_target, settings.channel_configuration, settings.channel_status,
               settings.channel_actuators}:
        lc.subscribe(ch.replace(".", "\\."), on)
    end = None if duration_s is None else time.monotonic() + duration_s
    try:
        while end is None or time.monotonic() < end:
            lc.handle_timeout(50)
    finally:
        st.flush(rr)
    return st
