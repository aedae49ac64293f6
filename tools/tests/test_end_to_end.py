"""The daemon and the tool together over udpm:// on loopback (a private port)."""
import json
import os
import subprocess
import sys

import lcm
import numpy as np
import pytest

from conftest import BUILD, REPO, lcm_url
from pcc_replay import generate
from pcc_replay.kinematics import bending_vector
from pcc_replay.lcmtypes import configuration_t


@pytest.mark.slow
def test_run_answers_every_target_exactly_without_jumps(tmp_path):
    out = tmp_path / "out"
    config = REPO / "config" / "default.yaml"
    if os.geteuid() == 0:  # as deployed: the daemon real-time (this VM stalls ordinary threads for ms at times)
        config = tmp_path / "rt.yaml"
        config.write_text((REPO / "config" / "default.yaml").read_text().replace("priority: 0", "priority: 20"))
    # 10 targets a second against a 1 kHz daemon: every target gets 100 ticks of
    # its own, so every one must be answered (this VM stalls for up to ~50 ms at
    # times, even SCHED_FIFO threads; at higher rates a stall lets a newer target
    # supersede one, which is latest-wins working, not a loss).
    p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "run", "--config", str(config), "--shape", "figure8",
                        "--rate", "10", "--duration", "5", "--lcm-url", lcm_url(7696),
                        "--daemon", str(BUILD / "pcc-ikd"), "--out", str(out), "--max-pose-error", "1e-9"],
                       capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads((out / "report.json").read_text())
    assert r["targets_sent"] == 50
    assert r["targets_unanswered"] == 0
    assert r["pose_error"]["position_m"]["max"] <= 1e-9
    assert r["pose_error"]["orientation_rad"]["max"] <= 1e-9
    # No jumps: per target, the answer moves at most a few times as far as the
    # configuration that generated the stream (stored alongside it); a jump to
    # another branch of the solution family would move it by O(1) rad.
    log = lcm.EventLog(str(out / "figure8.lcm"), "r")
    gen = [configuration_t.decode(e.data) for e in log if e.channel == generate.GENERATOR_CHANNEL]
    gen_step = max(max(np.linalg.norm(bending_vector(a.theta[i], a.phi[i]) - bending_vector(b.theta[i], b.phi[i]))
                       for i in range(3)) for a, b in zip(gen, gen[1:]))
    assert r["continuity"]["largest_step_per_target"] <= 5 * gen_step
    assert r["status_counts"]["OK"] > 0
    assert all((out / "plots" / f).is_file() for f in
               ("latency_histogram.png", "latency_and_error_over_time.png", "tick_period.png", "arm_snapshots.png"))
    assert "end to end" in p.stdout


def test_run_enables_a_daemon_that_requires_it(tmp_path):
    """Issue #18: with daemon.require_enable the daemon answers DISABLED until
    ENABLE; `run` (through `play`) sends it when the daemon asks, and the
    stream is answered."""
    config = tmp_path / "enable.yaml"
    text = (REPO / "config" / "default.yaml").read_text()
    config.write_text(text.replace("  rate_hz: 1000\n", "  rate_hz: 1000\n  require_enable: true\n", 1))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "run", "--config", str(config), "--shape", "circle",
                        "--rate", "50", "--duration", "1", "--lcm-url", lcm_url(7697),
                        "--daemon", str(BUILD / "pcc-ikd"), "--out", str(out)],
                       capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "the daemon is DISABLED (daemon.require_enable): sent ENABLE" in p.stderr
    r = json.loads((out / "report.json").read_text())
    assert r["status_counts"].get("OK", 0) > 0, r["status_counts"]
    assert "mode DISABLED -> RUNNING: ENABLE received" in (out / "pcc-ikd.log").read_text()
