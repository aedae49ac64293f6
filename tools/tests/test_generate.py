"""Generated streams: reachable within the limits by construction, smooth, seeded."""
import numpy as np
import pytest

from pcc_replay import ReplayError, generate, streams
from pcc_replay.kinematics import bending_vector, pose_error


@pytest.mark.parametrize("shape", generate.SHAPES)
def test_every_target_is_fk_of_a_configuration_within_limits(settings, shape):
    stream = generate.generate(settings, shape, rate_hz=500, duration_s=2.0, seed=3)
    assert len(stream) == 1000
    prev = None
    for s in stream:
        segs = [(x["theta"], x["phi"], x["length"]) for x in s["configuration"]["segments"]]
        for (th, ph, L), lim in zip(segs, settings.segments):
            assert 0 <= th <= lim.theta_max
            assert -np.pi < ph <= np.pi
            assert lim.length_min <= L <= lim.length_max
        assert max(pose_error(segs, s["position"], s["orientation"])) < 1e-12
        if prev is not None:  # smooth: small steps between consecutive targets
            step = max(np.linalg.norm(bending_vector(a[0], a[1]) - bending_vector(b[0], b[1])) for a, b in zip(segs, prev))
            assert step < 0.05
        prev = segs


def test_through_straight_and_planar_are_what_they_say(settings):
    ts = generate.generate(settings, "through-straight", 100, 1.0, 0)
    assert min(max(x["theta"] for x in s["configuration"]["segments"]) for s in ts) < 1e-12
    pl = generate.generate(settings, "planar", 100, 1.0, 0)
    for s in pl:
        for x in s["configuration"]["segments"]:
            assert abs(np.sin(x["phi"])) < 1e-12 or x["theta"] == 0


def test_seeded_and_written_both_ways(settings, tmp_path):
    a = generate.generate(settings, "random", 200, 1.0, seed=7)
    b = generate.generate(settings, "random", 200, 1.0, seed=7)
    c = generate.generate(settings, "random", 200, 1.0, seed=8)
    assert a == b and a != c
    for name in ("s.jsonl", "s.lcm"):
        generate.write(a, tmp_path / name, settings)
        back = streams.read(str(tmp_path / name), settings.channel_target)
        assert len(back) == len(a)
        np.testing.assert_allclose([x[1] for x in back], [x["position"] for x in a], atol=0)
        np.testing.assert_allclose([x[0] for x in back], [x["time_s"] for x in a], atol=1e-6)


def test_bad_arguments(settings):
    with pytest.raises(ReplayError):
        generate.generate(settings, "spiral", 100, 1.0, 0)
    with pytest.raises(ReplayError):
        generate.generate(settings, "circle", 0, 1.0, 0)
