"""The machine's floor measured beside the daemon, and the tick phase modes,
in one `run`."""
import json
import subprocess
import sys

import pytest

from conftest import BUILD, REPO, lcm_url, no_motion_config
from pcc_replay import floor


def test_the_timer_floor_tool_measures_wake_up_lateness(monkeypatch):
    monkeypatch.setattr(floor.shutil, "which", lambda name: None)  # as on a machine without rt-tests
    f = floor.Floor(1000.0, 0.3, 0, -1, str(BUILD / "pcc-ikd"))
    assert f.tool == "pcc-timer-floor"
    r = f.result()
    lat = r["lateness_us"]
    assert lat["n"] == 300 and 0 <= lat["p50"] <= lat["p99"] <= lat["max"]


@pytest.mark.slow
def test_run_with_the_floor_and_both_tick_phases(tmp_path):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "run", "--config", str(no_motion_config(tmp_path)),
                        "--shape", "circle", "--rate", "1000",
                        # 3 s: the phase moves 0.5 us a tick (0.05 % of a period), so reaching the
                        # margin from the far side takes up to 1 s of the run.
                        "--duration", "3", "--baseline", "--tick-phase", "both", "--daemon", str(BUILD / "pcc-ikd"),
                        "--lcm-url", lcm_url(7706), "--out", str(out)],
                       capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "== tick phase, side by side [us]" in p.stdout
    waits, floors, late = {}, {}, {}
    for mode in ("free", "follow_targets"):
        r = json.loads((out / mode / "report.json").read_text())
        assert r["floor"]["floor"]["lateness_us"]["n"] > 0
        assert "jitter_over_floor_p99" in r["floor"]
        assert (out / mode / "floor.json").is_file()
        assert r["pose_error"]["position_m"]["max"] <= 1e-9
        waits[mode] = r["latency_us"]["wait_for_tick"]["p50"]
        floors[mode] = r["floor"]["floor"]["lateness_us"]["p99"]
        late[mode] = r["tick_lateness_us"]["p99"]  # the daemon's own wake-up lateness in this run
        assert "tick phase " + mode in (out / mode / "pcc-ikd.log").read_text()
    # Ticks that follow the targets wait about the margin (100 us), not half a
    # period. (Free ticks wait for whatever phase the two 1 kHz clocks happen
    # to have in this one-second run, anywhere in [0, 1000) us: comparing
    # against it failed whenever they happened to be nearly aligned.)
    # Judged against this machine in the same run: a tick falls the margin
    # after a target plus how late the tick wakes up, which a busy machine
    # makes longer (675 and 705 us of wait beside another build). The timer
    # floor (its p99) is one measure of that; the daemon's own tick lateness
    # (its heartbeats' window p99, median) is the other, and the one that grew there (650 us, while the
    # floor tool's p99 stayed at 84 us).
    gate = 400 + max(floors["follow_targets"], late["follow_targets"])
    print(f"follow_targets wait p50 {waits['follow_targets']} us, floor lateness p99 {floors['follow_targets']} us, "
          f"daemon tick lateness p99 {late['follow_targets']} us, gate {gate} us")
    assert waits["follow_targets"] < gate, (waits, floors, late)
