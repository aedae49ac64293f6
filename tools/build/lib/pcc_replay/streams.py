"""Reading target streams: JSON lines (as written by `generate`) or LCM logs
(its own, or recorded by lcm-logger), as a list of (time_s, position, orientation)."""
import json
import os

from . import ReplayError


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
