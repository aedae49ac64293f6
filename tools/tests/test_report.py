"""Report statistics on a synthetic recording whose answers are known."""
import lcm
import numpy as np
import pytest

from pcc_replay import ReplayError, report
from pcc_replay.kinematics import forward_kinematics, quaternion_from_matrix
from pcc_replay.lcmtypes import configuration_t, status_t, target_pose_t

SEGS = [(0.5, 0.3, 0.12), (0.4, 2.0, 0.12), (0.2, -1.0, 0.09)]


def write_recording(path, settings, n=10, answered=9, bad_answer=None):
    R, p, _ = forward_kinematics(SEGS)
    q = quaternion_from_matrix(R)
    log = lcm.EventLog(str(path), "w", overwrite=True)
    t0 = 1_700_000_000_000_000
    for k in range(n):
        sent = t0 + 1000 * k
        m = target_pose_t()
        m.utime, m.seq, m.position, m.orientation = sent, k, p.tolist(), q.tolist()
        log.write_event(sent, settings.channel_target, m.encode())
        if k < answered:
            c = configuration_t()
            c.utime, c.tick, c.target_seq, c.target_utime = sent + 130, k + 1, k, sent
            c.target_receive_utime, c.solve_start_utime, c.solve_ns = sent + 50, sent + 100, 20000
            c.status = configuration_t.OK
            segs = SEGS if k != bad_answer else [(0.5, 0.3, 0.12), (0.4, 2.0, 0.125), (0.2, -1.0, 0.09)]
            c.theta, c.phi, c.length = [s[0] for s in segs], [s[1] for s in segs], [s[2] for s in segs]
            log.write_event(sent + 300, settings.channel_configuration, c.encode())
    s = status_t()
    s.utime, s.missed_ticks, s.decode_failures, s.last_error = t0 + 20000, 3, 2, ""
    log.write_event(t0 + 20000, settings.channel_status, s.encode())
    log.close()


def test_known_answers(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    assert r["targets_sent"] == 10 and r["targets_answered"] == 9 and r["targets_unanswered"] == 1
    lat = r["latency_us"]
    assert lat["end_to_end"]["p50"] == 300 and lat["end_to_end"]["max"] == 300 and lat["end_to_end"]["n"] == 9
    assert lat["transport"]["p99"] == 50
    assert lat["wait_for_tick"]["p50"] == 50
    assert lat["solve"]["p50"] == pytest.approx(20.0)
    assert lat["publish"]["p50"] == pytest.approx(10.0)
    assert lat["return_transport"]["max"] == 170
    assert r["tick_period_us"]["p50"] == 1000 and r["tick_jitter_us"]["max"] == 0
    assert r["pose_error"]["position_m"]["max"] < 1e-15
    assert r["continuity"]["largest_step"] == 0.0
    assert r["status_counts"] == {"OK": 9}
    assert r["missed_ticks"] == 3 and r["decode_failures"] == 2
    assert report.check_thresholds(r, max_p99_latency_us=400, max_pose_error=1e-9) == []
    assert len(report.check_thresholds(r, max_p99_latency_us=250)) == 1
    text = report.format_table(r)
    assert "never answered 1" in text and "end to end" in text


def test_a_wrong_answer_and_a_jump_are_reported(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings, bad_answer=4)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    assert r["pose_error"]["position_m"]["max"] > 1e-4
    assert r["continuity"]["largest_step"] == pytest.approx(0.005 / 0.12)
    assert len(report.check_thresholds(r, max_pose_error=1e-9)) == 1


def test_plots_and_json(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    files = report.plot(r, str(tmp_path / "plots"))
    assert len(files) == 3 and all((tmp_path / "plots" / f.split("/")[-1]).stat().st_size > 1000 for f in files)
    report.write_json(r, str(tmp_path / "r.json"))
    assert "_series" not in (tmp_path / "r.json").read_text()


def test_recording_without_targets(settings, tmp_path):
    log = lcm.EventLog(str(tmp_path / "e.lcm"), "w", overwrite=True)
    log.write_event(1, "OTHER", b"x")
    log.close()
    with pytest.raises(ReplayError, match="no sent targets"):
        report.load_recording(str(tmp_path / "e.lcm"), settings)
