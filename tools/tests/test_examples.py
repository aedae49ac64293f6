"""The client examples a user copies, run as a user would, and the CLI on the
streams that `pcc-replay generate` writes."""
import json
import signal
import subprocess
import sys
import time

from conftest import BUILD, REPO, lcm_url, wait_for_daemon
from pcc_replay import generate
from pcc_replay.kinematics import pose_error

URL = lcm_url(7699)  # a port of its own


def test_send_target_py_gets_an_ok_answer_from_the_daemon(tmp_path):
    log = open(tmp_path / "pcc-ikd.log", "w")
    daemon = subprocess.Popen([str(BUILD / "pcc-ikd"), "--config", str(REPO / "config" / "default.yaml"),
                               "--lcm-url", URL], stderr=log)
    try:
        wait_for_daemon(URL)
        p = subprocess.run([sys.executable, str(REPO / "examples" / "send_target.py"), "--lcm-url", URL],
                           capture_output=True, text=True, timeout=30)
    finally:
        daemon.send_signal(signal.SIGTERM)
        assert daemon.wait(timeout=5) == 0
    assert p.returncode == 0, p.stdout + p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].startswith("status OK, position error"), p.stdout
    assert float(lines[0].split("position error ")[1].split()[0]) <= 1e-9
    assert [l.split(":")[0] for l in lines[1:]] == ["segment 1", "segment 2", "segment 3"]


def test_send_target_py_pinned_to_the_daemon_ignores_a_fake_publisher(tmp_path):
    """A fake publisher on PCC_CONFIGURATION answers seq 1 with nonsense; a
    client pinned to the daemon's instance_id takes only the daemon's answer."""
    import threading

    import lcm

    from pcc_replay.lcmtypes import configuration_t, status_t
    url = lcm_url(7698)
    log = open(tmp_path / "pcc-ikd.log", "w")
    daemon = subprocess.Popen([str(BUILD / "pcc-ikd"), "--config", str(REPO / "config" / "default.yaml"),
                               "--lcm-url", url], stderr=log)
    lc = lcm.LCM(url)
    ids = []
    lc.subscribe("PCC_STATUS", lambda ch, data: ids.append(status_t.decode(data).instance_id))
    end = time.time() + 5
    while not ids and time.time() < end:
        lc.handle_timeout(50)
    stop = threading.Event()

    def fake():
        m = configuration_t()
        m.target_seq, m.status, m.instance_id = 1, configuration_t.OK, 12345
        m.theta, m.phi, m.length = [9.0] * 3, [0.0] * 3, [-1.0] * 3
        while not stop.is_set():
            lc.publish("PCC_CONFIGURATION", m.encode())
            time.sleep(0.001)

    faker = threading.Thread(target=fake)
    faker.start()
    time.sleep(0.3)  # the fake is on the bus before the client starts
    try:
        assert ids, "no heartbeat from the daemon"
        p = subprocess.run([sys.executable, str(REPO / "examples" / "send_target.py"), "--lcm-url", url,
                            "--instance", str(ids[0])], capture_output=True, text=True, timeout=30)
    finally:
        stop.set()
        faker.join()
        daemon.send_signal(signal.SIGTERM)
        assert daemon.wait(timeout=5) == 0
    assert p.returncode == 0, p.stdout + p.stderr
    assert f"from pcc-ikd instance {ids[0]}" in p.stdout
    assert "length -1" not in p.stdout
    assert "another publisher" in (tmp_path / "pcc-ikd.log").read_text()  # the daemon flagged it too


def test_solve_accepts_the_json_lines_that_generate_writes(settings, tmp_path):
    stream = tmp_path / "s.jsonl"
    generate.write(generate.generate(settings, "through-straight", 200.0, 0.5, 3), stream, settings)
    p = subprocess.run([str(BUILD / "pcc-ik"), "solve", "--config", str(REPO / "config" / "default.yaml"),
                        "--input", str(stream)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    sent = [json.loads(l) for l in stream.read_text().splitlines()]
    got = [json.loads(l) for l in p.stdout.splitlines()]
    assert len(got) == len(sent) == 100
    for s, g in zip(sent, got):
        assert g["status"] == "ok", g
        assert g["seq"] == s["seq"] and g["time_s"] == s["time_s"]
        segs = [(x["theta"], x["phi"], x["length"]) for x in g["segments"]]
        ep, eo = pose_error(segs, s["position"], s["orientation"])  # by this package's own FK
        assert ep <= 1e-9 and eo <= 1e-9
