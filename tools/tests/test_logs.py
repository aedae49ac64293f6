"""Replays with the standard tools: a `generate` log (stamped in 2001) played
by LCM's own lcm-logplayer gets OK answers, and `play` takes any lcm-logger log
with a channel mapping, a window and loops."""
import os
import signal
import subprocess
import sys
import time

import lcm

from conftest import BUILD, REPO, lcm_url, no_motion_config, wait_for_daemon
from pcc_replay import generate, streams
from pcc_replay.lcmtypes import configuration_t, target_pose_t

VENV_BIN = os.path.dirname(sys.executable)


def start_daemon(url, log_path, config):
    d = subprocess.Popen([str(BUILD / "pcc-ikd"), "--config", str(config), "--lcm-url", url], stderr=open(log_path, "w"))
    wait_for_daemon(url)
    return d


def stop_daemon(d):
    d.send_signal(signal.SIGTERM)
    assert d.wait(timeout=5) == 0


def test_lcm_logplayer_replays_a_generated_log_with_ok_answers(settings, tmp_path):
    log = tmp_path / "circle.lcm"
    generate.write(generate.generate(settings, "circle", 200.0, 1.0, 0), log, settings)  # stamps from 2001
    url = lcm_url(7703)
    d = start_daemon(url, tmp_path / "d.log", no_motion_config(tmp_path))  # staleness, not slewing, is tested
    lc = lcm.LCM(url)
    got = []
    lc.subscribe("PCC_CONFIGURATION", lambda ch, data: got.append(configuration_t.decode(data)))
    try:
        player = subprocess.Popen([os.path.join(VENV_BIN, "lcm-logplayer"), "--lcm-url", url, str(log)])
        end = time.time() + 10
        while player.poll() is None and time.time() < end:
            lc.handle_timeout(10)
        for _ in range(20):
            lc.handle_timeout(10)
        assert player.returncode == 0
    finally:
        stop_daemon(d)
    answered = {m.target_seq for m in got if m.status == configuration_t.OK}
    stale = [m for m in got if m.status == configuration_t.STALE_TARGET and m.target_seq < 190]
    assert len(answered) >= 150, f"{len(answered)} of 200 targets answered OK"  # latest-wins may skip a few
    assert not stale, f"{len(stale)} answers called the replayed log stale"


def test_play_takes_any_lcm_logger_log_with_a_channel_map_window_and_loops(settings, tmp_path):
    # A log as lcm-logger writes it: the targets on a channel of the robot's own
    # naming, with other traffic beside them.
    stream = generate.generate(settings, "planar", 100.0, 1.0, 0)
    log = lcm.EventLog(str(tmp_path / "robot.lcm"), "w", overwrite=True)
    t0 = 1_600_000_000_000_000
    for s in stream:
        m = target_pose_t()
        m.utime, m.seq = t0 + int(s["time_s"] * 1e6), s["seq"]
        m.position, m.orientation = s["position"], s["orientation"]
        log.write_event(m.utime, "ARM_GOAL", m.encode())
        log.write_event(m.utime, "JOINT_STATE", b"not ours")
    log.close()
    assert len(streams.read(str(tmp_path / "robot.lcm"), "ARM_GOAL")) == 100
    assert len(streams.window(streams.read(str(tmp_path / "robot.lcm"), "ARM_GOAL"), 0.25, 0.5)) == 26
    url = lcm_url(7704)
    d = start_daemon(url, tmp_path / "d.log", REPO / "config" / "default.yaml")
    try:
        p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "play", str(tmp_path / "robot.lcm"),
                            "--channel", "ARM_GOAL=PCC_TARGET", "--from", "0.25", "--to", "0.5", "--loop", "2",
                            "--speed", "2", "--lcm-url", url, "--record", str(tmp_path / "rec.lcm")],
                           capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=60)
    finally:
        stop_daemon(d)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "sent 52 targets" in p.stdout
    p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "report", str(tmp_path / "rec.lcm"),
                        "--max-pose-error", "1e-9"], capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    # The wrong type on the mapped channel: a clear error.
    p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "play", str(tmp_path / "robot.lcm"),
                        "--channel", "JOINT_STATE=PCC_TARGET", "--lcm-url", url, "--record", str(tmp_path / "x.lcm")],
                       capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=60)
    assert p.returncode == 1 and "fingerprint mismatch" in p.stderr, p.stderr
