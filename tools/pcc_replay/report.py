"""Report on a recording made by `play`: end-to-end latency and its parts,
tick period and jitter, pose error (recomputed by this package's own FK),
configuration continuity, status counts, missed ticks, unanswered targets."""
import json
import os
from typing import Any, Dict, List, NamedTuple, Optional, Tuple, TypedDict

import lcm
import numpy as np

from . import ReplayError, answers
from .kinematics import bending_distance, bending_vector, pose_error
from .lcmtypes import STATUS_NAMES, actuator_command_t, configuration_t, status_t, target_pose_t
from .play import META_CHANNEL

PCTS = (50, 90, 99, 99.9, 99.99)
P9999_MIN_SAMPLES = 10000  # p99.99 is shown only when it rests on at least one sample beyond it


def stats(values):
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return None
    out = {f"p{p:g}": float(np.percentile(v, p)) for p in PCTS if p != 99.99 or v.size >= P9999_MIN_SAMPLES}
    out.update(max=float(v.max()), mean=float(v.mean()), n=int(v.size))
    return out


def log_histogram(values, per_decade=4):
    """Counts in log-spaced buckets (the HdrHistogram idea): [(upper bound, count)], bounds 10^(k/per_decade)."""
    v = np.asarray(values, dtype=float)
    v = v[v > 0]
    if v.size == 0:
        return []
    k = np.ceil(np.log10(v) * per_decade).astype(int)
    ks, counts = np.unique(k, return_counts=True)
    return [(float(10 ** (kk / per_decade)), int(c)) for kk, c in zip(ks, counts)]


class Recording(NamedTuple):
    """A recording, as load_recording reads it (a tuple: `analyse(*rec, ...)`)."""
    targets: Dict[int, Tuple[int, Any]]        # seq -> (sent [us], target_pose_t)
    configs: List[Tuple[int, Any]]             # (arrival [us], configuration_t), in arrival order
    statuses: List[Tuple[int, Any]]            # (arrival [us], status_t)
    meta: Optional[Dict[str, Any]]             # the player's metadata, with "_actuators": [(arrival, actuator_command_t)]


Stats = Optional[Dict[str, float]]  # n, mean, p50 ... p99.9, max (stats()); None without samples


class Continuity(TypedDict):
    largest_step: float                    # per tick, bending vector [rad] or length / nominal
    step: Stats
    largest_step_per_target: float
    largest_bending_step_per_tick_rad: float
    largest_length_step_per_tick_m: float
    largest_actuator_step_per_tick_m: Optional[float]
    caps_per_tick: Optional[Dict[str, float]]        # bending_rad, length_m, actuator_m
    largest_acceleration: Dict[str, float]           # bending_rad_s2, length_m_s2, actuator_m_s2
    acceleration_caps: Optional[Dict[str, float]]


class Report(TypedDict, total=False):
    """What analyse() finds in a recording: the JSON of `report --json` (and
    `run`), the table's numbers, and what the gates read."""
    targets_sent: int
    replayed_stamps: bool                  # the targets' stamps are a replayed log's: no transport stage
    certificates: Dict[str, int]           # solves, kkt, minimal, global_stage
    targets_answered: int                  # with an OK answer
    targets_not_ok: Dict[str, int]         # status name -> targets that got only that
    targets_unanswered: int
    configurations: int
    status_counts: Dict[str, int]
    missed_ticks: Optional[int]            # in this recording
    missed_ticks_lifetime: Optional[int]   # the daemon's counter
    decode_failures: Optional[int]
    latency_us: Dict[str, Stats]           # answers.STAGES
    latency_histogram_us: List[Tuple[float, int]]
    sender_lateness_us: Stats
    tick_period_us: Stats
    tick_jitter_us: Stats                  # period deviation of the publish stamps
    tick_lateness_us: Stats                # the daemon's wake-up lateness (heartbeats)
    pose_error: Dict[str, Stats]           # position_m, orientation_rad
    continuity: Continuity
    actuator_commands: int
    floor: Dict[str, Any]                  # with a floor measurement (floor.versus)
    _series: Dict[str, Any]                # for the plots; not written to JSON


