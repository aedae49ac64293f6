"""The actuator map both ways (against `pcc-ik actuate`), and the tip sphere
(Eq. (48)) and tip circle (Eq. (42)) against FK tips."""

import numpy as np
import pytest

import pcc_ik
from conftest import CONFIGS, cases, random_configuration, run_cli, segments_json
from test_fk import independent_fk


@pytest.mark.parametrize("name", ["tendon", "chamber"])
def test_actuator_lengths_equal_the_cli(name):
    config = pcc_ik.load_config(str(CONFIGS[name]))
    rng = np.random.default_rng(4)
    q = np.array([random_configuration(rng, config) for _ in range(max(20, cases() // 10))])
    lengths, displacement = pcc_ik.actuator_lengths(config, q)
    assert lengths.shape == (len(q), config.actuators.count)
    answers = run_cli("actuate", [segments_json(c) for c in q], config=CONFIGS[name])
    for i, a in enumerate(answers):
        assert a["names"] == config.actuators.names
        assert a["lengths"] == lengths[i].tolist() and a["displacements"] == displacement[i].tolist()
    one, _ = pcc_ik.actuator_lengths(config, q[0])
    assert np.array_equal(one, lengths[0])


def bending(q):
    return np.stack([q[:, 0] * np.cos(q[:, 1]), q[:, 0] * np.sin(q[:, 1]), q[:, 2]], axis=1)


def test_actuator_inverse_round_trips():
    config = pcc_ik.load_config(str(CONFIGS["tendon"]))
    rng = np.random.default_rng(9)
    for _ in range(max(20, cases() // 10)):
        q = random_configuration(rng, config)
        lengths, _ = pcc_ik.actuator_lengths(config, q)
        back, residual = pcc_ik.actuator_inverse(config, lengths)
        assert residual < 1e-12
        assert np.abs(bending(back) - bending(q)).max() < 1e-9


def test_actuators_need_an_actuators_section(default_config):
    with pytest.raises(ValueError, match="has no actuators section"):
        pcc_ik.actuator_lengths(default_config, default_config.robot.initial)
    tendon = pcc_ik.load_config(str(CONFIGS["tendon"]))
    with pytest.raises(ValueError, match=r"lengths must have shape \(9,\)"):
        pcc_ik.actuator_inverse(tendon, [0.1, 0.2])
    assert tendon.actuators.kinds == ["tendon"] * 9 and tendon.actuators.names[0] == "t1.1"


def test_tip_sphere_holds_the_fk_tips(default_config):
    rng = np.random.default_rng(12)
    worst = 0.0
    for _ in range(max(20, cases() // 5)):
        q = random_configuration(rng, default_config)
        f = pcc_ik.fk(default_config, q[:, 0], q[:, 1], q[:, 2])
        s = pcc_ik.tip_sphere(f.position, f.orientation)
        assert s.status == "ok"
        for tip in f.tips[:2]:  # tips 1 and 2 lie on it (Eq. (48))
            worst = max(worst, abs(np.linalg.norm(tip - s.center) - s.radius))
    assert worst < 1e-9, worst


def test_tip_circle_holds_the_middle_tip(default_config):
    rng = np.random.default_rng(13)
    for _ in range(max(20, cases() // 5)):
        q = random_configuration(rng, default_config)[:2]
        R, p, tips = independent_fk(q)
        w = np.sqrt(max(0.0, 1 + np.trace(R))) / 2
        quat = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)])
        if w < 0.1:
            continue  # this simple quaternion formula is inaccurate near half turns
        c = pcc_ik.tip_circle(p, quat)
        assert c.status == "ok"
        d = tips[0] - c.center
        assert abs(np.linalg.norm(d) - c.radius) < 1e-9 and abs(d @ c.normal) < 1e-9


def test_frames_must_be_unit_quaternions(default_config):
    with pytest.raises(ValueError, match="orientation must be a unit quaternion"):
        pcc_ik.tip_sphere([0, 0, 0.3], [2, 0, 0, 0])
