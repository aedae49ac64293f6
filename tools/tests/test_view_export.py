"""Issue #20: `pcc-replay view LOG --save` read back with Rerun's own reader,
`pcc-replay export --mcap` read back with the mcap package's reader, and
`view --web` loaded by a real browser. The arm's tips are checked against
`pcc-ik fk` (the C++ library), not the tool's own kinematics."""
import json
import os
import shutil
import socket
import subprocess
import sys
import time

import lcm
import numpy as np
import pytest

from conftest import BUILD, REPO, lcm_url
from pcc_replay import config as config_mod
from pcc_replay.kinematics import forward_kinematics, quaternion_from_matrix
from pcc_replay.lcmtypes import actuator_command_t, configuration_t, status_t, target_pose_t

T0_US = 1_700_000_000_000_000


def cpp_tips(configs):
    """Every segment's tip for each configuration, from `pcc-ik fk` (C++)."""
    lines = "".join(json.dumps({"segments": [{"theta": c.theta[i], "phi": c.phi[i], "length": c.length[i]}
                                             for i in range(3)]}) + "\n" for c in configs)
    p = subprocess.run([str(BUILD / "pcc-ik"), "fk"], input=lines, capture_output=True, text=True, check=True)
    return [np.array(json.loads(line)["tips"]) for line in p.stdout.splitlines()]


def write_log(path, settings, n=400, seed=3):
    """A 1 kHz recording as pcc-ikd and its sender would make it: targets,
    configurations (random, within limits, moving smoothly), actuator
    commands and heartbeats; every field set, some to extremes."""
    rng = np.random.default_rng(seed)
    log = lcm.EventLog(str(path), "w", overwrite=True)
    base = rng.uniform([0.1, -3.0, 0.09], [1.2, 3.0, 0.15], size=(3, 3))
    configs = []
    for k in range(n):
        t = T0_US + 1000 * k
        q = base + 0.2 * np.sin(0.01 * k + np.arange(3))[:, None] * np.array([1.0, 0.5, 0.01])
        q[:, 0] = np.abs(q[:, 0])
        R, p, _ = forward_kinematics(q)
        m = target_pose_t()
        m.utime, m.seq, m.position, m.orientation = t, k, p.tolist(), quaternion_from_matrix(R).tolist()
        log.write_event(t, settings.channel_target, m.encode())
        c = configuration_t()
        c.utime, c.tick, c.target_seq, c.target_utime, c.target_receive_utime = t + 300, k + 1, k, t, t + 50
        c.solve_start_utime, c.status, c.solve_ns, c.instance_id = t + 100, configuration_t.OK, 9000 + k, 2**62 + 12345
        c.theta, c.phi, c.length = q[:, 0].tolist(), q[:, 1].tolist(), q[:, 2].tolist()
        c.position_error, c.orientation_error, c.certificate = 1e-17 * k, 3e-300, 3
        c.bending_rate_x, c.bending_rate_y, c.length_rate = [0.1 * k, -0.2, 5e-324], [1.0 / 3.0, 0.0, -0.0], [1e308, 2.0, 3.0]
        log.write_event(t + 300, settings.channel_configuration, c.encode())
        configs.append((t + 300, c))
        if settings.actuators:
            a = actuator_command_t()
            a.utime, a.tick, a.target_seq, a.status, a.instance_id = c.utime, c.tick, k, c.status, c.instance_id
            a.count = len(settings.actuators)
            a.length = rng.uniform(0.1, 0.3, a.count).tolist()
            a.displacement = rng.uniform(-0.05, 0.05, a.count).tolist()
            a.velocity = rng.uniform(-0.01, 0.01, a.count).tolist()
            log.write_event(t + 301, settings.channel_actuators, a.encode())
        if k % 100 == 0:
            s = status_t()
            s.utime, s.ticks, s.last_error, s.instance, s.actuator_names = t + 400, k, "é ünïcode", "vm:1:2", "t1.1,t1.2"
            s.rate_hz, s.fault = float("nan"), ""
            log.write_event(t + 400, settings.channel_status, s.encode())
    log.write_event(T0_US + 1000 * n, "SOMEONE_ELSES", b"\x00not a pcc type")
    log.close()
    return configs


@pytest.fixture
def tendon():
    return config_mod.load(str(REPO / "config" / "tendon.yaml"))


def run_tool(*args, timeout=180):
    p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", *args], capture_output=True, text=True,
                       cwd=str(REPO / "tools"), timeout=timeout)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