def load_recording(path, settings) -> Recording:
    if not os.path.isfile(path):
        raise ReplayError(f"{path}: no such recording")
    try:
        log = lcm.EventLog(str(path), "r")
    except (IOError, OSError) as e:
        raise ReplayError(f"{path}: not an LCM log ({e})")
    targets: Dict[int, Tuple[int, Any]] = {}
    configs: List[Tuple[int, Any]] = []
    statuses: List[Tuple[int, Any]] = []
    meta: Optional[Dict[str, Any]] = None
    actuators: List[Tuple[int, Any]] = []
    kinds: Dict[str, Any] = {settings.channel_target: target_pose_t, settings.channel_configuration: configuration_t,
             settings.channel_status: status_t, settings.channel_actuators: actuator_command_t}
    channels = set()
    try:
        for ev in log:
            channels.add(ev.channel)
            if ev.channel == META_CHANNEL:
                try:
                    meta = json.loads(ev.data.decode())
                except (ValueError, UnicodeDecodeError):
                    raise ReplayError(f"{path}: the {META_CHANNEL} event is not pcc-replay's")
                continue
            kind = kinds.get(ev.channel)
            if kind is None:
                continue
            try:
                m = kind.decode(ev.data)
            except ValueError:
                raise ReplayError(f"{path}: messages on '{ev.channel}' do not decode as pcc.{kind.__name__} "
                                  "(type fingerprint mismatch: built from other lcmtypes?)")
            if kind is target_pose_t:
                targets[m.seq] = (ev.timestamp, m)
            elif kind is configuration_t:
                configs.append((ev.timestamp, m))
            elif kind is actuator_command_t:
                actuators.append((ev.timestamp, m))
            else:
                statuses.append((ev.timestamp, m))
    except (IOError, OSError) as e:
        raise ReplayError(f"{path}: cannot read the LCM log ({e})")
    if not targets:
        have = ", ".join(sorted(channels)) or "none"
        hint = "" if meta else (f"; it is not a pcc-replay recording either (no {META_CHANNEL} event): "
                                "record one with `pcc-replay play` or `pcc-replay run`")
        raise ReplayError(f"{path}: no sent targets on '{settings.channel_target}' in the recording "
                          f"(channels: {have}){hint}")
    if meta is None:
        meta = {}
    meta["_actuators"] = actuators
    return Recording(targets, configs, statuses, meta)


