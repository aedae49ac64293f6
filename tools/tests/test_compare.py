"""`compare`: planted differences are caught, and two runs of the same build on
the same stream pass."""
import json
import subprocess
import sys

from conftest import BUILD, REPO, no_motion_config
from test_report import write_recording

from pcc_replay import compare, report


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
    for attempt in range(3):
        outs = []
        for k in range(2):
            out = tmp_path / f"attempt{attempt}" / f"run{k}"
            p = subprocess.run([sys.executable, "-m", "pcc_replay.cli", "run", "--config", str(config),
                                "--shape", "figure8", "--rate", "50",
                                "--duration", "2", "--lcm-url", f"udpm://239.255.76.67:{7701 + k}?ttl=0",
                                "--daemon", str(BUILD / "pcc-ikd"), "--out", str(out)],
                               capture_output=True, text=True, cwd=str(REPO / "tools"), timeout=120)
            assert p.returncode == 0, p.stdout + p.stderr
            outs.append(out / "recording.lcm")
        js = tmp_path / f"attempt{attempt}" / "compare.json"
        p = run_compare(outs[0], outs[1], "--config", config, "--max-p99-increase-us", 20000, "--json", js)
        r = json.loads(js.read_text())
        timing = r["deadline_changes"] + [c for c in r["status_changes"] if "none" in (c["base"], c["candidate"])]
        if not timing:
            break
    assert not timing, f"a timing event (lost target or deadline change) in every attempt: {timing}"
    assert p.returncode == 0, p.stdout + p.stderr
    assert "matched by seq 100" in p.stdout
