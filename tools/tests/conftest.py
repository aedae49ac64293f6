import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
BUILD = Path(os.environ.get("PCC_BUILD_DIR", REPO / "build" / "release"))
# Each test has a loopback port of its own, moved by PCC_TEST_PORT_OFFSET:
# scripts/test.sh gives every concurrent run its own offset, so two test
# commands on one machine never meet on the bus.
PORT_OFFSET = int(os.environ.get("PCC_TEST_PORT_OFFSET", "0"))


def lcm_url(port: int) -> str:
    """The udpm:// URL of a test's own port (moved by PCC_TEST_PORT_OFFSET)."""
    return f"udpm://239.255.76.67:{port + PORT_OFFSET}?ttl=0"


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: over about 10 s each (fresh venvs, chromium, pairs of real runs); "
                   "scripts/test.sh --quick leaves them out (-m 'not slow'), the full run has them")


@pytest.fixture
def settings():
    from pcc_replay import config
    return config.load(str(REPO / "config" / "default.yaml"))


def no_motion_config(tmp_path):
    """config/default.yaml without its daemon.motion caps: for tests of timing
    and staleness, where a slew (answers MOVING until it catches up) is not
    what is measured."""
    text = (REPO / "config" / "default.yaml").read_text()
    path = tmp_path / "no-motion.yaml"
    path.write_text(text[:text.index("  motion:")] + text[text.index("  realtime:"):])
    return path


def wait_for_daemon(url: str, timeout_s: float = 10.0) -> None:
    """Until pcc-ikd publishes on `url` (its first configuration): it is then
    subscribed. A fixed sleep is not enough on a busy machine."""
    import time

    import lcm
    lc = lcm.LCM(url)
    got = []
    sub = lc.subscribe("PCC_CONFIGURATION", lambda channel, data: got.append(1))
    end = time.monotonic() + timeout_s
    while not got and time.monotonic() < end:
        lc.handle_timeout(20)
    lc.unsubscribe(sub)
    assert got, f"pcc-ikd did not publish on {url} within {timeout_s} s"
