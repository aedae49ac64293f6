"""Issue #19 over real LCM: pcc-ikd as a process, this test as the sender and
the driver. Acceleration caps against the `ruckig` package as the oracle of
time-optimal durations, every accepted goal reached, the velocity
feed-forward, late copies, restarted senders and clock steps, and the tick
rate under a sender that is not at rate_hz."""
import math
import os
import subprocess
import threading
import time

import lcm
import numpy as np
import pytest
import ruckig

from conftest import BUILD, REPO, lcm_url
from pcc_replay.kinematics import bending_vector, forward_kinematics, pose_error, quaternion_from_matrix
from pcc_replay.lcmtypes import actuator_command_t, configuration_t, status_t, target_pose_t

PERIOD_S = 1e-3
SLACK = 1e-12  # relative, on every cap
CAPS = {"max_bending_rate": 4.0, "max_length_rate": 0.05, "max_bending_accel": 20.0, "max_length_accel": 0.5}


def config_with(tmp_path, base, caps, extra=""):
    """`base` (a bundled config) with daemon.motion replaced by `caps`."""
    text = (REPO / "config" / base).read_text()
    motion = "  motion:\n" + "".join(f"    {k}: {v}\n" for k, v in caps.items())
    text = text[:text.index("  motion:")] + motion + extra + text[text.index("  realtime:"):]
    if os.geteuid() == 0:  # as deployed: real-time (this VM stalls ordinary threads for ms at times)
        text = text.replace("priority: 0", "priority: 20")
    # Far jumps are issue #22's: here the budget must not refuse the targets.
    text = text.replace("solve_budget_fraction: 0.5", "solve_budget_fraction: 0.9")
    path = tmp_path / ("caps-" + base)
    path.write_text(text)
    return path


class Daemon:
    """pcc-ikd on its own port, and everything it publishes, decoded."""

    def __init__(self, config, port, tmp_path):
        self.url = lcm_url(port)
        self.log = open(tmp_path / f"pcc-ikd-{port}.log", "w")
        self.proc = subprocess.Popen([str(BUILD / "pcc-ikd"), "--config", str(config), "--lcm-url", self.url],
                                     stdout=self.log, stderr=subprocess.STDOUT)
        self.lc = lcm.LCM(self.url)
        self.configs, self.commands, self.statuses = [], [], []
        self.lock = threading.Lock()
        self.lc.subscribe("PCC_CONFIGURATION", lambda c, d: self._add(self.configs, configuration_t.decode(d)))
        self.lc.subscribe("PCC_ACTUATORS", lambda c, d: self._add(self.commands, actuator_command_t.decode(d)))
        self.lc.subscribe("PCC_STATUS", lambda c, d: self._add(self.statuses, status_t.decode(d)))
        self.stop = False
        self.thread = threading.Thread(target=self._pump, daemon=True)
        self.thread.start()
        self.wait_for(lambda: self.statuses, 10.0, "no heartbeat from pcc-ikd")

    def _add(self, where, m):
        with self.lock:
            where.append(m)

    def _pump(self):
        while not self.stop:
            self.lc.handle_timeout(20)

    def wait_for(self, cond, timeout_s, what):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self.lock:
                if cond():
                    return
            time.sleep(0.005)
        raise AssertionError(what)

    def send(self, position, orientation, seq, utime=None):
        m = target_pose_t()
        m.utime = int(time.time() * 1e6) if utime is None else utime
        m.seq = seq
        m.position = list(position)
        m.orientation = list(orientation)
        self.lc.publish("PCC_TARGET", m.encode())

    def close(self):
        self.proc.terminate()
        self.proc.wait(10)
        self.stop = True
        self.thread.join()
        self.log.close()


@pytest.fixture
def daemons(tmp_path):
    started = []

    def start(config, port):
        d = Daemon(config, port, tmp_path)
        started.append(d)
        return d
    yield start
    for d in started:
        d.close()


def pose_of(segments):
    R, p, _ = forward_kinematics(segments)
    return p, quaternion_from_matrix(R)


def seg(m):
    return [(m.theta[i], m.phi[i], m.length[i]) for i in range(3)]


def rates(m):
    return np.array([[m.bending_rate_x[i], m.bending_rate_y[i], m.length_rate[i]] for i in range(3)])