def analyse(targets, configs, statuses, meta, segments_limits, caps=None) -> Report:
    """caps: config.MotionCaps of daemon.motion, or None."""
    # A target is answered when an answer with its seq says OK (the first such
    # is its latency); the others are counted by what they got instead.
    matched = answers.match(targets, configs)
    first_ok = {seq: (a.ok_arrival, a.ok) for seq, a in matched.items() if a.ok is not None}
    not_ok: dict = {}
    for a in matched.values():
        if a.ok is None:
            name = STATUS_NAMES.get(a.first.status, str(a.first.status))
            not_ok[name] = not_ok.get(name, 0) + 1
    st = answers.stages(targets, matched)
    e2e, transport, back = (list(st[k].values()) for k in ("end_to_end", "transport", "return_transport"))
    wait, solve, publish = (list(st[k].values()) for k in ("wait_for_tick", "solve", "publish"))
    stages_t = [(first_ok[seq][0], st["transport"][seq], st["wait_for_tick"][seq], st["solve"][seq],
                 st["publish"][seq], st["return_transport"][seq]) for seq in st["solve"]]
    pos_err, ori_err = [], []
    for seq, (arrival, c) in sorted(first_ok.items()):
        t = targets[seq][1]
        ep, eo = pose_error(list(zip(c.theta, c.phi, c.length)), t.position, t.orientation)
        pos_err.append(ep)
        ori_err.append(eo)
    # A log played again (lcm-logplayer) carries the senders' old stamps:
    # latency from them (transport to the daemon) is hours or years, not
    # microseconds. Then only the receive side is reported.
    replayed = bool(transport) and abs(float(np.median(transport))) > 1e6
    if replayed:
        transport = []
        stages_t = [(a, 0.0, w, so, pu, b) for a, _, w, so, pu, b in stages_t]
    pub = np.array([c.utime for _, c in configs], dtype=float)
    period = np.diff(pub) if pub.size > 1 else np.array([])
    steps, per_target = [], []
    tick_bend, tick_len = 0.0, 0.0  # the largest change per tick [rad], [m] (over the ticks between two recorded answers)
    for (_, a), (_, b) in zip(configs, configs[1:]):
        ticks = max(1, b.tick - a.tick)
        for i in range(3):
            tick_bend = max(tick_bend, bending_distance(a, b, i) / ticks)
            tick_len = max(tick_len, abs(a.length[i] - b.length[i]) / ticks)
        s = 0.0
        for i in range(3):
            s = max(s, bending_distance(a, b, i))
            s = max(s, abs(a.length[i] - b.length[i]) / segments_limits[i].length_nominal)
        steps.append(s)
        if a.target_seq >= 0 and b.target_seq > a.target_seq:  # per target the stream advanced (stalls skip some)
            per_target.append(s / (b.target_seq - a.target_seq))
    counts: Dict[str, int] = {}
    for _, c in configs:
        name = STATUS_NAMES.get(c.status, str(c.status))
        counts[name] = counts.get(name, 0) + 1
    last_status = statuses[-1][1] if statuses else None
    # Missed ticks in this recording: the heartbeat's counter is the daemon's
    # lifetime; the recording's share is its last value minus its first (of
    # the same daemon instance).
    missed_in_recording = None
    if last_status is not None:
        same = [st for _, st in statuses if st.instance_id == last_status.instance_id]
        missed_in_recording = int(same[-1].missed_ticks - same[0].missed_ticks)
    nominal = float(np.median(period)) if period.size else 0.0
    lateness = (meta or {}).get("sender_lateness_us", [])
    acts = (meta or {}).get("_actuators", [])
    act_step = 0.0  # the largest change of an actuator's length per tick [m]
    for (_, a), (_, b) in zip(acts, acts[1:]):
        ticks = max(1, b.tick - a.tick)
        if a.count == b.count and a.count:
            act_step = max(act_step, max(abs(x - y) for x, y in zip(a.length, b.length)) / ticks)
    # The largest per-tick change of the published rates (the velocity
    # feed-forward) over the tick period: the acceleration a driver is asked
    # for. pcc-ikd sizes every step by at most one period (after a missed
    # deadline too), so consecutive ticks are judged over one period.
    P = caps.period_s if caps else (1.0 / 1000.0)
    accel = {"bending_rad_s2": 0.0, "length_m_s2": 0.0, "actuator_m_s2": 0.0}
    for (_, a), (_, b) in zip(configs, configs[1:]):
        if b.tick != a.tick + 1:
            continue
        dt = P
        for i in range(3):
            accel["bending_rad_s2"] = max(accel["bending_rad_s2"], float(np.hypot(b.bending_rate_x[i] - a.bending_rate_x[i],
                                                                                 b.bending_rate_y[i] - a.bending_rate_y[i])) / dt)
            accel["length_m_s2"] = max(accel["length_m_s2"], abs(b.length_rate[i] - a.length_rate[i]) / dt)
    for (_, a), (_, b) in zip(acts, acts[1:]):
        if b.tick == a.tick + 1 and a.count == b.count and a.count:
            accel["actuator_m_s2"] = max(accel["actuator_m_s2"],
                                         max(abs(x - y) for x, y in zip(a.velocity, b.velocity)) / P)
    # What the solver proved about its successful solves (configuration_t.certificate):
    # one without CERTIFIED_MINIMAL is exact and in limits but a search cut by its budget.
    solved = [c for _, c in configs if c.certificate != 0]
    certified = {"solves": len(solved),
                 "kkt": sum(1 for c in solved if c.certificate & configuration_t.CERTIFIED_KKT),
                 "minimal": sum(1 for c in solved if c.certificate & configuration_t.CERTIFIED_MINIMAL),
                 "global_stage": sum(1 for c in solved if c.certificate & configuration_t.GLOBAL_STAGE)}
    continuity: Continuity = {
        "largest_step": float(max(steps)) if steps else 0.0, "step": stats(steps),
        "largest_step_per_target": float(max(per_target)) if per_target else 0.0,
        "largest_bending_step_per_tick_rad": tick_bend, "largest_length_step_per_tick_m": tick_len,
        "largest_actuator_step_per_tick_m": act_step if acts else None,
        "caps_per_tick": ({"bending_rad": caps.bending_rate * P, "length_m": caps.length_rate * P,
                           "actuator_m": caps.actuator_rate * P} if caps else None),
        "largest_acceleration": accel,
        "acceleration_caps": ({"bending_rad_s2": caps.bending_accel, "length_m_s2": caps.length_accel,
                               "actuator_m_s2": caps.actuator_accel} if caps else None)}
    return {
        "targets_sent": len(targets),
        "replayed_stamps": replayed,
        "certificates": certified,
        "targets_answered": len(first_ok),
        "targets_not_ok": not_ok,
        "targets_unanswered": len(targets) - len(matched),
        "configurations": len(configs),
        "status_counts": counts,
        "missed_ticks": missed_in_recording,
        "missed_ticks_lifetime": int(last_status.missed_ticks) if last_status else None,
        "decode_failures": int(last_status.decode_failures) if last_status else None,
        "latency_us": {"end_to_end": stats(e2e), "transport": stats(transport), "wait_for_tick": stats(wait),
                       "solve": stats(solve), "publish": stats(publish), "return_transport": stats(back)},
        "latency_histogram_us": log_histogram(e2e),
        "sender_lateness_us": stats(lateness),
        "tick_period_us": stats(period),
        # Period deviation from the publish stamps (what a driver sees) ...
        "tick_jitter_us": stats(np.abs(period - nominal)) if period.size else None,
        # ... and the daemon's own wake-up lateness (|tick start - deadline|,
        # from the heartbeats' windows): what cyclictest measures, so the
        # floor is compared with this.
        "tick_lateness_us": ({"p50": float(np.median([st.jitter_p50_us for _, st in statuses])),
                              "p99": float(np.median([st.jitter_p99_us for _, st in statuses])),
                              "max": float(max(st.jitter_max_us for _, st in statuses)), "n": len(statuses)}
                             if statuses else None),
        "pose_error": {"position_m": stats(pos_err), "orientation_rad": stats(ori_err)},
        "continuity": continuity,
        "actuator_commands": len(acts),
        "_series": {"e2e": e2e, "pos_err": pos_err, "period": period.tolist(),
                    "config_t": [c.utime for _, c in configs],
                    "bending": [[float(np.hypot(*bending_vector(c.theta[i], c.phi[i]))) for i in range(3)] for _, c in configs],
                    "act_t": [a.utime for _, a in acts], "act_disp": [list(a.displacement) for _, a in acts],
                    "arrival": [a for a, _ in sorted(first_ok.values(), key=lambda x: x[1].target_seq)],
                    "stages": stages_t,
                    "snapshots": _snapshots(configs, targets, first_ok, pos_err)},
    }


