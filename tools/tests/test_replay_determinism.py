"""Issue #22: the daemon's answers to a replayed log are identical run to run.

One lcm-logger log of 60 far targets 20 ms apart (each the FK of a random
configuration within the default robot's limits) is played twice with LCM's
own lcm-logplayer into a fresh pcc-ikd on config/default.yaml without motion
caps. Its budget is cut to a fiftieth of the period (20 us, below the
fastest far jumps of bench_solver: at 100 us a faster solver left as few as
26 of 60 cut), so the tick's own search is cut short on nearly every far
target: with
daemon.search_beyond_budget (the default) those go on off the tick thread
without a budget, and every published answer is the unbudgeted one. Every
answered configuration must be equal bit for bit in both runs."""
import os
import signal
import subprocess
import sys
import time

import lcm
import numpy as np
import pytest

from conftest import BUILD, lcm_url, no_motion_config, wait_for_daemon
from pcc_replay import kinematics
from pcc_replay.lcmtypes import configuration_t, target_pose_t

VENV_BIN = os.path.dirname(sys.executable)
N_TARGETS = 60
SPACING_US = 20_000


def write_far_targets(path, settings, seed):
    rng = np.random.default_rng(seed)
    log = lcm.EventLog(str(path), "w", overwrite=True)
    t0 = 1_700_000_000_000_000
    for k in range(N_TARGETS):
        q = [(rng.uniform(0, s.theta_max), rng.uniform(-np.pi, np.pi), rng.uniform(s.length_min, s.length_max))
             for s in settings.segments]
        R, p, _ = kinematics.forward_kinematics(q)
        m = target_pose_t()
        m.utime, m.seq = t0 + k * SPACING_US, k
        m.position = [float(v) for v in p]
        m.orientation = [float(v) for v in kinematics.quaternion_from_matrix(R)]
        log.write_event(m.utime, "PCC_TARGET", m.encode())
    log.close()


def replay(log, config, url, stderr_path):
    """Plays `log` into a fresh daemon; returns every configuration_t it published."""
    d = subprocess.Popen([str(BUILD / "pcc-ikd"), "--config", str(config), "--lcm-url", url],
                         stderr=open(stderr_path, "w"))
    got = []
    try:
        wait_for_daemon(url)
        lc = lcm.LCM(url)
        lc.subscribe("PCC_CONFIGURATION", lambda ch, data: got.append(configuration_t.decode(data)))
        player = subprocess.Popen([os.path.join(VENV_BIN, "lcm-logplayer"), "--lcm-url", url, str(log)])
        end = time.monotonic() + 30
        while player.poll() is None and time.monotonic() < end:
            lc.handle_timeout(10)
        # The last target's search may still run: until it is answered.
        end = time.monotonic() + 5
        while time.monotonic() < end and not any(m.target_seq == N_TARGETS - 1 and m.status != configuration_t.SEARCHING
                                                 for m in got[-50:]):
            lc.handle_timeout(10)
        assert player.returncode == 0
    finally:
        d.send_signal(signal.SIGTERM)
        assert d.wait(timeout=10) == 0
    return got


def answers(published):
    """seq -> (status, theta, phi, length) of the answer each target got: the
    first message for it that is not SEARCHING (the tick holding meanwhile)."""
    out = {}
    for m in published:
        if m.target_seq >= 0 and m.target_seq not in out and m.status != configuration_t.SEARCHING:
            out[m.target_seq] = (m.status, tuple(m.theta), tuple(m.phi), tuple(m.length))
    return out


@pytest.mark.slow
def test_a_replayed_log_gets_the_same_answers_bit_for_bit(settings, tmp_path):
    log = tmp_path / "far.lcm"
    write_far_targets(log, settings, seed=2212)
    config = no_motion_config(tmp_path)
    text = config.read_text()
    assert "solve_budget_fraction: 0.5" in text
    config.write_text(text.replace("solve_budget_fraction: 0.5", "solve_budget_fraction: 0.02"))

    def complete_replay(k):
        """A run that answered every target. A target is skipped only when a
        newer one arrived first (latest wins), or when its datagram was lost:
        20 ms apart, that takes a player that stalled and then caught up, or a
        busy kernel. Such a run says nothing about determinism (every answer
        after a skipped one starts elsewhere), so it is played again, at most
        twice."""
        for attempt in range(3):
            r = replay(log, config, lcm_url(7741 + k), tmp_path / f"d{k}-{attempt}.log")
            if set(answers(r)) == set(range(N_TARGETS)):
                break
        return r
    runs = [complete_replay(k) for k in range(2)]
    searched = [len({m.target_seq for m in r if m.status == configuration_t.SEARCHING}) for r in runs]
    # Not a trivial pass: the 20 us budget cut most far targets' search.
    assert min(searched) >= N_TARGETS // 2, f"searched off the tick: {searched} of {N_TARGETS}"
    a, b = (answers(r) for r in runs)
    assert set(a) == set(b) == set(range(N_TARGETS)), (sorted(set(range(N_TARGETS)) - set(a)),
                                                       sorted(set(range(N_TARGETS)) - set(b)))
    differ = [s for s in range(N_TARGETS) if a[s] != b[s]]
    assert not differ, f"{len(differ)} answers differ, first seq {differ[0]}: {a[differ[0]]} vs {b[differ[0]]}"
    ok = [s for s in a if a[s][0] == configuration_t.OK]
    assert len(ok) == N_TARGETS, f"{N_TARGETS - len(ok)} targets not answered OK"