def test_export_mcap_is_lossless_and_draws_the_arm(tmp_path, tendon):
    from mcap.reader import make_reader
    log_path, out = tmp_path / "r.lcm", tmp_path / "r.mcap"
    configs = write_log(log_path, tendon)
    p = run_tool("export", "--config", str(REPO / "config" / "tendon.yaml"), str(log_path), "--mcap", str(out))
    assert "SOMEONE_ELSES: 1 messages that are not pcc types" in p.stderr
    # What the log holds, per channel, as LCM bytes.
    per_channel = {}
    for e in lcm.EventLog(str(log_path), "r"):
        per_channel.setdefault(e.channel, []).append(e.data)
    del per_channel["SOMEONE_ELSES"]
    from pcc_replay import export
    got, schemas, scenes = {}, {}, []
    with open(out, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            got.setdefault(channel.topic, []).append(message.data)
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            if channel.topic == export.SCENE_TOPIC:
                scenes.append((message.log_time, json.loads(message.data)))
    assert set(got) == set(per_channel) | {export.SCENE_TOPIC, export.TF_TOPIC}
    for ch, datas in per_channel.items():
        assert len(got[ch]) == len(datas), ch
        cls = export.type_of(datas[0])
        assert schemas[ch] == (f"pcc.{cls.__name__}", "jsonschema", "json")
        for lcm_bytes, js in zip(datas, got[ch]):
            # Lossless: the JSON decodes back to the very same LCM bytes (every
            # field, int64 ids above 2^53, subnormals, NaN, non-ASCII text).
            assert export.from_json(cls, json.loads(js)).encode() == lcm_bytes
    assert schemas[export.SCENE_TOPIC][0] == "foxglove.SceneUpdate"
    assert schemas[export.TF_TOPIC][0] == "foxglove.FrameTransform"
    # The scene at most 50 times a second; its backbone tips equal pcc-ik fk's.
    assert 15 <= len(scenes) <= 21, len(scenes)
    by_time = {t * 1000: c for t, c in configs}
    tips = cpp_tips([by_time[t] for t, _ in scenes])
    for (t, s), expect in zip(scenes, tips):
        entities = {e["id"]: e for e in s["entities"]}
        strips = entities["backbone"]["lines"]
        assert len(strips) == 3 and entities["backbone"]["frame_id"] == export.BASE_FRAME
        for i in range(3):
            last = strips[i]["points"][-1]
            assert np.allclose([last["x"], last["y"], last["z"]], expect[i], atol=1e-9, rtol=0), (t, i)
        arrow = entities["target"]["arrows"][0]["pose"]["position"]
        assert np.allclose([arrow["x"], arrow["y"], arrow["z"]], expect[2], atol=1e-9, rtol=0)  # the target is the tip


def test_view_log_save_has_the_arm_the_target_and_the_tendons(tmp_path, tendon):
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader
    log_path, rrd = tmp_path / "r.lcm", tmp_path / "r.rrd"
    configs = write_log(log_path, tendon)
    run_tool("view", "--config", str(REPO / "config" / "tendon.yaml"), str(log_path), "--save", str(rrd))
    rows = {}
    for ch in RrdReader(str(rrd)).stream():
        b = ch.to_record_batch()
        if "lcm_time" not in b.schema.names:
            continue
        times = b.column("lcm_time").cast("int64").to_pylist()
        for name in b.schema.names:
            if ":" in name:
                for t, v in zip(times, b.column(name).to_pylist()):
                    rows.setdefault((ch.entity_path.lstrip("/"), name), []).append((t, v))
    entities = {e for e, _ in rows}
    for e in ("robot/backbone", "robot/tips", "robot/trail", "robot/actuators", "target", "target/axes", "status",
              "series/position_error_m", "series/solve_us", "series/actuator_length/t3.3"):
        assert e in entities, (e, sorted(entities))
    strips = rows[("robot/backbone", "LineStrips3D:strips")]
    assert 10 <= len(strips) <= 14  # 0.4 s of the log at 30 scenes a second
    by_time = {t * 1000: c for t, c in configs}  # [us] -> [ns]
    tips = cpp_tips([by_time[t] for t, _ in strips])
    for (t, s), expect in zip(strips, tips):
        assert len(s) == 3
        for i in range(3):  # 32-bit floats in Rerun
            assert np.allclose(s[i][-1], expect[i], atol=1e-6, rtol=0), (t, i, s[i][-1], expect[i])
    # The tendons: one line per actuator, from the base, ending at its anchor segment's tip radius away.
    lines = rows[("robot/actuators", "LineStrips3D:strips")]
    assert len(lines[0][1]) == len(tendon.actuators) == 9
    t, ls = lines[0]
    tip3 = cpp_tips([by_time[t]])[0][2]
    assert 0.007 <= np.linalg.norm(np.array(ls[8][-1]) - tip3) <= 0.009  # t3.3: radius 0.008 in segment 3
    assert len(rows[("series/solve_us", "Scalars:scalars")]) == len(configs)  # every message to the time series


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_view_web_loads_in_chromium_without_console_errors(tmp_path, tendon):
    pytest.importorskip("rerun")
    chromium = shutil.which("chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if chromium is None or sync_playwright is None:
        pytest.skip("this machine cannot run it: needs Debian's chromium and the playwright package "
                    "(scripts/setup.sh installs both)")
    log_path = tmp_path / "r.lcm"
    write_log(log_path, tendon, n=100)
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "pcc_replay.cli", "view", "--config",
                             str(REPO / "config" / "tendon.yaml"), str(log_path), "--web", "--web-port", str(port),
                             "--grpc-port", str(_free_port())],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=str(REPO / "tools"))
    try:
        address = None
        end = time.monotonic() + 60
        while address is None and time.monotonic() < end:
            line = proc.stdout.readline()
            if "web viewer at" in line:
                address = line.split("web viewer at", 1)[1].strip()
        assert address, "view --web did not say where it serves"
        errors, external = [], []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--use-gl=swiftshader",
                                                                          "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            # The viewer also asks the internet (web fonts, Rerun's examples list):
            # refused here, so that the test does not depend on a network.
            local = ("http://localhost", "http://127.0.0.1")
            page.route("**/*", lambda r: r.continue_() if r.request.url.startswith(local)
                       else (external.append(r.request.url), r.abort()))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(address, wait_until="load", timeout=60000)
            page.wait_for_selector("canvas", timeout=60000)
            page.wait_for_timeout(5000)
            page.screenshot(path=str(tmp_path / "view.png"))
            browser.close()
        # What the refused requests make the page say, and nothing else.
        refused = [e for e in errors if e.startswith("Failed to load resource: net::ERR_FAILED")
                   or e.startswith("TypeError: Failed to fetch")]
        print(f"view --web: {len(external)} external requests refused ({', '.join(sorted(set(external)))}), "
              f"{len(refused)} console errors from them")
        assert len(refused) <= 2 * len(external)
        assert [e for e in errors if e not in refused] == [], errors
        shot = os.environ.get("PCC_VIEW_SCREENSHOT")
        if shot:
            shutil.copy(tmp_path / "view.png", shot)
    finally:
        proc.terminate()
        proc.wait(10)