def _snapshots(configs, targets, first_ok, pos_err):
    """The arm at a few ticks for the snapshot figure: the first answer, the
    OK answer with the largest position error, the last answer. Each:
    (label, [(theta, phi, L)] * 3, target position or None)."""
    answered = [c for _, c in configs if c.target_seq >= 0]
    if not answered:
        return []
    def target_of(c):
        return list(targets[c.target_seq][1].position) if c.target_seq in targets else None
    picks = [("first answer", answered[0])]
    if pos_err:
        ok = [c for _, c in sorted(first_ok.values(), key=lambda x: x[1].target_seq)]
        worst = int(np.argmax(pos_err))
        picks.append((f"largest error ({pos_err[worst]:.2g} m)", ok[worst]))
    picks.append(("end", answered[-1]))
    return [(label, list(zip(c.theta, c.phi, c.length)), target_of(c)) for label, c in picks]


def fmt(v, width=10):
    """A number in at most `width` characters, whatever its size (columns never run together)."""
    if v is None:
        return f"{'-':>{width}}"
    a = abs(v)
    text = f"{v:.1f}" if a < 1e6 else f"{v:.3e}"
    return f"{text:>{width}}"


def format_table(r):
    not_ok = ", ".join(f"{k} {v}" for k, v in sorted(r["targets_not_ok"].items())) or "none"
    lines = [f"targets sent {r['targets_sent']}: answered OK {r['targets_answered']}, answered otherwise ({not_ok}), "
             f"never answered {r['targets_unanswered']} (superseded by a newer one within a tick, or lost)",
             f"configurations received {r['configurations']}; statuses: "
             + ", ".join(f"{k} {v}" for k, v in sorted(r["status_counts"].items())),
             f"missed ticks {r['missed_ticks']} in this recording (the daemon's lifetime: "
             f"{r.get('missed_ticks_lifetime')}), decode failures {r['decode_failures']}"]
    if r.get("replayed_stamps"):
        lines.append("the targets' stamps are far from their receive times (a log played again, e.g. with "
                     "lcm-logplayer): latency is reported from the receive side only, without the transport stage")
    cert = r.get("certificates")
    if cert:
        lines.append(f"successful solves {cert['solves']}: KKT-certified {cert['kkt']}, certified minimal "
                     f"{cert['minimal']}, global stage ran {cert['global_stage']}")
    shown = [p for p in PCTS if any(s and f"p{p:g}" in s for s in r["latency_us"].values())]
    lines.append(f"{'latency [us]':<24}{'n':>8}" + "".join(f"{'p' + format(p, 'g'):>10}" for p in shown) + f"{'max':>10}")
    rows = [("end to end (OK answers)", r["latency_us"]["end_to_end"]), ("  transport (to daemon)", r["latency_us"]["transport"]),
            ("  wait for the tick", r["latency_us"]["wait_for_tick"]), ("  solve", r["latency_us"]["solve"]),
            ("  publish", r["latency_us"]["publish"]), ("  transport (back)", r["latency_us"]["return_transport"]),
            ("sender lateness", r["sender_lateness_us"]), ("tick period", r["tick_period_us"]),
            ("tick jitter", r["tick_jitter_us"])]
    for name, s in rows:
        if s:
            lines.append(f"{name:<24}{s['n']:>8}" + "".join(fmt(s.get('p' + format(p, 'g'))) for p in shown)
                         + fmt(s["max"]))
    lat = r["sender_lateness_us"]
    if lat:
        lines.append(f"  (sender lateness: how late the sender itself published against its schedule; when it is "
                     f"large the sender stalled and the latencies above understate: coordinated omission)")
    hist = r["latency_histogram_us"]
    if hist:
        lines.append("end-to-end histogram [us, log buckets]: " + ", ".join(f"<={b:.3g}: {c}" for b, c in hist))
    pe, oe = r["pose_error"]["position_m"], r["pose_error"]["orientation_rad"]
    if pe:
        lines.append(f"pose error of OK answers (own FK): position max {pe['max']:.3g} m, orientation max "
                     f"{oe['max']:.3g} rad (n {pe['n']})")
    lines.append(f"continuity: largest configuration step per tick {r['continuity']['largest_step']:.4g}, per target "
                 f"the stream advanced {r['continuity']['largest_step_per_target']:.4g} "
                 "(bending vector [rad] or length / nominal)")
    c = r["continuity"]
    caps = c["caps_per_tick"]
    cap_text = lambda v: f"cap {v:.4g}" if v else "no cap"
    lines.append(f"per tick, largest change of a segment: bending vector {c['largest_bending_step_per_tick_rad']:.4g} rad "
                 f"({cap_text(caps and caps['bending_rad'])}), length {c['largest_length_step_per_tick_m']:.4g} m "
                 f"({cap_text(caps and caps['length_m'])})")
    if c.get("largest_actuator_step_per_tick_m") is not None:
        lines.append(f"actuator commands {r['actuator_commands']}: largest change of an actuator per tick "
                     f"{c['largest_actuator_step_per_tick_m']:.4g} m ({cap_text(caps and caps.get('actuator_m'))})")
    acc, acaps = c.get("largest_acceleration"), c.get("acceleration_caps") or {}
    if acc:
        lines.append(f"per tick, largest change of the published rates / period: bending {acc['bending_rad_s2']:.4g} "
                     f"rad/s^2 ({cap_text(acaps.get('bending_rad_s2'))}), length {acc['length_m_s2']:.4g} m/s^2 "
                     f"({cap_text(acaps.get('length_m_s2'))})"
                     + (f", actuator {acc['actuator_m_s2']:.4g} m/s^2 ({cap_text(acaps.get('actuator_m_s2'))})"
                        if c.get("largest_actuator_step_per_tick_m") is not None else ""))
    return "\n".join(lines)


