"""Reading target streams: JSON lines (as written by `generate`) or LCM logs
(its own, or recorded by lcm-logger), as a list of (time_s, position, orientation)."""
import json
import os

from . import ReplayError


def window(stream, t_from=None, t_to=None):
    """The part of a stream between t_from and t_to [s from its start]."""
    if not stream:
        return stream
    t0 = stream[0][0]
    out = [s for s in stream if (t_from is None or s[0] - t0 >= t_from) and (t_to is None or s[0] - t0 <= t_to)]
    if not out:
        raise ReplayError(f"no targets between --from {t_from} s and --to {t_to} s "
                          f"(the stream lasts {stream[-1][0] - t0:.3f} s)")
    return out


def looped(stream, times):
    """The stream played `times` times back to back, one mean period apart."""
    if times < 1:
        raise ReplayError("--loop must be at least 1")
    if times == 1 or len(stream) < 2:
        return stream
    span = stream[-1][0] - stream[0][0]
    gap = span / (len(stream) - 1)
    return [(t + k * (span + gap), p, q) for k in range(times) for t, p, q in stream]


def read(path, channel):
    if not os.path.isfile(path):
        raise ReplayError(f"{path}: no such file")
    if str(path).endswith((".jsonl", ".json")):
        out = []
        with open(path) as f:
            for n, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    d = json.loads(line)
                    out.append((float(d.get("time_s", (n - 1) * 1e-3)), [float(x) for x in d["position"]],
                                [float(x) for x in d["orientation"]]))
                except (ValueError, KeyError, TypeError) as e:
                    raise ReplayError(f"{path}:{n}: not a target line ({e})")
        if not out:
            raise ReplayError(f"{path}: no targets in the file")
        return out
    import lcm

    from .lcmtypes import target_pose_t
    try:
        log = lcm.EventLog(str(path), "r")
    except (IOError, OSError) as e:
        raise ReplayError(f"{path}: not an LCM log ({e})")
    out, channels = [], set()
    t0 = None
    try:
        for ev in log:
            channels.add(ev.channel)
            if ev.channel != channel:
                continue
            try:
                m = target_pose_t.decode(ev.data)
            except ValueError:
                raise ReplayError(f"{path}: messages on '{channel}' are not pcc.target_pose_t "
                                  "(type fingerprint mismatch)")
            t0 = ev.timestamp if t0 is None else t0
            out.append(((ev.timestamp - t0) * 1e-6, list(m.position), list(m.orientation)))
    except (IOError, OSError) as e:
        raise ReplayError(f"{path}: cannot read the LCM log ({e})")
    if not out:
        have = ", ".join(sorted(channels)) or "none"
        raise ReplayError(f"{path}: no events on the target channel '{channel}' (channels in the log: {have}); "
                          "choose one with --channel")
    return out
