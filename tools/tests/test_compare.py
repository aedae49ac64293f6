"""`compare`: planted differences are caught, and two runs of the same build on
the same stream pass."""
import json
import subprocess
import sys

import pytest

from conftest import BUILD, REPO, lcm_url, no_motion_config
from test_report import write_recording

from pcc_replay import compare, report


# [s] Two runs whose target timing differs by more than this (10 periods of
# the 200 Hz streams here) had a stall: a comparison with motion caps widens
# its tolerance by it.
MAX_TIMING_DIFFERENCE_S = 0.05


def run_compare(*args):
    return subprocess.run([sys.executable, "-m", "pcc_replay.cli", "compare", *map(str, args)],
                          capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=120)


def test_a_planted_configuration_difference_is_caught(settings, tmp_path):
    write_recording(tmp_path / "base.lcm", settings)
    write_recording(tmp_path / "cand.lcm", settings, bad_answer=4)  # L2 of seq 4 off by 5 mm
    p = run_compare(tmp_path / "base.lcm", tmp_path / "cand.lcm", "--json", tmp_path / "c.json")
    assert p.returncode == 1, p.stdout + p.stderr
    assert "length differs by 0.005 m at seq 4" in p.stderr
    r = json.loads((tmp_path / "c.json").read_text())
    assert r["largest_length_difference_m"]["seq"] == 4
    assert run_compare(tmp_path / "base.lcm", tmp_path / "base.lcm").returncode == 0


def test_a_planted_status_change_is_caught(settings, tmp_path):
    write_recording(tmp_path / "base.lcm", settings)
    write_recording(tmp_path / "cand.lcm", settings, status_at=6)
    p = run_compare(tmp_path / "base.lcm", tmp_path / "cand.lcm")
    assert p.returncode == 1 and "6: OK -> NO_SOLUTION_IN_LIMITS" in p.stderr, p.stderr


def test_a_deadline_change_is_counted_apart_and_gated(settings, tmp_path):
    from pcc_replay.lcmtypes import configuration_t
    write_recording(tmp_path / "base.lcm", settings)
    write_recording(tmp_path / "cand.lcm", settings, status_at=6, status_value=configuration_t.BUDGET_EXCEEDED)
    p = run_compare(tmp_path / "base.lcm", tmp_path / "cand.lcm")
    assert p.returncode == 1 and "1 deadline changes (> 0): 6: OK -> BUDGET_EXCEEDED" in p.stderr, p.stderr
    assert "status changes: 0" in p.stdout
    assert run_compare(tmp_path / "base.lcm", tmp_path / "cand.lcm", "--max-deadline-changes", 1).returncode == 0


def test_an_answer_cut_by_the_budget_is_a_deadline_change_not_a_difference(settings, tmp_path):
    # seq 5 is not certified minimal in the candidate and differs by 5 mm:
    # a search cut by its budget, gated as timing, not as a changed answer.
    write_recording(tmp_path / "base.lcm", settings)
    write_recording(tmp_path / "cand.lcm", settings, not_minimal_at=5)
    p = run_compare(tmp_path / "base.lcm", tmp_path / "cand.lcm", "--json", tmp_path / "c.json")
    assert p.returncode == 1 and "1 deadline changes (> 0): 5: OK -> OK (not minimal)" in p.stderr, p.stderr
    assert "length differs" not in p.stderr
    assert run_compare(tmp_path / "base.lcm", tmp_path / "cand.lcm", "--max-deadline-changes", 1).returncode == 0


def test_an_answer_after_a_search_off_the_tick_is_judged_by_what_it_decided(settings, tmp_path):
    # daemon.search_beyond_budget: in one run the budget cut seq 6's solve, and
    # the ticks held with SEARCHING until its answer (the same refusal);
    # SEARCHING is not what the daemon decided, so there is nothing to report.
    write_recording(tmp_path / "base.lcm", settings, status_at=6)
    write_recording(tmp_path / "cand.lcm", settings, status_at=6, searching_at=6)
    p = run_compare(tmp_path / "base.lcm", tmp_path / "cand.lcm")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "status changes: 0" in p.stdout
    r = report.analyse(*report.load_recording(str(tmp_path / "cand.lcm"), settings), settings.segments)
    assert r["targets_not_ok"] == {"NO_SOLUTION_IN_LIMITS": 1}  # what seq 6 got: its refusal
    assert r["status_counts"] == {"OK": 8, "NO_SOLUTION_IN_LIMITS": 1, "SEARCHING": 1}  # every message


