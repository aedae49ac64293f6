"""pytest for the installed pcc_ik package (pip install ./python), checked
against the C++ command-line tool of the same tree (PCC_BUILD_DIR/pcc-ik)."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("PCC_BUILD_DIR", REPO / "build" / "release"))
PCC_IK = BUILD / "pcc-ik"
CONFIGS = {name: REPO / "config" / f"{name}.yaml" for name in ("default", "tendon", "chamber")}


def cases() -> int:
    """Random cases per property (PCC_TEST_CASES, as the C++ suites' --cases)."""
    return int(os.environ.get("PCC_TEST_CASES", "300"))


def run_cli(command, lines, config=None, extra=()):
    """Runs `pcc-ik COMMAND` on JSON lines; returns the answer lines, parsed."""
    if not PCC_IK.is_file():
        pytest.fail(f"{PCC_IK} is not built (set PCC_BUILD_DIR to the release build)")
    args = [str(PCC_IK), command] + (["--config", str(config)] if config else []) + list(extra)
    p = subprocess.run(args, input="".join(json.dumps(l) + "\n" for l in lines), capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    return [json.loads(l) for l in p.stdout.splitlines()]


def segments_json(q):
    return {"segments": [{"theta": float(t), "phi": float(f), "length": float(L)} for t, f, L in np.asarray(q)]}


def random_configuration(rng, config, margin=0.0):
    """A configuration inside the segment limits of `config` (theta in [0, theta_max - margin])."""
    q = np.empty((3, 3))
    for i, s in enumerate(config.robot.segments):
        q[i] = (rng.uniform(0, s.theta_max - margin), rng.uniform(-np.pi, np.pi),
                rng.uniform(s.length_min, s.length_max))
    return q


@pytest.fixture(scope="session")
def default_config():
    import pcc_ik
    return pcc_ik.load_config(str(CONFIGS["default"]))


@pytest.fixture(scope="session")
def inextensible_config(tmp_path_factory):
    import pcc_ik
    path = tmp_path_factory.mktemp("cfg") / "inextensible.yaml"
    path.write_text("robot:\n  segments:\n"
                    "    - {length_min: 0.12, length_max: 0.12, length_nominal: 0.12, theta_max: 3.14159}\n"
                    "    - {length_min: 0.10, length_max: 0.10, length_nominal: 0.10, theta_max: 3.14159}\n"
                    "    - {length_min: 0.08, length_max: 0.08, length_nominal: 0.08, theta_max: 3.14159}\n")
    return pcc_ik.load_config(str(path))
