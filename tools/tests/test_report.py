"""Report statistics on a synthetic recording whose answers are known."""
import lcm
import numpy as np
import pytest

from pcc_replay import ReplayError, report
from pcc_replay.kinematics import forward_kinematics, quaternion_from_matrix
from pcc_replay.lcmtypes import configuration_t, status_t, target_pose_t

SEGS = [(0.5, 0.3, 0.12), (0.4, 2.0, 0.12), (0.2, -1.0, 0.09)]


def write_recording(path, settings, n=10, answered=9, bad_answer=None, status=configuration_t.OK, scale=1,
                    extra_latency_us=0, status_at=None, jitter_seed=None, status_value=None, not_minimal_at=None,
                    length_rates=None, searching_at=None):
    R, p, _ = forward_kinematics(SEGS)
    q = quaternion_from_matrix(R)
    log = lcm.EventLog(str(path), "w", overwrite=True)
    t0 = 1_700_000_000_000_000
    for k in range(n):
        sent = t0 + 1000 * k * scale
        m = target_pose_t()
        m.utime, m.seq, m.position, m.orientation = sent, k, p.tolist(), q.tolist()
        log.write_event(sent, settings.channel_target, m.encode())
        if k < answered and k == searching_at:  # a search off the tick first: the tick holds, SEARCHING
            h = configuration_t()
            h.utime, h.tick, h.target_seq, h.target_utime = sent + 100, k + 1, k, sent
            h.target_receive_utime, h.solve_start_utime, h.solve_ns = sent + 50, sent + 60, 5000
            h.status = configuration_t.SEARCHING
            h.theta, h.phi, h.length = [0.0] * 3, [0.0] * 3, [0.12, 0.12, 0.09]
            log.write_event(sent + 150 * scale, settings.channel_configuration, h.encode())
        if k < answered:
            c = configuration_t()
            c.utime, c.tick, c.target_seq, c.target_utime = sent + 130, k + 1, k, sent
            c.target_receive_utime, c.solve_start_utime, c.solve_ns = sent + 50, sent + 100, 20000
            c.status = status if k != status_at else (configuration_t.NO_SOLUTION_IN_LIMITS if status_value is None else status_value)
            c.certificate = configuration_t.CERTIFIED_KKT | (0 if k == not_minimal_at else configuration_t.CERTIFIED_MINIMAL)
            segs = SEGS if k != bad_answer and k != not_minimal_at else [(0.5, 0.3, 0.12), (0.4, 2.0, 0.125), (0.2, -1.0, 0.09)]
            c.theta, c.phi, c.length = [s[0] for s in segs], [s[1] for s in segs], [s[2] for s in segs]
            if length_rates is not None:
                c.length_rate = [length_rates[k], 0.0, 0.0]
            noise = 0 if jitter_seed is None else int(np.random.default_rng(jitter_seed * 100003 + k).integers(0, 40))
            log.write_event(sent + 300 * scale + extra_latency_us + noise, settings.channel_configuration, c.encode())
    for at, missed in ((t0 + 1, 1), (t0 + 20000, 3)):  # the heartbeat's lifetime counter: 1 at the start
        s = status_t()
        s.utime, s.missed_ticks, s.decode_failures, s.last_error = at, missed, 2, ""
        log.write_event(at, settings.channel_status, s.encode())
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
    assert r["missed_ticks"] == 2 and r["missed_ticks_lifetime"] == 3 and r["decode_failures"] == 2
    assert report.check_thresholds(r, max_p99_latency_us=400, max_pose_error=1e-9) == []
    assert len(report.check_thresholds(r, max_p99_latency_us=250)) == 1
    assert r["certificates"] == {"solves": 9, "kkt": 9, "minimal": 9, "global_stage": 0}
    text = report.format_table(r)
    assert "never answered 1" in text and "end to end" in text
    assert "successful solves 9: KKT-certified 9, certified minimal 9" in text


def test_answers_not_certified_minimal_are_counted(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings, not_minimal_at=3)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    assert r["certificates"] == {"solves": 9, "kkt": 9, "minimal": 8, "global_stage": 0}


def test_a_wrong_answer_and_a_jump_are_reported(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings, bad_answer=4)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    assert r["pose_error"]["position_m"]["max"] > 1e-4
    assert r["continuity"]["largest_step"] == pytest.approx(0.005 / 0.12)
    assert len(report.check_thresholds(r, max_pose_error=1e-9)) == 1


def test_the_largest_acceleration_is_reported_and_gated(settings, tmp_path):
    """Issue #19: the per-tick change of the published rates against the
    acceleration caps; --check-caps fails on a change beyond them."""
    rates = [0.0, 0.01, 0.02, 0.03, 0.03, 0.03, 0.02, 0.01, 0.0, 0.0]  # [m/s]: 10 m/s^2 at 1 kHz
    write_recording(tmp_path / "r.lcm", settings, length_rates=rates)
    rec = report.load_recording(str(tmp_path / "r.lcm"), settings)
    from pcc_replay.config import MotionCaps
    caps = MotionCaps(1e-3, length_accel=10.0)
    r = report.analyse(*rec, settings.segments, caps=caps)
    assert r["continuity"]["largest_acceleration"]["length_m_s2"] == pytest.approx(10.0)
    assert report.cap_violations(r) == []
    assert "length 10 m/s^2 (cap 10)" in report.format_table(r)
    r = report.analyse(*rec, settings.segments, caps=MotionCaps(1e-3, length_accel=9.0))
    v = report.cap_violations(r)
    assert len(v) == 1 and "acceleration cap 9 m/s^2" in v[0], v


