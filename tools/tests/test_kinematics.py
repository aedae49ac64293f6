"""The Python FK against the vectors the C++ suite checks too."""
import json

import numpy as np
import pytest

from conftest import REPO
from pcc_replay import kinematics as k

VECTORS = json.loads((REPO / "tests" / "vectors" / "fk_vectors.json").read_text())["vectors"]


@pytest.mark.parametrize("v", VECTORS, ids=[str(i) for i in range(len(VECTORS))])
def test_fk_matches_shared_vectors(v):
    segs = [(s["theta"], s["phi"], s["length"]) for s in v["segments"]]
    R, p, tips = k.forward_kinematics(segs)
    np.testing.assert_allclose(p, v["position"], atol=1e-15, rtol=0)
    for got, want in zip(tips, v["tips"]):
        np.testing.assert_allclose(got, want, atol=1e-15, rtol=0)
    assert k.orientation_distance(R, k.matrix_from_quaternion(v["orientation"])) < 1e-14


def test_vectors_cover_the_degenerate_cases():
    thetas = [s["theta"] for v in VECTORS for s in v["segments"]]
    assert min(thetas) == 0.0 and any(0 < t < 1e-6 for t in thetas) and max(thetas) > 2.5


def test_quaternions_round_trip_and_small_angles_are_accurate():
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        np.testing.assert_allclose(k.quaternion_from_matrix(k.matrix_from_quaternion(q)), q, atol=1e-14)
    R = k.matrix_from_quaternion([np.cos(0.5e-10), np.sin(0.5e-10), 0, 0])  # 1e-10 rad about x
    assert abs(k.orientation_distance(np.eye(3), R) - 1e-10) < 1e-20


def test_pose_error_detects_a_wrong_answer():
    segs = [(0.5, 0.3, 0.12), (0.4, 2.0, 0.12), (0.2, -1.0, 0.09)]
    R, p, _ = k.forward_kinematics(segs)
    q = k.quaternion_from_matrix(R)
    assert max(k.pose_error(segs, p, q)) < 1e-15
    ep, eo = k.pose_error([(0.5, 0.3, 0.12), (0.4, 2.0, 0.1201), (0.2, -1.0, 0.09)], p, q)
    assert ep > 1e-5
