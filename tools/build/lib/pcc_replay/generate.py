"""Target streams from FK of smooth configuration-space paths inside the robot's
limits, so that every target is reachable by construction. The generating
configurations are stored alongside (JSON lines: "configuration"; LCM logs: a
configuration_t per target on the GENERATOR_CHANNEL)."""
import json
from math import pi

import numpy as np

from . import ReplayError
from .kinematics import forward_kinematics, quaternion_from_matrix

SHAPES = ("circle", "figure8", "random", "planar", "through-straight")
GENERATOR_CHANNEL = "PCC_GENERATOR"
THETA_FRACTION = 0.6  # bends stay within this share of theta_max


def _segment_path(shape, t, i, lim, rng_terms):
    """(theta, phi, length) of segment i at time fraction t in [0, 1]."""
    th_max = THETA_FRACTION * lim.theta_max
    mid = 0.5 * (lim.length_min + lim.length_max)
    amp = 0.4 * (lim.length_max - lim.length_min)
    L = mid + amp * np.sin(2 * pi * t + i)
    w = 2 * pi * t
    if shape == "circle":  # constant bends turning about the base axis: the tip runs round a circle
        b = 0.5 * th_max * np.array([np.cos(w + 2 * pi * i / 3), np.sin(w + 2 * pi * i / 3)])
        L = mid
    elif shape == "figure8":
        b = th_max * np.array([0.5 * np.sin(w + i), 0.3 * np.sin(2 * w + i)])
    elif shape == "planar":  # all bends in the xz plane, through zero
        b = np.array([0.8 * th_max * np.sin(w * (i + 1) + i), 0.0])
    elif shape == "through-straight":  # every bend passes through zero at the same instants
        b = th_max * np.sin(w) * np.array([0.5 * np.cos(1.3 * i), 0.5 * np.sin(1.3 * i)])
    elif shape == "random":  # smooth: a few low-frequency sinusoids, squashed into the limits
        a, f, ph = rng_terms[i]
        raw = (a * np.sin(2 * pi * f * t + ph)).sum(axis=1)  # rows: b_x, b_y, L; columns: terms
        b = th_max * np.tanh(raw[:2]) * 0.7
        L = mid + amp * np.tanh(raw[2])
    else:
        raise ReplayError(f"unknown shape '{shape}' (one of: {', '.join(SHAPES)})")
    theta = float(np.hypot(b[0], b[1]))
    phi = float(np.arctan2(b[1], b[0])) if theta > 0 else 0.0
    if phi <= -pi:
        phi += 2 * pi
    return theta, phi, float(L)


def generate(settings, shape, rate_hz, duration_s, seed):
    if rate_hz <= 0 or duration_s <= 0:
        raise ReplayError("--rate and --duration must be positive")
    n = int(round(rate_hz * duration_s))
    rng = np.random.default_rng(seed)
    terms = [(rng.uniform(0.3, 1.0, (3, 3)), rng.uniform(0.2, 1.0, (3, 3)), rng.uniform(0, 2 * pi, (3, 3)))
             for _ in range(3)]
    out = []
    for k in range(n):
        t = k / max(n - 1, 1)
        segs = [_segment_path(shape, t, i, settings.segments[i], terms) for i in range(3)]
        R, p, _ = forward_kinematics(segs)
        out.append({"time_s": k / rate_hz, "seq": k, "position": p.tolist(),
                    "orientation": quaternion_from_matrix(R).tolist(),
                    "configuration": {"segments": [{"theta": a, "phi": b, "length": c} for a, b, c in segs]}})
    return out


def write(stream, path, settings):
    if str(path).endswith((".jsonl", ".json")):
        with open(path, "w") as f:
            for s in stream:
                f.write(json.dumps(s) + "\n")
        return
    import lcm

    from .lcmtypes import configuration_t, target_pose_t
    log = lcm.EventLog(str(path), "w", overwrite=True)
    t0 = 1_000_000_000_000_000  # log time base [us]; play keeps only the differences
    for s in stream:
        ts = t0 + int(round(s["time_s"] * 1e6))
        m = target_pose_t()
        m.utime, m.seq = ts, s["seq"]
        m.position, m.orientation = s["position"], s["orientation"]
        log.write_event(ts, settings.channel_target, m.encode())
        g = configuration_t()
        g.utime, g.target_seq, g.target_utime = ts, s["seq"], ts
        g.status = configuration_t.OK
        segs = s["configuration"]["segments"]
        g.theta = [x["theta"] for x in segs]
        g.phi = [x["phi"] for x in segs]
        g.length = [x["length"] for x in segs]
        log.write_event(ts, GENERATOR_CHANNEL, g.encode())
    log.close()
