"""The parts of the daemon's YAML configuration the tool needs (robot limits,
channel names, motion caps, the actuators' geometry), with the daemon's
defaults. pcc-ikd validates the file; this reads what it accepts."""
import math
import os
from dataclasses import dataclass, field

import yaml

from . import ReplayError


@dataclass
class SegmentLimits:
    length_min: float
    length_max: float
    length_nominal: float
    theta_max: float


@dataclass
class MotionCaps:
    """daemon.motion's caps (0: no cap) and the tick period they apply per."""
    period_s: float
    bending_rate: float = 0.0     # [rad/s]
    length_rate: float = 0.0      # [m/s]
    actuator_rate: float = 0.0    # [m/s]
    bending_accel: float = 0.0    # [rad/s^2]
    length_accel: float = 0.0     # [m/s^2]
    actuator_accel: float = 0.0   # [m/s^2]

    def any(self) -> bool:
        return any((self.bending_rate, self.length_rate, self.actuator_rate, self.bending_accel, self.length_accel,
                    self.actuator_accel))


@dataclass
class Settings:
    segments: list
    channel_target: str = "PCC_TARGET"
    channel_configuration: str = "PCC_CONFIGURATION"
    channel_status: str = "PCC_STATUS"
    channel_actuators: str = "PCC_ACTUATORS"
    channel_command: str = "PCC_COMMAND"
    rate_hz: float = 1000.0
    lcm_url: str = ""
    priority: int = 0
    cpu: int = -1
    max_bending_rate: float = 0.0  # daemon.motion [rad/s]; 0: no cap
    max_length_rate: float = 0.0   # [m/s]
    max_actuator_rate: float = 0.0 # [m/s]
    max_bending_accel: float = 0.0  # daemon.motion [rad/s^2]; 0: no cap
    max_length_accel: float = 0.0   # [m/s^2]
    max_actuator_accel: float = 0.0 # [m/s^2]
    # The actuators, in the daemon's order (actuator_command_t): dicts with
    # name, kind, first and last segment (0-based), radius and angle per
    # segment [m, rad], displacement_min and _max [m].
    actuators: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    def caps(self):
        """The motion caps, or None when daemon.motion caps nothing."""
        c = MotionCaps(1.0 / self.rate_hz, self.max_bending_rate, self.max_length_rate, self.max_actuator_rate,
                       self.max_bending_accel, self.max_length_accel, self.max_actuator_accel)
        return c if c.any() else None


def load(path, daemon=None):
    """The settings of a configuration file, as pcc-ikd reads it: from
    `pcc-ikd --check-config --json` (every default the daemon's own) when a
    pcc-ikd is found (`daemon`, else the clone's build or PATH); without one
    (a machine that only holds recordings), from the YAML with the daemon's
    documented defaults."""
    binary = daemon or _find_daemon()
    if binary:
        return _from_daemon(path, binary)
    return _from_yaml(path)


def _find_daemon():
    import shutil
    from .run import default_daemon
    found = default_daemon()
    return found if os.path.isfile(found) else shutil.which("pcc-ikd")


def _from_daemon(path, binary):
    import json
    import subprocess
    if not os.path.isfile(path):
        raise ReplayError(f"{path}: no such configuration file")
    p = subprocess.run([binary, "--config", str(path), "--check-config", "--json"], capture_output=True, text=True,
                       timeout=60)
    if p.returncode != 0:
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        raise ReplayError((lines[0] if lines else f"pcc-ikd exited with {p.returncode}").replace("pcc-ikd: ", "", 1))
    try:
        j = json.loads(p.stdout)
    except ValueError:
        raise ReplayError(f"{binary}: --check-config --json gave no JSON (an older pcc-ikd? this is pcc-replay "
                          f"for 0.4)")
    d, ch, mo = j["daemon"], j["daemon"]["channels"], j["daemon"]["motion"]
    segs = [SegmentLimits(s["length_min"], s["length_max"], s["length_nominal"], s["theta_max"])
            for s in j["robot"]["segments"]]
    inf = math.inf
    acts = [dict(a, displacement_min=-inf if a["displacement_min"] is None else a["displacement_min"],
                 displacement_max=inf if a["displacement_max"] is None else a["displacement_max"])
            for a in j["actuators"]]
    return Settings(segments=segs, channel_target=ch["target"], channel_configuration=ch["configuration"],
                    channel_status=ch["status"], channel_actuators=ch["actuators"], channel_command=ch["command"],
                    rate_hz=d["rate_hz"], lcm_url=d["lcm_url"], priority=d["realtime"]["priority"],
                    cpu=d["realtime"]["cpu"], max_bending_rate=mo["max_bending_rate"],
                    max_length_rate=mo["max_length_rate"], max_actuator_rate=mo["max_actuator_rate"],
                    max_bending_accel=mo["max_bending_accel"], max_length_accel=mo["max_length_accel"],
                    max_actuator_accel=mo["max_actuator_accel"], actuators=acts)