def plot(r, outdir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(outdir, exist_ok=True)
    s = r["_series"]
    files = []

    def save(fig, name):
        path = os.path.join(outdir, name)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [1, 2]})
    e2e = np.asarray(s["e2e"], dtype=float)
    e2e = e2e[e2e > 0]
    if e2e.size:  # log-spaced buckets, 4 a decade
        lo, hi = np.floor(np.log10(e2e.min()) * 4) / 4, np.ceil(np.log10(e2e.max()) * 4) / 4 + 0.25
        ax.hist(e2e, bins=10 ** np.arange(lo, hi + 1e-9, 0.25))
        ax.set_xscale("log")
    ax.set_xlabel("end-to-end latency [us]")
    ax.set_ylabel("targets")
    ax.set_yscale("log")
    # The stages of each OK answer, stacked, over time: where the latency goes.
    if s["stages"]:
        st = np.array(s["stages"], dtype=float)
        t = (st[:, 0] - st[0, 0]) * 1e-6
        labels = ["transport", "wait for the tick", "solve", "publish", "return"]
        ax2.stackplot(t, np.clip(st[:, 1:], 0, None).T, labels=labels, linewidth=0)
        ax2.legend(loc="upper right", fontsize=8)
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("latency [us], stacked by stage")
    save(fig, "latency_histogram.png")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    if s["arrival"]:
        t = (np.array(s["arrival"]) - s["arrival"][0]) * 1e-6
        a1.plot(t, s["e2e"], ".", ms=2)
        a2.semilogy(t[:len(s["pos_err"])], np.maximum(s["pos_err"], 1e-18), ".", ms=2)
    a1.set_ylabel("latency [us]")
    a2.set_ylabel("position error [m]")
    a2.set_xlabel("time [s]")
    save(fig, "latency_and_error_over_time.png")
    if s.get("config_t"):
        fig, (b1, b2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        t = (np.array(s["config_t"], dtype=float) - s["config_t"][0]) * 1e-6
        bend = np.array(s["bending"])
        for i in range(3):
            b1.plot(t, bend[:, i], lw=1, label=f"segment {i + 1}")
        b1.set_ylabel("|b| = theta [rad]")
        b1.legend(fontsize=8)
        if s.get("act_t"):
            ta = (np.array(s["act_t"], dtype=float) - s["config_t"][0]) * 1e-6
            b2.plot(ta, np.array(s["act_disp"]) * 1e3, lw=0.8)
            b2.set_ylabel("actuator displacement [mm]")
        b2.set_xlabel("time [s] (the start: the slew from the initial configuration)")
        save(fig, "configuration_over_time.png")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(s["period"], ".", ms=2)
    ax.set_xlabel("tick")
    ax.set_ylabel("publish period [us]")
    save(fig, "tick_period.png")
    if s.get("snapshots"):
        from . import scene
        fig = plt.figure(figsize=(4 * len(s["snapshots"]), 4.2))
        for k, (label, segments, target) in enumerate(s["snapshots"]):
            ax3 = fig.add_subplot(1, len(s["snapshots"]), k + 1, projection="3d")
            bb = scene.backbone(segments)
            for strip, col in zip(bb.strips, scene.SEGMENT_COLORS):
                ax3.plot(strip[:, 0], strip[:, 1], strip[:, 2], color=col, linewidth=3)
            if target is not None:
                ax3.scatter([target[0]], [target[1]], [target[2]], color="tab:red", s=30, label="target")
            reach = float(sum(seg[2] for seg in segments))
            ax3.set_xlim(-reach, reach), ax3.set_ylim(-reach, reach), ax3.set_zlim(-0.2 * reach, reach)
            ax3.set_xlabel("x [m]"), ax3.set_ylabel("y [m]"), ax3.set_zlabel("z [m]")
            ax3.set_title(label, fontsize=9)
        save(fig, "arm_snapshots.png")
    return files


def cap_violations(r, slack=1e-12):
    c = r["continuity"]
    caps = c["caps_per_tick"] or {}
    out = []
    if caps.get("bending_rad") and c["largest_bending_step_per_tick_rad"] > caps["bending_rad"] + slack:
        out.append(f"a tick changed a bending vector by {c['largest_bending_step_per_tick_rad']:.6g} rad, above the cap "
                   f"{caps['bending_rad']:.6g} rad a tick")
    act = c.get("largest_actuator_step_per_tick_m")
    if caps.get("actuator_m") and act is not None and act > caps["actuator_m"] + slack:
        out.append(f"a tick changed an actuator by {act:.6g} m, above the cap {caps['actuator_m']:.6g} m a tick")
    if caps.get("length_m") and c["largest_length_step_per_tick_m"] > caps["length_m"] + slack:
        out.append(f"a tick changed a length by {c['largest_length_step_per_tick_m']:.6g} m, above the cap "
                   f"{caps['length_m']:.6g} m a tick")
    # The acceleration caps, with 1e-9 relative slack for rounding.
    acc, acaps = c.get("largest_acceleration") or {}, c.get("acceleration_caps") or {}
    for key, what, unit in (("bending_rad_s2", "a bending rate", "rad/s^2"), ("length_m_s2", "a length rate", "m/s^2"),
                            ("actuator_m_s2", "an actuator velocity", "m/s^2")):
        if acaps.get(key) and acc.get(key, 0.0) > acaps[key] * (1 + 1e-9):
            out.append(f"{what} changed by {acc[key]:.6g} {unit} (per tick, over the period), above the acceleration "
                       f"cap {acaps[key]:.6g} {unit}")
    return out


def check_thresholds(r, max_p99_latency_us=None, max_pose_error=None, check_caps=False):
    failures = cap_violations(r) if check_caps else []
    if (max_p99_latency_us is not None or max_pose_error is not None or check_caps) and r["targets_answered"] == 0:
        failures.append(f"no target was answered OK (of {r['targets_sent']} sent)")
        return failures
    e2e = r["latency_us"]["end_to_end"]
    if max_p99_latency_us is not None and (e2e is None or e2e["p99"] > max_p99_latency_us):
        failures.append(f"p99 end-to-end latency {e2e['p99'] if e2e else 'n/a'} us > {max_p99_latency_us} us")
    pe = r["pose_error"]["position_m"]
    oe = r["pose_error"]["orientation_rad"]
    if max_pose_error is not None and (pe is None or pe["max"] > max_pose_error or oe["max"] > max_pose_error):
        failures.append(f"pose error {pe['max'] if pe else 'n/a'} m / {oe['max'] if oe else 'n/a'} rad > {max_pose_error}")
    return failures


def write_json(r, path):
    with open(path, "w") as f:
        json.dump({k: v for k, v in r.items() if not k.startswith("_")}, f, indent=1)
