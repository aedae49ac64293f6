"""pcc-replay as a package: it carries its own LCM types and default config,
and `pip install ./tools` into a fresh venv gives a working tool with no build
tree or clone on its path."""
import filecmp
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import BUILD, REPO

PKG = REPO / "tools" / "pcc_replay"


def test_carried_types_equal_what_the_build_generates():
    generated = BUILD / "lcmgen" / "pcc"
    assert generated.is_dir(), f"{generated}: build the project first (scripts/setup.sh)"
    names = sorted(p.name for p in generated.glob("*.py"))
    assert names == sorted(p.name for p in (PKG / "msgs").glob("*.py"))
    for n in names:
        assert filecmp.cmp(generated / n, PKG / "msgs" / n, shallow=False), (
            f"pcc_replay/msgs/{n} is out of date: cmake --build build/release --target pcc_update_python_types")


def test_bundled_config_is_the_default_robot():
    assert (PKG / "data" / "default.yaml").read_bytes() == (REPO / "config" / "default.yaml").read_bytes()


def test_types_decode_what_the_cpp_side_encodes(tmp_path):
    from pcc_replay.lcmtypes import (actuator_command_t, actuator_state_t, command_t, configuration_t,
                                     configuration_target_t, status_t, target_pose_t)
    encoder = BUILD / "tests" / "lcm_encode_samples"
    subprocess.run([str(encoder), str(tmp_path), "7"], check=True)
    for cls in (target_pose_t, configuration_t, status_t, actuator_command_t, actuator_state_t, command_t,
                configuration_target_t):
        msg = cls.decode((tmp_path / f"{cls.__name__}.bin").read_bytes())  # checks the fingerprint
        assert msg.encode() == (tmp_path / f"{cls.__name__}.bin").read_bytes()


@pytest.mark.slow
def test_pip_install_into_a_fresh_venv_works_without_a_build_tree(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    # From a copy: pip builds in the source folder, which must stay clean.
    src = tmp_path / "src"
    shutil.copytree(REPO / "tools", src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__", "tests"))
    # Same pins as the project's own venv (tools/requirements.txt), as constraints.
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                    "-c", str(REPO / "tools" / "requirements.txt"), str(src)],
                   check=True, timeout=900)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PCC_BUILD_DIR")}
    run = lambda *a: subprocess.run([str(venv / "bin" / "pcc-replay"), *a], cwd=work, env=env,
                                    capture_output=True, text=True, timeout=120)
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == "pcc-replay 0.4.0", r
    r = run("generate", "--shape", "circle", "--duration", "0.05", "-o", "s.lcm")
    assert r.returncode == 0, r.stderr
    where = subprocess.run([str(py), "-c", "import pcc_replay, pcc_replay.msgs as m; print(pcc_replay.__file__, m.__file__)"],
                           cwd=work, env=env, capture_output=True, text=True, check=True).stdout
    assert str(REPO) not in where and "site-packages" in where, where
    # The recording it wrote decodes with the installed package's own types.
    r = subprocess.run([str(py), "-c", "import lcm, sys\n"
                        "from pcc_replay.lcmtypes import target_pose_t\n"
                        "n = sum(1 for e in lcm.EventLog('s.lcm', 'r') if e.channel == 'PCC_TARGET' "
                        "and target_pose_t.decode(e.data))\nprint(n)"],
                       cwd=work, env=env, capture_output=True, text=True, check=True)
    assert int(r.stdout) == 50


def test_the_tool_is_type_clean():
    """mypy over pcc_replay (the generated LCM classes excepted: tools/pyproject.toml)."""
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-m", "mypy", "--no-error-summary", "pcc_replay"], capture_output=True,
                       text=True, cwd=str(REPO / "tools"))
    assert p.returncode == 0, p.stdout + p.stderr


def test_settings_come_from_the_daemon_and_agree_with_the_yaml_reading():
    """config.load asks pcc-ikd (--check-config --json) for the configuration
    in force; the YAML reading (for a machine without pcc-ikd) agrees on every
    bundled config, and a bad file gets the daemon's own message."""
    import math
    from pcc_replay import ReplayError, config
    for name in ("default.yaml", "tendon.yaml", "chamber.yaml", "arm_left.yaml", "arm_right.yaml"):
        path = str(REPO / "config" / name)
        a, b = config.load(path, daemon=str(BUILD / "pcc-ikd")), config._from_yaml(path)
        for key in ("segments", "channel_target", "channel_configuration", "channel_status", "channel_actuators",
                    "rate_hz", "max_bending_rate", "max_length_rate", "max_actuator_rate", "max_bending_accel",
                    "max_length_accel", "max_actuator_accel"):
            assert getattr(a, key) == getattr(b, key), (name, key)
        assert [x["name"] for x in a.actuators] == [x["name"] for x in b.actuators], name
        for x, y in zip(a.actuators, b.actuators):
            for k in ("radius", "angle"):
                assert all(math.isclose(p, q, abs_tol=1e-12) for p, q in zip(x[k], y[k])), (name, x, y)
            for k in ("displacement_min", "displacement_max"):
                assert math.isclose(x[k], y[k], abs_tol=1e-12) or x[k] == y[k], (name, k, x[k], y[k])
    import tempfile
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write((REPO / "config" / "default.yaml").read_text().replace("rate_hz: 1000", "rate_hz: fast"))
    try:
        config.load(f.name, daemon=str(BUILD / "pcc-ikd"))
        raise AssertionError("a bad file was read")
    except ReplayError as e:
        assert "daemon.rate_hz" in str(e), e
