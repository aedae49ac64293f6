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
