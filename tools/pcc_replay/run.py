"""`run`: start pcc-ikd on a config, play a generated or given stream against
it, stop it, and report."""
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import lcm

from . import ReplayError

# Where this package sits in a clone: tools/pcc_replay.
_SOURCE_TREE = Path(__file__).resolve().parents[2]


def default_daemon():
    """The clone's build/release/pcc-ikd when this package runs from a clone
    that has one, else pcc-ikd on PATH (an installed pcc-ik)."""
    built = _SOURCE_TREE / "build" / "release" / "pcc-ikd"
    if built.is_file():
        return str(built)
    return shutil.which("pcc-ikd") or "pcc-ikd"


class Daemon:
    def __init__(self, binary, config, url, log_path, extra_args=()):
        if not os.path.isfile(binary):
            raise ReplayError(f"{binary}: pcc-ikd not found (install pcc-ik, build it with scripts/setup.sh, "
                              "or pass --daemon)")
        self.log = open(log_path, "w")
        self.proc = subprocess.Popen([binary, "--config", config, "--lcm-url", url, *extra_args], stderr=self.log)

    def wait_ready(self, url, channel, timeout_s=5.0):
        lc = lcm.LCM(url)
        seen = []
        sub = lc.subscribe(channel, lambda ch, data: seen.append(1))
        end = time.time() + timeout_s
        while not seen and time.time() < end:
            if self.proc.poll() is not None:
                raise ReplayError(f"pcc-ikd exited with code {self.proc.returncode} before answering "
                                  f"(see {self.log.name})")
            lc.handle_timeout(50)
        lc.unsubscribe(sub)
        if not seen:
            self.stop()
            raise ReplayError(f"pcc-ikd does not answer on {url} (no {channel} within {timeout_s} s)")

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        return self.proc.returncode
