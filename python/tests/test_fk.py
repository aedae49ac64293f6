"""pcc_ik.fk against the C++ library (through `pcc-ik fk`, bit for bit) and
against an independent FK written here (Eqs. (1)-(8) in NumPy), to 1e-12."""

import numpy as np
import pytest

import pcc_ik
from conftest import CONFIGS, cases, run_cli, segments_json


def independent_fk(q):
    """T = T_1 T_2 T_3 with R_i = Rz(phi) Ry(theta) Rz(-phi) and the arc's chord
    p_i = L (cos phi (1 - cos theta) / theta, sin phi (1 - cos theta) / theta,
    sin theta / theta), written with 1 - cos = 2 sin^2(theta / 2) so that it is
    exact near theta = 0. Returns (R, p, tips)."""
    def rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    def ry(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    R, p, tips = np.eye(3), np.zeros(3), []
    for theta, phi, L in q:
        if theta == 0.0:
            chord = np.array([0.0, 0.0, L])
        else:
            bend = 2.0 * np.sin(theta / 2) ** 2 / theta
            chord = L * np.array([np.cos(phi) * bend, np.sin(phi) * bend, np.sin(theta) / theta])
        p = p + R @ chord
        R = R @ rz(phi) @ ry(theta) @ rz(-phi)
        tips.append(p.copy())
    return R, p, np.array(tips)


def random_configurations(rng, n):
    q = np.empty((n, 3, 3))
    q[:, :, 0] = rng.uniform(0, 2 * np.pi, (n, 3))
    q[:, :, 1] = rng.uniform(-np.pi, np.pi, (n, 3))
    q[:, :, 2] = rng.uniform(0.01, 0.3, (n, 3))
    # The degenerate cases are the norm: straight, near straight, half turns, planar.
    k = n // 5
    q[:k, :, 0] = rng.choice([0.0, 1e-12, 1e-8, 1e-4, np.pi, np.pi - 1e-9], (k, 3))
    q[k:2 * k, :, 1] = 0.0
    return q


def test_fk_equals_the_library_bit_for_bit():
    rng = np.random.default_rng(20240301)
    q = random_configurations(rng, cases())
    r = pcc_ik.fk(pcc_ik.load_config(str(CONFIGS["default"])),
                  q[:, :, 0], q[:, :, 1], q[:, :, 2])
    answers = run_cli("fk", [segments_json(c) for c in q])
    assert len(answers) == len(q)
    for i, a in enumerate(answers):
        assert list(r.position[i]) == a["position"], i
        assert list(r.orientation[i]) == a["orientation"], i
        assert [list(t) for t in r.tips[i]] == a["tips"], i


def test_fk_matches_an_independent_fk(default_config):
    rng = np.random.default_rng(7)
    q = random_configurations(rng, cases())
    r = pcc_ik.fk(default_config, q[:, :, 0], q[:, :, 1], q[:, :, 2])
    worst = 0.0
    for i in range(len(q)):
        R, p, tips = independent_fk(q[i])
        worst = max(worst, np.abs(R - r.rotation[i]).max(), np.abs(p - r.position[i]).max(),
                    np.abs(tips - r.tips[i]).max())
        w, x, y, z = r.orientation[i]
        assert w >= 0 and abs(np.linalg.norm(r.orientation[i]) - 1) < 1e-15
        R_q = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        worst = max(worst, np.abs(R_q - R).max())
    assert worst <= 1e-12, worst


def test_one_configuration_gives_unbatched_arrays(default_config):
    one = pcc_ik.fk(default_config, [0.4, 0.7, 0.5], [0.3, -1.2, 2.0], [0.12, 0.11, 0.09])
    many = pcc_ik.fk(default_config, [[0.4, 0.7, 0.5]] * 2, [[0.3, -1.2, 2.0]] * 2, [[0.12, 0.11, 0.09]] * 2)
    assert one.position.shape == (3,) and one.orientation.shape == (4,) and one.rotation.shape == (3, 3)
    assert many.position.shape == (2, 3) and many.tips.shape == (2, 3, 3)
    assert np.array_equal(many.position[1], one.position)


@pytest.mark.parametrize("theta, phi, length, message", [
    ([0.1, 0.2], [0, 0, 0], [0.1, 0.1, 0.1], "theta must have shape (3,)"),
    ([0.1, 0.2, np.nan], [0, 0, 0], [0.1, 0.1, 0.1], "theta holds a non-finite number"),
    ([0.1, 0.2, 0.3], [0, 0, 0], [0.1, -0.1, 0.1], "length must be > 0"),
    ([0.1, 0.2, 7.0], [0, 0, 0], [0.1, 0.1, 0.1], "theta must be in [0, 2 pi)"),
    ([0.1, 0.2, "a"], [0, 0, 0], [0.1, 0.1, 0.1], "theta must be an array of numbers"),
    ([[0.1, 0.2, 0.3]], [[0, 0, 0]] * 2, [[0.1, 0.1, 0.1]], "must have one shape"),
])
def test_bad_arrays_raise_with_the_argument_named(default_config, theta, phi, length, message):
    with pytest.raises(ValueError) as e:
        pcc_ik.fk(default_config, theta, phi, length)
    assert message in str(e.value)