def test_plots_and_json(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    files = report.plot(r, str(tmp_path / "plots"))
    assert len(files) == 5 and any(f.endswith("arm_snapshots.png") for f in files) and all((tmp_path / "plots" / f.split("/")[-1]).stat().st_size > 1000 for f in files)
    report.write_json(r, str(tmp_path / "r.json"))
    assert "_series" not in (tmp_path / "r.json").read_text()


def test_only_ok_answers_count_as_answered_and_gates_fail_without_one(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings, status=configuration_t.STALE_TARGET)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    assert r["targets_answered"] == 0
    assert r["targets_not_ok"] == {"STALE_TARGET": 9} and r["targets_unanswered"] == 1
    assert r["latency_us"]["end_to_end"] is None
    assert report.check_thresholds(r) == []  # no gate given: a report, not a verdict
    assert report.check_thresholds(r, max_pose_error=1e-9) == ["no target was answered OK (of 10 sent)"]
    assert "answered OK 0, answered otherwise (STALE_TARGET 9)" in report.format_table(r)


def test_columns_stay_aligned_for_any_value(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings, scale=10**9)  # latencies of ~3e11 us
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    rows = [l for l in report.format_table(r).splitlines() if l.startswith(("latency", "end to end", "  ", "tick"))
            and not l.startswith("  (")]
    assert len({len(l) for l in rows}) == 1, rows  # every row as wide as the header
    for l in rows[1:]:
        assert all(len(tok) <= 10 for tok in l[24:].split()), l


def test_histogram_and_p9999_rest_on_enough_samples(settings, tmp_path):
    lat = np.random.default_rng(3).lognormal(6.0, 0.5, 20000)
    s = report.stats(lat)
    assert "p99.99" in s and s["n"] == 20000
    assert "p99.99" not in report.stats(lat[:500])
    h = report.log_histogram(lat)
    assert sum(c for _, c in h) == 20000
    bounds = [b for b, _ in h]
    assert all(b2 / b1 == pytest.approx(10 ** 0.25) for b1, b2 in zip(bounds, bounds[1:]) if b2 / b1 < 1.8)


def test_a_log_without_targets_is_not_a_pcc_replay_recording(settings, tmp_path):
    log = lcm.EventLog(str(tmp_path / "other.lcm"), "w", overwrite=True)
    log.write_event(1, "SOMETHING_ELSE", b"x")
    log.close()
    with pytest.raises(ReplayError, match="no sent targets") as e:
        report.load_recording(str(tmp_path / "other.lcm"), settings)
    assert "not a pcc-replay recording" in str(e.value)


def test_the_largest_step_per_tick_is_held_against_the_caps(settings, tmp_path):
    write_recording(tmp_path / "r.lcm", settings, bad_answer=4)  # L2 jumps by 5 mm for one tick
    rec = report.load_recording(str(tmp_path / "r.lcm"), settings)
    from pcc_replay.config import MotionCaps
    r = report.analyse(*rec, settings.segments, MotionCaps(1e-3, 10.0, 0.5))  # 10 mrad, 0.5 mm a tick
    assert r["continuity"]["largest_length_step_per_tick_m"] == pytest.approx(0.005)
    assert report.check_thresholds(r, check_caps=True) == [
        "a tick changed a length by 0.005 m, above the cap 0.0005 m a tick"]
    assert "length 0.005 m (cap 0.0005)" in report.format_table(r)
    ok = report.analyse(*rec, settings.segments, MotionCaps(1e-3, 10.0, 10.0))
    assert report.check_thresholds(ok, check_caps=True) == []


def test_replayed_stamps_are_detected_and_not_taken_for_latency(settings, tmp_path):
    """A log played with lcm-logplayer carries its senders' old stamps: the
    transport latency is not reported (it would be years), the receive-side
    latency is."""
    write_recording(tmp_path / "r.lcm", settings)
    # The same recording, its targets' stamps a year old (as a replayed log's).
    old = lcm.EventLog(str(tmp_path / "r.lcm"), "r")
    new = lcm.EventLog(str(tmp_path / "replayed.lcm"), "w", overwrite=True)
    year_us = 365 * 86400 * 1_000_000
    for e in old:
        data = e.data
        if e.channel == settings.channel_target:
            m = target_pose_t.decode(data)
            m.utime -= year_us
            data = m.encode()
        elif e.channel == settings.channel_configuration:
            c = configuration_t.decode(data)
            c.target_utime -= year_us
            data = c.encode()
        new.write_event(e.timestamp, e.channel, data)
    new.close()
    r = report.analyse(*report.load_recording(str(tmp_path / "replayed.lcm"), settings), settings.segments)
    assert r["replayed_stamps"] is True
    assert r["latency_us"]["transport"] is None
    assert r["latency_us"]["end_to_end"]["p50"] == 300
    assert "played again" in report.format_table(r)
    r = report.analyse(*report.load_recording(str(tmp_path / "r.lcm"), settings), settings.segments)
    assert r["replayed_stamps"] is False and r["latency_us"]["transport"]["p50"] == 50