def check_caps(configs, caps):
    """Every published rate within the rate caps, every per-tick change of the
    rate within the acceleration caps times one period (1e-12 relative) over
    consecutive ticks: pcc-ikd sizes a step by at most one period, also
    after a missed deadline."""
    worst = {"bending_rate": 0.0, "length_rate": 0.0, "bending_accel": 0.0, "length_accel": 0.0}
    for a, b in zip(configs, configs[1:]):
        rb = rates(b)
        worst["bending_rate"] = max(worst["bending_rate"], max(np.hypot(rb[i, 0], rb[i, 1]) for i in range(3)))
        worst["length_rate"] = max(worst["length_rate"], max(abs(rb[:, 2])))
        if b.tick != a.tick + 1:
            continue
        d = (rb - rates(a)) / PERIOD_S
        worst["bending_accel"] = max(worst["bending_accel"], max(np.hypot(d[i, 0], d[i, 1]) for i in range(3)))
        worst["length_accel"] = max(worst["length_accel"], max(abs(d[:, 2])))
    for k in ("bending_rate", "length_rate", "bending_accel", "length_accel"):
        assert worst[k] <= caps["max_" + k] * (1 + SLACK), (k, worst[k], caps["max_" + k])
    return worst


def ruckig_duration(distances, max_velocity, max_acceleration):
    """Time-optimal rest-to-rest duration of a straight line (phase
    synchronisation: every DOF on the same profile, as pcc-ikd's line in
    (b, L)), velocity and acceleration limited (infinite jerk)."""
    n = len(distances)
    inp = ruckig.InputParameter(n)
    inp.current_position = [0.0] * n
    inp.current_velocity = [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_position = list(distances)
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = list(max_velocity)
    inp.max_acceleration = list(max_acceleration)
    inp.max_jerk = [math.inf] * n
    inp.synchronization = ruckig.Synchronization.Phase
    traj = ruckig.Trajectory(n)
    assert ruckig.Ruckig(n).calculate(inp, traj) in (ruckig.Result.Working, ruckig.Result.Finished)
    return traj.duration


def far_configuration():
    return [(0.9, 0.4, 0.11), (0.7, 2.2, 0.125), (0.5, -1.0, 0.085)]


def settle(d, seq, timeout_s=20.0):
    """Waits until the answer to `seq` is published at rest (rates 0, not MOVING)."""
    def done():
        return d.configs and d.configs[-1].target_seq == seq and d.configs[-1].status != configuration_t.MOVING \
            and not rates(d.configs[-1]).any()
    d.wait_for(done, timeout_s, f"target {seq} was never reached at rest")


def test_a_far_step_is_the_time_optimal_motion_of_ruckig_and_is_reached_exactly(tmp_path, daemons):
    """One far target with acceleration caps, on the shipped tendon robot
    (actuator caps too): the motion arrives within one tick of ruckig's
    time-optimal duration for the same line under the same limits, and it is
    completed exactly although the stream stopped long before (STALE_TARGET,
    not 7 mm short)."""
    caps = dict(CAPS, max_actuator_rate=0.04, max_actuator_accel=0.4)
    d = daemons(config_with(tmp_path, "tendon.yaml", caps), 7741)
    p, q = pose_of(far_configuration())
    d.wait_for(lambda: d.configs, 5.0, "no configuration")
    with d.lock:
        before = d.statuses[-1]  # the last heartbeat before the target: missed ticks are counted from it
    d.send(p, q, 1)
    settle(d, 1)
    time.sleep(0.05)
    with d.lock:
        configs = list(d.configs)
        commands = list(d.commands)
        statuses = list(d.statuses)
    mine = [c for c in configs if c.target_seq == 1]
    start = configs[configs.index(mine[0]) - 1]  # the last tick before the target: at rest at robot.initial
    arrived = next(c for c in mine if c.status != configuration_t.MOVING)
    moved = [c for c in mine if c.tick <= arrived.tick]
    assert all(c.status == configuration_t.MOVING for c in moved[:-1])
    # Reached exactly (FK of the published answer), after the stream went stale.
    err_p, err_R = pose_error(seg(mine[-1]), p, q)
    assert err_p <= 1e-9 and err_R <= 1e-9, (err_p, err_R)
    assert mine[-1].status == configuration_t.STALE_TARGET
    assert (arrived.tick - start.tick) * PERIOD_S > 0.25  # longer than target_timeout_s
    # The oracle: the same line (every coordinate and actuator moves on one profile).
    a, b = seg(start), seg(arrived)
    cmd = {c.tick: c for c in commands}
    dist = [float(np.linalg.norm(bending_vector(*b[i][:2]) - bending_vector(*a[i][:2]))) for i in range(3)]
    dist += [abs(b[i][2] - a[i][2]) for i in range(3)]
    dist += [abs(x - y) for x, y in zip(cmd[arrived.tick].length, cmd[start.tick].length)]
    nact = len(cmd[start.tick].length)
    vmax = [caps["max_bending_rate"]] * 3 + [caps["max_length_rate"]] * 3 + [caps["max_actuator_rate"]] * nact
    amax = [caps["max_bending_accel"]] * 3 + [caps["max_length_accel"]] * 3 + [caps["max_actuator_accel"]] * nact
    T = ruckig_duration(dist, vmax, amax)
    missed = statuses[-1].missed_ticks - before.missed_ticks
    duration = (arrived.tick - start.tick + missed) * PERIOD_S
    print(f"far step: ruckig {T * 1e3:.2f} ms, pcc-ikd {duration * 1e3:.0f} ms ({missed} missed deadlines)")
    assert abs(duration - T) <= PERIOD_S * (1 + 1e-9) + missed * PERIOD_S, (duration, T)
    check_caps(mine, caps)
    # The velocity feed-forward: every actuator's velocity is the per-tick
    # change of its commanded length (within rounding and the acceleration bound).
    for c0, c1 in zip(commands, commands[1:]):
        if c1.tick == c0.tick + 1:
            for j in range(nact):
                assert abs(c1.velocity[j] - (c1.length[j] - c0.length[j]) / PERIOD_S) <= \
                    caps["max_actuator_accel"] * PERIOD_S + 1e-9
                assert abs(c1.velocity[j]) <= caps["max_actuator_rate"] * (1 + SLACK)


def test_alternating_far_targets_at_1_khz_keep_every_cap_and_end_on_the_last(tmp_path, daemons):
    """Two far targets alternating every millisecond for 1.5 s: no rate or
    acceleration cap is ever exceeded (today's velocity caps alone reversed
    segment 1 at the full rate thousands of times), and the arm ends exactly
    on the last target."""
    d = daemons(config_with(tmp_path, "default.yaml", CAPS), 7742)
    pa, qa = pose_of(far_configuration())
    pb, qb = pose_of([(0.6, -2.0, 0.115), (0.9, 0.5, 0.12), (0.2, 1.0, 0.09)])
    d.wait_for(lambda: d.configs, 5.0, "no configuration")
    t0 = time.monotonic()
    seq = 0
    while time.monotonic() - t0 < 1.5:
        seq += 1
        p, q = (pa, qa) if seq % 2 else (pb, qb)
        d.send(p, q, seq)
        time.sleep(max(0.0, t0 + seq * 1e-3 - time.monotonic()))
    settle(d, seq)
    with d.lock:
        configs = list(d.configs)
    worst = check_caps(configs, CAPS)
    print("alternating: largest", {k: round(v, 6) for k, v in worst.items()})
    err_p, err_R = pose_error(seg(configs[-1]), p, q)
    assert err_p <= 1e-9 and err_R <= 1e-9, (err_p, err_R)


def stream(d, seq0, n, utime_offset_us=0, rate_hz=1000.0, pose=None, paced=0):
    """n targets at rate_hz along a small circle; returns the last seq and pose.
    The first `paced` are each sent once the daemon has answered the one before
    (a configuration with its seq) or counted it out of order (a late copy,
    never acted on): on a busy host a sender that catches up sends several
    within one tick, and only the newest of them is answered (latest wins)."""
    t0 = time.monotonic()
    for k in range(n):
        a = 2 * math.pi * (seq0 + k) / 2000.0
        p, q = pose or pose_of([(0.3 + 0.1 * math.cos(a), 0.5 * math.sin(a), 0.12), (0.2, 1.0, 0.12), (0.1, 0.0, 0.09)])
        if k < paced:
            with d.lock:
                since = len(d.configs)
                late_before = d.statuses[-1].targets_out_of_order
        d.send(p, q, seq0 + k, int(time.time() * 1e6) + utime_offset_us)
        if k < paced:
            d.wait_for(lambda: any(c.target_seq == seq0 + k for c in d.configs[since:])
                       or d.statuses[-1].targets_out_of_order > late_before, 10.0,
                       f"target {seq0 + k} neither answered nor counted out of order")
            t0 = time.monotonic() - (k + 1) / rate_hz  # the rest of the stream at rate_hz from here
        time.sleep(max(0.0, t0 + (k + 1) / rate_hz - time.monotonic()))
    return seq0 + n - 1, (p, q)


def test_late_copies_restarts_and_clock_steps(tmp_path, daemons):
    """A copy of a target 1500 seqs back arriving 1.5 s late (its old stamp)
    is never acted on and is counted; a sender that restarts (seq from 0,
    fresh stamps), one that restarts on a host whose clock is 5 s behind, and
    one whose clock steps by a second either way are all followed again
    within a few targets."""
    d = daemons(config_with(tmp_path, "default.yaml", CAPS), 7743)
    d.wait_for(lambda: d.configs, 5.0, "no configuration")
    old_seq, old_utime = 500, None
    t0 = time.monotonic()
    for k in range(2000):  # 2 s at 1 kHz, remembering one target to copy later
        a = 2 * math.pi * k / 2000.0
        p, q = pose_of([(0.3 + 0.1 * math.cos(a), 0.5 * math.sin(a), 0.12), (0.2, 1.0, 0.12), (0.1, 0.0, 0.09)])
        utime = int(time.time() * 1e6)
        if k == old_seq:
            old = (p, q, utime)
        d.send(p, q, k, utime)
        time.sleep(max(0.0, t0 + (k + 1) * 1e-3 - time.monotonic()))
    before = d.statuses[-1].targets_out_of_order
    far_p, far_q = pose_of(far_configuration())
    with d.lock:
        n = len(d.configs)
    d.send(far_p, far_q, old_seq, old[2])  # the late copy: 1500 seqs back, its stamp 1.5 s old
    time.sleep(0.3)
    with d.lock:
        assert not any(c.target_seq == old_seq for c in d.configs[n:]), "the late copy was acted on"
    d.wait_for(lambda: d.statuses[-1].targets_out_of_order == before + 1, 2.0, "the late copy was not counted")

    # "Within a few targets": the first answered is at most `allowed` in. The
    # first `allowed` are paced by the daemon's answers, so that none is
    # superseded by the next within one tick (latest wins) however busy the
    # host: what is judged is the daemon's order and clock rules, not timing.
    def followed_within(seq0, n, offset_us, what, allowed):
        with d.lock:
            since = len(d.configs)
        stream(d, seq0, n, offset_us, paced=allowed)
        time.sleep(0.05)
        with d.lock:
            seqs = {c.target_seq for c in d.configs[since:] if c.status != configuration_t.STALE_TARGET}
        first = next((k for k in range(seq0, seq0 + n) if k in seqs), None)
        assert first is not None and first - seq0 < allowed, f"{what}: first answered {first} of {seq0}.."
        with d.lock:
            assert d.configs[-1].status != configuration_t.STALE_TARGET, what
    followed_within(0, 50, 0, "a restart with fresh stamps", allowed=2)
    followed_within(0, 50, -5_000_000, "a restart on a host 5 s behind", allowed=4)
    # The same sender's clock steps: seq goes on.
    followed_within(50, 50, -5_000_000 - 1_000_000, "a clock step back by 1 s", allowed=4)
    followed_within(100, 50, -5_000_000, "a clock step forward by 1 s", allowed=2)


def test_the_tick_rate_is_the_daemons_under_a_1009_hz_sender(tmp_path, daemons):
    """tick_phase: follow_targets with a steady 1009 Hz sender: the loop stays
    within +-0.1 % of rate_hz (it was pulled to 1009 Hz, and every capped step
    was then 1 % too large)."""
    d = daemons(config_with(tmp_path, "default.yaml", CAPS, extra="  tick_phase: follow_targets\n"), 7744)
    d.wait_for(lambda: d.configs, 5.0, "no configuration")
    with d.lock:
        s0 = d.statuses[-1]
    stream(d, 0, 3027, rate_hz=1009.0)
    d.wait_for(lambda: d.statuses[-1].utime > s0.utime + 3_000_000, 5.0, "no heartbeat")
    with d.lock:
        s1 = d.statuses[-1]
    rate = ((s1.ticks + s1.missed_ticks) - (s0.ticks + s0.missed_ticks)) / ((s1.uptime_us - s0.uptime_us) * 1e-6)
    print(f"tick rate under a 1009 Hz sender: {rate:.3f} Hz")
    assert abs(rate - 1000.0) <= 1.0, rate
    with d.lock:
        check_caps(list(d.configs), CAPS)
