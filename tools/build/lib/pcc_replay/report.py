"""Report on a recording made by `play`: end-to-end latency and its parts,
tick period and jitter, pose error (recomputed by this package's own FK),
configuration continuity, status counts, missed ticks, unanswered targets."""
import json
import os

import lcm
import numpy as np

from . import ReplayError
from .kinematics import bending_vector, pose_error
from .lcmtypes import STATUS_NAMES, configuration_t, status_t, target_pose_t

PCTS = (50, 90, 99, 99.9)


def stats(values):
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return None
    out = {f"p{p:g}": float(np.percentile(v, p)) for p in PCTS}
    out.update(max=float(v.max()), mean=float(v.mean()), n=int(v.size))
    return out


def load_recording(path, settings):
    if not os.path.isfile(path):
        raise ReplayError(f"{path}: no such recording")
    try:
        log = lcm.EventLog(str(path), "r")
    except (IOError, OSError) as e:
        raise ReplayError(f"{path}: not an LCM log ({e})")
    targets, configs, statuses = {}, [], []
    kinds = {settings.channel_target: target_pose_t, settings.channel_configuration: configuration_t,
             settings.channel_status: status_t}
    for ev in log:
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
        else:
            statuses.append((ev.timestamp, m))
    if not targets:
        raise ReplayError(f"{path}: no sent targets on '{settings.channel_target}' in the recording")
    return targets, configs, statuses


def analyse(targets, configs, statuses, segments_limits):
    first = {}
    for arrival, c in configs:
        if c.target_seq >= 0 and c.target_seq in targets and c.target_seq not in first:
            first[c.target_seq] = (arrival, c)
    e2e, transport, wait, solve, publish, back = [], [], [], [], [], []
    pos_err, ori_err = [], []
    for seq, (arrival, c) in first.items():
        sent_us, t = targets[seq]
        e2e.append(arrival - sent_us)
        transport.append(c.target_receive_utime - t.utime)
        if c.solve_start_utime > 0:
            wait.append(c.solve_start_utime - c.target_receive_utime)
            solve.append(c.solve_ns * 1e-3)
            publish.append(c.utime - c.solve_start_utime - c.solve_ns * 1e-3)
        back.append(arrival - c.utime)
        if c.status == configuration_t.OK:
            ep, eo = pose_error(list(zip(c.theta, c.phi, c.length)), t.position, t.orientation)
            pos_err.append(ep)
            ori_err.append(eo)
    pub = np.array([c.utime for _, c in configs], dtype=float)
    period = np.diff(pub) if pub.size > 1 else np.array([])
    steps, per_target = [], []
    for (_, a), (_, b) in zip(configs, configs[1:]):
        s = 0.0
        for i in range(3):
            s = max(s, float(np.linalg.norm(bending_vector(a.theta[i], a.phi[i]) - bending_vector(b.theta[i], b.phi[i]))))
            s = max(s, abs(a.length[i] - b.length[i]) / segments_limits[i].length_nominal)
        steps.append(s)
        if a.target_seq >= 0 and b.target_seq > a.target_seq:  # per target the stream advanced (stalls skip some)
            per_target.append(s / (b.target_seq - a.target_seq))
    counts = {}
    for _, c in configs:
        name = STATUS_NAMES.get(c.status, str(c.status))
        counts[name] = counts.get(name, 0) + 1
    last_status = statuses[-1][1] if statuses else None
    nominal = float(np.median(period)) if period.size else 0.0
    return {
        "targets_sent": len(targets),
        "targets_answered": len(first),
        "targets_unanswered": len(targets) - len(first),
        "configurations": len(configs),
        "status_counts": counts,
        "missed_ticks": int(last_status.missed_ticks) if last_status else None,
        "decode_failures": int(last_status.decode_failures) if last_status else None,
        "latency_us": {"end_to_end": stats(e2e), "transport": stats(transport), "wait_for_tick": stats(wait),
                       "solve": stats(solve), "publish": stats(publish), "return_transport": stats(back)},
        "tick_period_us": stats(period),
        "tick_jitter_us": stats(np.abs(period - nominal)) if period.size else None,
        "pose_error": {"position_m": stats(pos_err), "orientation_rad": stats(ori_err)},
        "continuity": {"largest_step": float(max(steps)) if steps else 0.0, "step": stats(steps),
                       "largest_step_per_target": float(max(per_target)) if per_target else 0.0},
        "_series": {"e2e": e2e, "pos_err": pos_err, "period": period.tolist(), "arrival": [a for a, _ in first.values()]},
    }


def format_table(r):
    lines = [f"targets sent {r['targets_sent']}, answered {r['targets_answered']}, never answered "
             f"{r['targets_unanswered']} (superseded by a newer one within a tick, or lost); "
             f"configurations received {r['configurations']}"]
    lines.append("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(r["status_counts"].items())))
    lines.append(f"missed ticks {r['missed_ticks']}, decode failures {r['decode_failures']}")
    lines.append(f"{'latency [us]':<26}" + "".join(f"{'p' + format(p, 'g'):>10}" for p in PCTS) + f"{'max':>10}")
    rows = [("end to end", r["latency_us"]["end_to_end"]), ("  transport (to daemon)", r["latency_us"]["transport"]),
            ("  wait for the tick", r["latency_us"]["wait_for_tick"]), ("  solve", r["latency_us"]["solve"]),
            ("  publish", r["latency_us"]["publish"]), ("  transport (back)", r["latency_us"]["return_transport"]),
            ("tick period", r["tick_period_us"]), ("tick jitter", r["tick_jitter_us"])]
    for name, s in rows:
        if s:
            lines.append(f"{name:<26}" + "".join(f"{s['p' + format(p, 'g')]:>10.1f}" for p in PCTS) + f"{s['max']:>10.1f}")
    pe, oe = r["pose_error"]["position_m"], r["pose_error"]["orientation_rad"]
    if pe:
        lines.append(f"pose error (own FK): position max {pe['max']:.3g} m, orientation max {oe['max']:.3g} rad")
    lines.append(f"continuity: largest configuration step per tick {r['continuity']['largest_step']:.4g}, per target "
                 f"the stream advanced {r['continuity']['largest_step_per_target']:.4g} "
                 "(bending vector [rad] or length / nominal)")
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

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.hist(s["e2e"], bins=80)
    ax.set_xlabel("end-to-end latency [us]")
    ax.set_ylabel("targets")
    ax.set_yscale("log")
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
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(s["period"], ".", ms=2)
    ax.set_xlabel("tick")
    ax.set_ylabel("publish period [us]")
    save(fig, "tick_period.png")
    return files


def check_thresholds(r, max_p99_latency_us=None, max_pose_error=None):
    failures = []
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
