"""Bad input gets a clear message and a non-zero exit, never a traceback."""
import subprocess
import sys

import lcm

from conftest import BUILD, REPO, lcm_url
from pcc_replay.lcmtypes import status_t


def run(*args, timeout=60):
    p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", *args], capture_output=True, text=True,
                       cwd=str(REPO / "tools"), timeout=timeout)
    assert "Traceback" not in p.stderr, p.stderr
    return p


def test_missing_files_and_config(tmp_path):
    p = run("report", str(tmp_path / "nope.lcm"))
    assert p.returncode == 1 and "no such recording" in p.stderr
    p = run("play", str(tmp_path / "nope.lcm"), "--record", str(tmp_path / "r.lcm"))
    assert p.returncode == 1 and "no such file" in p.stderr
    p = run("report", "x.lcm", "--config", str(tmp_path / "missing.yaml"))
    assert p.returncode == 1 and "no such configuration file" in p.stderr


def test_log_without_the_target_channel_and_fingerprint_mismatch(tmp_path):
    log = lcm.EventLog(str(tmp_path / "other.lcm"), "w", overwrite=True)
    log.write_event(1, "SOMETHING_ELSE", b"123")
    log.close()
    p = run("play", str(tmp_path / "other.lcm"), "--record", str(tmp_path / "r.lcm"))
    assert p.returncode == 1 and "no events on the target channel 'PCC_TARGET'" in p.stderr
    assert "SOMETHING_ELSE" in p.stderr
    s = status_t()
    s.last_error = ""
    log = lcm.EventLog(str(tmp_path / "wrong.lcm"), "w", overwrite=True)
    log.write_event(1, "PCC_TARGET", s.encode())
    log.close()
    p = run("play", str(tmp_path / "wrong.lcm"), "--record", str(tmp_path / "r.lcm"))
    assert p.returncode == 1 and "fingerprint mismatch" in p.stderr


def test_a_daemon_that_does_not_answer(tmp_path):
    (tmp_path / "s.jsonl").write_text('{"time_s": 0, "position": [0, 0, 0.3], "orientation": [1, 0, 0, 0]}\n')
    p = run("play", str(tmp_path / "s.jsonl"), "--record", str(tmp_path / "r.lcm"),
            "--lcm-url", lcm_url(7694))
    assert p.returncode == 1 and "did not answer" in p.stderr
    p = run("run", "--daemon", str(tmp_path / "no-such-daemon"), "--out", str(tmp_path / "o"), "--duration", "0.1")
    assert p.returncode == 1 and "pcc-ikd not found" in p.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text((REPO / "config" / "default.yaml").read_text().replace("rate_hz: 1000", "rate_hz: -1"))
    p = run("run", "--config", str(bad), "--daemon", str(BUILD / "pcc-ikd"), "--out", str(tmp_path / "o"),
            "--duration", "0.1", "--lcm-url", lcm_url(7695))
    # Refused before anything starts, with the daemon's own message (config.load asks pcc-ikd).
    assert p.returncode == 1 and "'daemon.rate_hz' = -1 Hz is outside [1, 10000]" in p.stderr, p.stderr
