"""Solver.solve, solve_batch and solve_all against `pcc-ik solve` (the C++
tool of the same tree): answer for answer, bit for bit, on seeded cases."""

import subprocess

import numpy as np
import pytest

import pcc_ik
from conftest import CONFIGS, PCC_IK, cases, random_configuration, run_cli, segments_json


def make_cases(config, rng, n):
    """(position, orientation, previous, kind) of four kinds: tracking steps,
    far jumps (from a random configuration or straight), unreachable poses and
    invalid quaternions."""
    out = []
    straight = config.robot.initial
    for k in range(n):
        kind = ("tracking", "tracking", "far", "far", "unreachable", "invalid")[k % 6]
        prev = random_configuration(rng, config, margin=0.05)
        if kind == "tracking":
            goal = prev + rng.normal(0, 1, (3, 3)) * [2e-3, 2e-3, 2e-4]
            goal[:, 0] = np.abs(goal[:, 0])
        else:
            goal = random_configuration(rng, config)
        f = pcc_ik.fk(config, goal[:, 0], goal[:, 1], goal[:, 2])
        position, orientation = f.position, f.orientation
        if kind == "far" and k % 12 == 3:
            prev = straight
        if kind == "unreachable":
            position = rng.normal(0, 1, 3)
            position *= rng.uniform(0.6, 2.0) / np.linalg.norm(position)  # beyond the sum of length_max
        if kind == "invalid":
            orientation = orientation * 1.5
        out.append((position, orientation, prev, kind))
    return out


def cli_lines(cases_):
    return [{"position": list(map(float, p)), "orientation": list(map(float, q)), "previous": segments_json(prev)}
            for p, q, prev, _ in cases_]


@pytest.mark.parametrize("name", ["default", "tendon"])
def test_solve_equals_the_cli_answer_for_answer(name):
    config = pcc_ik.load_config(str(CONFIGS[name]))
    solver = pcc_ik.Solver(config)
    cs = make_cases(config, np.random.default_rng(11), cases())
    answers = run_cli("solve", cli_lines(cs), config=CONFIGS[name])
    kinds = {}
    for (p, q, prev, kind), a in zip(cs, answers):
        r = solver.solve(p, q, prev)
        kinds.setdefault(kind, set()).add(r.status)
        assert r.status == a["status"]
        assert [[s["theta"], s["phi"], s["length"]] for s in a["segments"]] == r.configuration.tolist()
        assert r.cost == a["cost"] and r.position_error == a["position_error"]
        assert r.orientation_error == a["orientation_error"]
        assert r.iterations == a["iterations"]
        assert r.certificate == a["certificate"]
        assert r.error == a.get("error")
        assert r.binding == a.get("binding") and r.blocking == a.get("blocking")
    # The cases are what they say they are.
    assert "ok" in kinds["tracking"] and "ok" in kinds["far"]
    assert kinds["unreachable"] == {"out_of_reach"} and kinds["invalid"] == {"invalid"}


def test_previous_defaults_to_robot_initial(default_config):
    solver = pcc_ik.Solver(default_config)
    f = pcc_ik.fk(default_config, [0.3, 0.2, 0.1], [0.1, 0.2, 0.3], [0.12, 0.12, 0.09])
    a = solver.solve(f.position, f.orientation)
    b = solver.solve(f.position, f.orientation, default_config.robot.initial)
    assert a.status == "ok" and np.array_equal(a.configuration, b.configuration) and a.cost == b.cost


def trajectory(config, n, rng):
    """A smooth path of FK poses (a tracked stream)."""
    t = np.linspace(0, 1, n)
    base = random_configuration(rng, config, margin=0.5)
    q = np.repeat(base[None], n, axis=0)
    q[:, :, 0] = np.abs(q[:, :, 0] + 0.3 * np.sin(2 * np.pi * t)[:, None])
    q[:, :, 1] += 0.5 * np.cos(2 * np.pi * t)[:, None]
    f = pcc_ik.fk(config, q[:, :, 0], q[:, :, 1], q[:, :, 2])
    return f.position, f.orientation


