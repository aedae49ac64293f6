"""The machine's own floor: how late an idle timer loop wakes at the daemon's
rate, policy and priority, measured during the run (the cyclictest method).
cyclictest (Debian's rt-tests) when it is installed, else pcc-timer-floor,
which runs the daemon's own loop with nothing to do."""
import json
import os
import shutil
import subprocess
import tempfile

import numpy as np

from . import ReplayError


def _floor_binary(daemon_binary):
    beside = os.path.join(os.path.dirname(os.path.abspath(daemon_binary)), "pcc-timer-floor")
    return beside if os.path.isfile(beside) else shutil.which("pcc-timer-floor")


class Floor:
    """Started before the stream, read after it: start(), then result()."""

    def __init__(self, rate_hz, duration_s, priority, cpu, daemon_binary):
        self.rate_hz, self.duration_s = rate_hz, duration_s
        self._json = tempfile.NamedTemporaryFile(suffix=".json", delete=False).name
        cyclictest = shutil.which("cyclictest")
        if cyclictest:
            self.tool = "cyclictest"
            cmd = [cyclictest, "-q", "-i", str(int(round(1e6 / rate_hz))), "-D", f"{duration_s:g}", "-h", "100000",
                   f"--histfile={os.devnull}", f"--json={self._json}", "-p", str(priority)]
            if cpu >= 0:
                cmd += ["-a", str(cpu)]
        else:
            binary = _floor_binary(daemon_binary)
            if not binary:
                raise ReplayError("--baseline needs cyclictest (rt-tests) or pcc-timer-floor beside pcc-ikd")
            self.tool = "pcc-timer-floor"
            cmd = [binary, "--rate", f"{rate_hz:g}", "--duration", f"{duration_s:g}", "--priority", str(priority),
                   "--cpu", str(cpu)]
        self._out = open(self._json if self.tool == "pcc-timer-floor" else os.devnull, "w")
        self.proc = subprocess.Popen(cmd, stdout=self._out, stderr=subprocess.PIPE, text=True)

    def result(self, timeout_s=None):
        try:
            _, err = self.proc.communicate(timeout=timeout_s or self.duration_s + 10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise ReplayError(f"{self.tool} did not finish")
        self._out.close()
        if self.proc.returncode != 0:
            raise ReplayError(f"{self.tool} failed (exit {self.proc.returncode}): {err.strip()[:300]}")
        with open(self._json) as f:
            doc = json.load(f)
        os.unlink(self._json)
        if self.tool == "pcc-timer-floor":
            lat = doc["lateness_us"]
        else:  # cyclictest: a histogram per thread, latency [us] -> count
            hist = doc["thread"]["0"]["histogram"]
            values = np.repeat(np.array([float(k) for k in hist]), [int(v) for v in hist.values()])
            lat = {"p50": float(np.percentile(values, 50)), "p99": float(np.percentile(values, 99)),
                   "p99.9": float(np.percentile(values, 99.9)), "max": float(doc["thread"]["0"]["max"]),
                   "n": int(values.size)}
        return {"tool": self.tool, "rate_hz": self.rate_hz, "duration_s": self.duration_s, "lateness_us": lat}


def versus(report, floor):
    """The daemon's wake-up lateness beside the floor's, as ratios: like with
    like (both |wake-up - deadline| of a periodic timer; the heartbeat's
    windows give the daemon's: the median window p50 and p99)."""
    j = report.get("tick_lateness_us") or {}
    f = floor["lateness_us"]
    out = {"floor": floor}
    for q in ("p50", "p99"):
        if j.get(q) is not None and f.get(q):
            out[f"jitter_over_floor_{q}"] = j[q] / f[q]
    return out


def format_versus(v):
    f = v["floor"]["lateness_us"]
    parts = [f"machine floor ({v['floor']['tool']}, idle timer loop at {v['floor']['rate_hz']:g} Hz): "
             f"wake-up lateness p50 {f['p50']:.1f} us, p99 {f['p99']:.1f} us, max {f['max']:.1f} us (n {f['n']})"]
    ratios = [f"{q} {v[f'jitter_over_floor_{q}']:.2f}x" for q in ("p50", "p99") if f"jitter_over_floor_{q}" in v]
    if ratios:
        parts.append("daemon wake-up lateness / floor: " + ", ".join(ratios))
    return "\n".join(parts)