def test_a_latency_regression_beyond_noise_is_caught_and_noise_is_not(settings, tmp_path):
    write_recording(tmp_path / "base.lcm", settings, n=300, answered=300, jitter_seed=1)
    write_recording(tmp_path / "noise.lcm", settings, n=300, answered=300, jitter_seed=2)  # same, other noise
    write_recording(tmp_path / "slow.lcm", settings, n=300, answered=300, jitter_seed=3, extra_latency_us=200)
    gate = ["--max-p50-increase-us", 50, "--max-p99-increase-us", 50]
    p = run_compare(tmp_path / "base.lcm", tmp_path / "noise.lcm", *gate)
    assert p.returncode == 0, p.stdout + p.stderr
    p = run_compare(tmp_path / "base.lcm", tmp_path / "slow.lcm", *gate, "--plot", tmp_path / "plots")
    assert p.returncode == 1 and "end_to_end p50 rose by" in p.stderr, p.stdout + p.stderr
    assert (tmp_path / "plots" / "compare_latency_cdf.png").stat().st_size > 1000
    r = compare.compare(report.load_recording(str(tmp_path / "base.lcm"), settings),
                        report.load_recording(str(tmp_path / "slow.lcm"), settings), settings.segments)
    lo, hi = r["latency_us"]["end_to_end"]["p50"]["ci95"]
    assert lo <= 200 + 40 and hi >= 200 - 40  # the interval holds the planted 200 us


def compare_without_timing_events(pair, config, tmp_path, attempts=3, extra=()):
    """Two runs of one build compared, the pair made again (up to `attempts`
    times) while a timing event spoils it: a target lost in one run only, or a
    deadline change. The first clean pair must pass every gate; returns the
    comparison's process and the baseline recording."""
    for attempt in range(attempts):
        a, b = pair(attempt)
        js = tmp_path / f"compare{attempt}.json"
        p = run_compare(a, b, "--config", config, "--max-p99-increase-us", 20000, "--json", js, *extra)
        r = json.loads(js.read_text())
        timing = r["deadline_changes"] + [c for c in r["status_changes"] if "none" in (c["base"], c["candidate"])]
        if not timing:
            assert p.returncode == 0, p.stdout + p.stderr
            return p, a
    raise AssertionError(f"a timing event (lost target or deadline change) in every attempt: {timing}")


@pytest.mark.slow
def test_two_runs_of_the_same_build_pass(tmp_path):
    # 50 targets a second: every target gets its own ticks, so both runs answer
    # each from the same previous answer, and the answers must agree exactly.
    # Without daemon.motion: a slew's intermediate steps depend on timing.
    # Tracking is path-dependent: a timing event in one run changes every later
    # answer of that run. This VM drops a datagram now and then (a target
    # answered in one run only, "none"), and stalls whole processes for tens of
    # ms, so that a solve caught in a stall runs out of its budget in one run
    # only (a deadline change, BUDGET_EXCEEDED). Such a pair is run again, up to
    # three times; the first pair without either must pass every gate.
    # A budget cut changes an answer too, without a status: under a budget the
    # solver is an anytime search and returns its best exact answer so far. At
    # 200 Hz with 0.9 of the period a solve may take 4.5 ms, ten times this
    # stream's longest, so only a stall of that length can cut one.
    config = no_motion_config(tmp_path)
    text = config.read_text()
    assert "rate_hz: 1000" in text and "solve_budget_fraction: 0.5" in text
    config.write_text(text.replace("rate_hz: 1000", "rate_hz: 200")
                      .replace("solve_budget_fraction: 0.5", "solve_budget_fraction: 0.9"))
    def pair(attempt):
        outs = []
        for k in range(2):
            out = tmp_path / f"attempt{attempt}" / f"run{k}"
            p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "run", "--config", str(config),
                                "--shape", "figure8", "--rate", "50",
                                "--duration", "2", "--lcm-url", lcm_url(7701 + k),
                                "--daemon", str(BUILD / "pcc-ikd"), "--out", str(out)],
                               capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=120)
            assert p.returncode == 0, p.stdout + p.stderr
            outs.append(out / "recording.lcm")
        return outs
    p, _ = compare_without_timing_events(pair, config, tmp_path)
    assert "matched by seq 100" in p.stdout