@pytest.mark.parametrize("name", ["tendon.yaml", "chamber.yaml"])
def test_the_drawn_actuators_are_the_daemons(name):
    """The view's tendons and chambers (config.load's reading of `actuators:`
    and scene.offset_lines) are the actuators pcc-ikd commands: each drawn
    line, finely sampled, is as long as `pcc-ik actuate` says, on bent
    configurations."""
    from pcc_replay import scene
    settings = config_mod.load(str(REPO / "config" / name))
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = np.column_stack([rng.uniform(0.0, 1.5, 3), rng.uniform(-3, 3, 3), [0.12, 0.11, 0.09]])
        line = json.dumps({"segments": [{"theta": t, "phi": p, "length": L} for t, p, L in q]}) + "\n"
        p = subprocess.run([str(BUILD / "pcc-ik"), "actuate", "--config", str(REPO / "config" / name)],
                           input=line, capture_output=True, text=True, check=True)
        out = json.loads(p.stdout)
        lengths = out["lengths"]
        n = 2000
        drawn = scene.offset_lines([tuple(r) for r in q], settings.actuators, samples=n)
        assert len(drawn) == len(lengths) == 9
        for a, ln, expect in zip(settings.actuators, drawn, lengths):
            # n points per segment crossed; between segments the line steps to
            # the next segment's radius (not part of the length).
            parts = ln.reshape(-1, n, 3)
            assert len(parts) == a["last"] - a["first"] + 1
            length = float(sum(np.sum(np.linalg.norm(np.diff(part, axis=0), axis=1)) for part in parts))
            assert abs(length - expect) <= 1e-6, (name, a["name"], length, expect)


def test_view_live_from_the_bus(tmp_path, tendon):
    """Live: `view --lcm-url URL --save OUT --duration S` records what is
    published on the bus while it runs (here a stand-in for pcc-ikd)."""
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader
    url = lcm_url(7745)
    rrd = tmp_path / "live.rrd"
    proc = subprocess.Popen([sys.executable, "-m", "pcc_replay.cli", "view", "--config",
                             str(REPO / "config" / "tendon.yaml"), "--lcm-url", url, "--save", str(rrd),
                             "--duration", "8"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=str(REPO / "tools"))
    lc = lcm.LCM(url)
    # The view says "live from" once Rerun is imported, just before it
    # subscribes (a busy machine takes seconds to import it): publish after
    # that, well inside its 8 s.
    head = []
    while not any("live from" in line for line in head):
        line = proc.stdout.readline()
        assert line, "".join(head)  # the view ended before it went live
        head.append(line)
    time.sleep(0.2)
    c = configuration_t()
    c.theta, c.phi, c.length, c.target_seq = [0.5, 0.4, 0.2], [0.3, 2.0, -1.0], [0.12, 0.12, 0.09], 1
    for k in range(500):  # 0.5 s at 1 kHz
        c.tick, c.utime = k, int(time.time() * 1e6)
        lc.publish(tendon.channel_configuration, c.encode())
        time.sleep(0.001)
    out, _ = proc.communicate(timeout=60)
    out = "".join(head) + out
    assert proc.returncode == 0, out
    assert "live from " + url in out
    configs = int(out.split("pcc-replay view: ")[-1].split(" configurations")[0])
    assert configs >= 450, out  # every message, from the bus
    strips = [ch for ch in RrdReader(str(rrd)).stream() if ch.entity_path.lstrip("/") == "robot/backbone"]
    assert strips, "no robot/backbone in the live recording"
    last = strips[-1].to_record_batch().column("LineStrips3D:strips").to_pylist()[-1]
    assert np.allclose(last[2][-1], cpp_tips([c])[0][2], atol=1e-6, rtol=0)
