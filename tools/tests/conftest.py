import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
BUILD = Path(os.environ.get("PCC_BUILD_DIR", REPO / "build" / "release"))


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