@pytest.mark.slow
def test_with_the_shipped_motion_caps_two_runs_pass_and_a_planted_change_fails(tmp_path):
    """Issue #20: on config/tendon.yaml (rate and acceleration caps) the slewed
    path depends on when each target lands within a tick, so compare judges
    what the daemon decided: each target's settled answer and status, within
    the caps' timing tolerance (--timing-ticks), and targets replaced while
    MOVING on one side apart. Two runs of one build pass; a candidate whose
    segment 1 may bend only 0.3 rad fails (its answers move by far more than
    the tolerance, or are refused)."""
    text = (REPO / "config" / "tendon.yaml").read_text()
    base_cfg = tmp_path / "tendon.yaml"
    base_cfg.write_text(text.replace("solve_budget_fraction: 0.5", "solve_budget_fraction: 0.9"))
    planted = tmp_path / "planted.yaml"
    planted.write_text(base_cfg.read_text().replace("theta_max: 3.14159}", "theta_max: 0.3}", 1))

    def run(config, out, port):
        p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "run", "--config", str(config),
                            "--shape", "circle", "--rate", "200", "--duration", "2",
                            "--lcm-url", lcm_url(port),
                            "--daemon", str(BUILD / "pcc-ikd"), "--out", str(out)],
                           capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=120)
        assert p.returncode in (0, 1), p.stdout + p.stderr  # 1: the planted robot refuses targets
        return out / "recording.lcm"
    # Six ticks, not the default three: the last target's settled answer is
    # the least change from where the slew was when it was solved, and that
    # map can enlarge the runs' difference of the slew in one length (a
    # fresh clone's run on a slow hour: 4.07 mm against the 3.5 mm that
    # 3 ticks plus the runs' 4 ms timing difference allow at 0.5 m/s).
    p, a = compare_without_timing_events(
        lambda k: (run(base_cfg, tmp_path / f"a{k}", 7746), run(base_cfg, tmp_path / f"b{k}", 7747)), base_cfg, tmp_path,
        extra=("--timing-ticks", 6))
    assert "motion caps: answers compared within 6 ticks of motion" in p.stdout
    # The tolerance grows with the runs' difference in timing: a stall of one
    # run on a busy machine (285 ms once, beside a build) widens it to 2.9 rad
    # and swallows the plant. Such a planted run is made again, up to three
    # times; a comparison within a normal timing difference must fail.
    for attempt in range(3):
        c = run(planted, tmp_path / f"planted{attempt}", 7748)
        p = run_compare(a, c, "--config", base_cfg, "--json", tmp_path / "planted.json")
        r = json.loads((tmp_path / "planted.json").read_text())
        if p.returncode == 1 or r.get("timing_tolerance", {}).get("timing_difference_s", 0.0) <= MAX_TIMING_DIFFERENCE_S:
            break
    assert p.returncode == 1, p.stdout
    # The tighter limit moves the answers (segments 2 and 3 bend instead) far
    # beyond the timing tolerance, or refuses targets.
    assert "pcc-replay: regression" in p.stderr
    assert r["largest_bending_difference_rad"]["value"] > 0.3 or r["status_changes"], r  # 10x the 0.03 rad tolerance


def test_too_few_latency_samples_are_shown_but_not_judged():
    """One answer a side (a capped stream that lands once) is no sample: the
    change is shown, with no interval, and no gate fires on it; ten are."""
    from pcc_replay import compare
    few = compare.bootstrap_diff([42651.0], [84718.0], 99)
    assert few["change"] == 84718.0 - 42651.0 and few["ci95"] is None
    many = compare.bootstrap_diff([42651.0] * 10, [84718.0] * 10, 99)
    assert many["ci95"] == [84718.0 - 42651.0] * 2
    def report(d):
        return {"largest_bending_difference_rad": {"value": 0.0, "seq": 0},
                "largest_length_difference_m": {"value": 0.0, "seq": 0}, "status_changes": [],
                "latency_us": {"end_to_end": {"p50": d, "p99": d, "n": [1, 1]}}}
    assert compare.gates(report(few), 1e-9, 1e-9, 0, 20000, 20000) == []
    assert len(compare.gates(report(many), 1e-9, 1e-9, 0, 20000, 20000)) == 2
    assert "too few to judge" in compare.format_table({**report(few), "targets": {"base": 1, "candidate": 1, "common": 1}})


def test_the_timing_difference_of_two_runs_is_their_largest_relative_delay():
    from pcc_replay import compare
    base = ({0: (1000, None), 1: (6000, None), 2: (11000, None)}, [], [], None)
    cand = ({0: (50000, None), 1: (58000, None), 2: (60000, None), 3: (65000, None)}, [], [], None)  # seq 1 came 3 ms late
    assert abs(compare.target_timing_difference_s(base, cand) - 0.003) < 1e-12
    assert compare.target_timing_difference_s(base, ({0: (7, None)}, [], [], None)) == 0.0


def test_decision_timing_difference_is_when_each_daemon_took_a_target():
    """A daemon starved by a busy machine takes a target ticks later than its
    sender's timing shows: compare's motion-caps tolerance includes that."""
    from types import SimpleNamespace as C
    from pcc_replay import compare
    def rec(ticks):  # (target_seq, tick) of the configurations published, in order
        return ({}, [(0, C(target_seq=s, tick=t)) for s, t in ticks], [], None)
    base = rec([(-1, 1), (0, 10), (0, 11), (1, 15), (2, 20)])
    cand = rec([(0, 100), (1, 105), (1, 106), (2, 117)])  # seq 2 taken 7 ticks after seq 1 instead of 5
    assert abs(compare.decision_timing_difference_s(base, cand, 1000.0) - 0.007) < 1e-12
    assert compare.decision_timing_difference_s(base, rec([(0, 3)]), 1000.0) == 0.0
