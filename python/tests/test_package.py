"""The installed package: imported from site-packages, not from the clone;
its stubs generated from the module; nothing of the C++ package in it; a
Config that pickles; the example script type-checks against the stubs."""

import importlib.metadata
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np

import pcc_ik
from conftest import CONFIGS, REPO


def test_imported_from_the_installed_wheel():
    here = Path(pcc_ik.__file__).resolve()
    assert REPO / "python" not in here.parents, here
    assert (here.parent / "_core.pyi").is_file() and (here.parent / "py.typed").is_file()
    stub = (here.parent / "_core.pyi").read_text()
    for name in ("class _Solver", "def _solve_batch", "class Config", "def load_config"):
        assert name in stub


def test_the_wheel_holds_no_copy_of_the_cpp_package():
    files = [str(f) for f in importlib.metadata.files("pcc-ik")]
    assert any("_core" in f and f.endswith(".so") for f in files)
    bad = [f for f in files if f.endswith((".a", ".h", ".hpp", ".lcm", ".cmake")) or "liblcm" in f]
    assert not bad, bad


def test_a_config_pickles_by_its_yaml(default_config):
    c = pickle.loads(pickle.dumps(default_config))
    assert c.source == default_config.source and c.yaml_text == CONFIGS["default"].read_text()
    assert np.array_equal(c.robot.initial, default_config.robot.initial)
    assert [s.length_max for s in c.robot.segments] == [0.16, 0.16, 0.12]


def test_the_example_runs_and_type_checks(tmp_path):
    example = REPO / "examples" / "python_workspace.py"
    p = subprocess.run([sys.executable, str(example), "--config", str(CONFIGS["default"]), "--out", str(tmp_path),
                        "--counts", "5,3,4", "--orientations", "6"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert (tmp_path / "workspace_slice.png").is_file() and "reached" in p.stdout
    # The installed package (its generated stubs included), then the example against it.
    for target in (["-p", "pcc_ik"], [str(example)]):
        m = subprocess.run([sys.executable, "-m", "mypy", "--ignore-missing-imports", "--no-error-summary",
                            "--cache-dir", str(tmp_path / "mypy")] + target,
                           capture_output=True, text=True, timeout=600, cwd=str(tmp_path))
        assert m.returncode == 0, m.stdout + m.stderr