def _from_yaml(path):
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except FileNotFoundError:
        raise ReplayError(f"{path}: no such configuration file")
    except yaml.YAMLError as e:
        raise ReplayError(f"{path}: not valid YAML: {e}")
    try:
        segs = [SegmentLimits(float(s["length_min"]), float(s["length_max"]), float(s["length_nominal"]),
                              float(s["theta_max"])) for s in doc["robot"]["segments"]]
    except (KeyError, TypeError, ValueError) as e:
        raise ReplayError(f"{path}: robot.segments must list 3 segments with length_min, length_max, "
                          f"length_nominal, theta_max ({e})")
    if len(segs) != 3:
        raise ReplayError(f"{path}: robot.segments must list exactly 3 segments")
    d = (doc.get("daemon") or {})
    ch = d.get("channels") or {}
    try:
        actuators = _actuators(doc.get("actuators"), segs)
    except (KeyError, TypeError, ValueError, IndexError) as e:
        raise ReplayError(f"{path}: actuators: not as pcc-ikd reads them ({e}); check it with pcc-ikd --check-config")
    return Settings(segments=segs,
                    channel_target=ch.get("target", "PCC_TARGET"),
                    channel_configuration=ch.get("configuration", "PCC_CONFIGURATION"),
                    channel_status=ch.get("status", "PCC_STATUS"),
                    channel_actuators=ch.get("actuators", "PCC_ACTUATORS"),
                    channel_command=ch.get("command", "PCC_COMMAND"),
                    rate_hz=float(d.get("rate_hz", 1000.0)),
                    lcm_url=d.get("lcm_url", "") or "",
                    priority=int((d.get("realtime") or {}).get("priority", 0)),
                    cpu=int((d.get("realtime") or {}).get("cpu", -1)),
                    max_bending_rate=float((d.get("motion") or {}).get("max_bending_rate", 0.0)),
                    max_length_rate=float((d.get("motion") or {}).get("max_length_rate", 0.0)),
                    max_actuator_rate=float((d.get("motion") or {}).get("max_actuator_rate", 0.0)),
                    max_bending_accel=float((d.get("motion") or {}).get("max_bending_accel", 0.0)),
                    max_length_accel=float((d.get("motion") or {}).get("max_length_accel", 0.0)),
                    max_actuator_accel=float((d.get("motion") or {}).get("max_actuator_accel", 0.0)),
                    actuators=actuators)


def _actuators(section, segs):
    """docs/actuators.md's `actuators:` section, as pcc-ikd orders it: group
    by group, angle by angle."""
    if not section:
        return []
    kind = section.get("kind", "tendon")
    unit = math.pi / 180.0 if section.get("angle_unit", "radians") == "degrees" else 1.0
    out = []
    for g in section["groups"]:
        seg = int(g["segment"]) - 1
        first = 0 if kind == "tendon" else seg
        crossed = list(range(first, seg + 1))
        radii = g["radius"] if isinstance(g["radius"], list) else [g["radius"]] * len(crossed)
        straight = sum(segs[i].length_nominal for i in crossed)
        if "length" in g:
            lo, hi = float(g["length"]["min"]) - straight, float(g["length"]["max"]) - straight
        elif "displacement" in g:
            lo, hi = float(g["displacement"]["min"]), float(g["displacement"]["max"])
        else:
            lo, hi = -math.inf, math.inf
        prefix = "t" if kind == "tendon" else "c"
        for k, angle in enumerate(g["angles"]):
            radius, angles = [0.0] * 3, [0.0] * 3
            for j, i in enumerate(crossed):
                radius[i], angles[i] = float(radii[j]), float(angle) * unit
            names = g.get("names") or []
            out.append({"name": str(names[k]) if k < len(names) else f"{prefix}{seg + 1}.{k + 1}", "kind": kind,
                        "first": first, "last": seg, "radius": radius, "angle": angles,
                        "displacement_min": lo, "displacement_max": hi})
    return out