def test_chain_equals_stepping_solve_by_hand(default_config):
    solver = pcc_ik.Solver(default_config)
    P, Q = trajectory(default_config, max(50, cases() // 2), np.random.default_rng(3))
    Q[7] *= 2.0  # one refused pose: the next starts from the held configuration
    b = solver.solve_batch(P, Q, chain=True)
    prev = default_config.robot.initial
    for i in range(len(P)):
        r = solver.solve(P[i], Q[i], prev)
        assert pcc_ik.status_name(b.status[i]) == r.status
        assert np.array_equal(b.configuration[i], r.configuration)
        assert (np.isnan(b.cost[i]) and r.cost is None) or b.cost[i] == r.cost
        prev = r.configuration
    assert pcc_ik.status_name(b.status[7]) == "invalid" and b.ok.sum() == len(P) - 1


def test_batch_answers_equal_single_solves_for_any_thread_count(default_config):
    solver = pcc_ik.Solver(default_config)
    cs = make_cases(default_config, np.random.default_rng(5), max(60, cases() // 2))
    P = np.array([c[0] for c in cs])
    Q = np.array([c[1] for c in cs])
    prev = np.array([c[2] for c in cs])
    one = solver.solve_batch(P, Q, prev, threads=1)
    two = solver.solve_batch(P, Q, prev, threads=2)
    assert np.array_equal(one.status, two.status) and np.array_equal(one.configuration, two.configuration)
    assert np.array_equal(one.cost, two.cost, equal_nan=True)
    assert one.solve_ns.dtype == np.int64 and np.all(one.solve_ns > 0)
    for i, (p, q, pr, _) in enumerate(cs):
        r = solver.solve(p, q, pr)
        assert pcc_ik.status_name(one.status[i]) == r.status and np.array_equal(one.configuration[i], r.configuration)
    shared = solver.solve_batch(P[:10], Q[:10], default_config.robot.initial, threads=2)
    none = solver.solve_batch(P[:10], Q[:10])
    assert np.array_equal(shared.configuration, none.configuration)


def test_status_names():
    assert [pcc_ik.status_name(c) for c in range(7)] == [
        "ok", "out_of_reach", "no_solution_in_limits", "invalid", "budget_exceeded", "search_stopped",
        "internal_error"]
    assert pcc_ik.STATUS_OK == 0
    with pytest.raises(ValueError, match="no solve status has the code 9"):
        pcc_ik.status_name(9)


def test_solve_all_equals_the_cli(inextensible_config, tmp_path):
    solver = pcc_ik.Solver(inextensible_config)
    rng = np.random.default_rng(8)
    path = tmp_path / "inext.yaml"
    path.write_text(inextensible_config.yaml_text)
    lines, results = [], []
    for _ in range(max(10, cases() // 30)):
        q = random_configuration(rng, inextensible_config)
        f = pcc_ik.fk(inextensible_config, q[:, 0], q[:, 1], q[:, 2])
        prev = inextensible_config.robot.initial
        lines.append({"position": f.position.tolist(), "orientation": f.orientation.tolist(),
                      "previous": segments_json(prev)})
        results.append(solver.solve_all(f.position, f.orientation, prev))
    answers = run_cli("solve", lines, config=path, extra=["--all"])
    for r, a in zip(results, answers):
        assert r.status == a["status"] == "ok"
        assert len(r.configurations) == a["count"] >= 1
        for c, s, cost, within in zip(r.configurations, a["solutions"], r.cost, r.within_limits):
            assert c.tolist() == [[x["theta"], x["phi"], x["length"]] for x in s["segments"]]
            assert cost == s["cost"] and within == s["within_limits"]
        assert r.best == a["best"]
    default = pcc_ik.Solver(pcc_ik.load_config(str(CONFIGS["default"])))
    assert default.solve_all([0, 0, 0.3], [1, 0, 0, 0]).status == "invalid"


def cli_config_error(path):
    p = subprocess.run([str(PCC_IK), "solve", "--config", str(path)], input="", capture_output=True, text=True)
    assert p.returncode == 1
    return p.stderr.strip().removeprefix("pcc-ik: ")


@pytest.mark.parametrize("yaml_text, key", [
    ("robot:\n  segmentz: []\n", "robot.segmentz"),
    ("robot:\n  segments:\n    - {length_min: 0.2, length_max: 0.1, length_nominal: 0.1, theta_max: 3}\n"
     "    - {length_min: 0.1, length_max: 0.1, length_nominal: 0.1, theta_max: 3}\n"
     "    - {length_min: 0.1, length_max: 0.1, length_nominal: 0.1, theta_max: 3}\n", "robot.segments[0]"),
    (CONFIGS["default"].read_text().replace("bending: 1.0", "bending: -1"), "solver.weights.bending"),
    (CONFIGS["default"].read_text().replace("weights:", "weigths:"), "solver.weigths"),
    ("robot: [\n", "<"),
])
def test_bad_configs_raise_the_cli_message(tmp_path, yaml_text, key):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text)
    with pytest.raises(ValueError) as e:
        pcc_ik.load_config(str(path))
    assert str(e.value) == cli_config_error(path)  # the same checks and words as the C++ tools
    if key != "<":
        assert key in str(e.value)
    with pytest.raises(ValueError):
        pcc_ik.parse_config(yaml_text, "text")


def test_a_missing_file_and_a_wrong_type_raise():
    with pytest.raises(ValueError, match="cannot open the configuration file"):
        pcc_ik.load_config("/nonexistent/robot.yaml")
    with pytest.raises(TypeError, match="expected a pcc_ik.Config"):
        pcc_ik.Solver("config/default.yaml")


@pytest.mark.parametrize("call, message", [
    (lambda s: s.solve([0, 0], [1, 0, 0, 0]), "position must have shape (3,)"),
    (lambda s: s.solve([0, 0, np.inf], [1, 0, 0, 0]), "position holds a non-finite number"),
    (lambda s: s.solve([0, 0, 0.3], [1, 0, 0, 0], np.zeros((2, 3))), "previous must have shape (3, 3)"),
    (lambda s: s.solve_batch(np.zeros((4, 3)), np.zeros((3, 4))), "must have one length"),
    (lambda s: s.solve_batch(np.zeros((4, 3)), np.zeros((4, 4)), threads=0), "threads must be an integer >= 1"),
    (lambda s: s.solve_batch(np.zeros((4, 3)), np.zeros((4, 4)), chain=True, threads=2), "threads must be 1"),
    (lambda s: s.solve_batch(np.zeros((4, 3)), np.zeros((4, 4)), np.zeros((3, 3, 3))),
     "previous must be (3, 3) or (4, 3, 3)"),
    (lambda s: s.solve_batch(np.zeros((4, 2)), np.zeros((4, 4))), "positions must have shape (N, 3)"),
])
def test_bad_arrays_raise_with_clear_messages(default_config, call, message):
    with pytest.raises(ValueError) as e:
        call(pcc_ik.Solver(default_config))
    assert message in str(e.value)


def test_bad_poses_in_a_batch_are_answered_not_raised(default_config):
    solver = pcc_ik.Solver(default_config)
    b = solver.solve_batch([[0, 0, 0.3], [0, 0, 5.0]], [[2, 0, 0, 0], [1, 0, 0, 0]])
    assert [pcc_ik.status_name(s) for s in b.status] == ["invalid", "out_of_reach"]
    assert np.all(np.isnan(b.cost)) and np.array_equal(b.configuration[0], default_config.robot.initial)


def test_the_posture_comes_from_the_config_and_changes_the_answer(default_config):
    # config/default.yaml pulls toward straight at nominal lengths (solver.posture).
    assert default_config.solver.posture_weight == 0.02
    straight = [[0.0, 0.0, s.length_nominal] for s in default_config.robot.segments]
    assert np.array_equal(default_config.solver.posture_configuration, straight)
    off = pcc_ik.parse_config(default_config.yaml_text.replace("posture: {weight: 0.02", "posture: {weight: 0"), "off")
    assert off.solver.posture_weight == 0.0
    rng = np.random.default_rng(5)
    (p, q, prev, _), = make_cases(default_config, rng, 1)
    pulled, pure = pcc_ik.Solver(default_config).solve(p, q, prev), pcc_ik.Solver(off).solve(p, q, prev)
    assert pulled.status == pure.status == "ok"
    # Both exact; the pulled answer changes more from previous, and is nearer straight.
    assert pulled.cost >= pure.cost
    assert not np.array_equal(pulled.configuration, pure.configuration)
