"""pcc-replay: generate, play, record and report target streams for pcc-ikd."""

__version__ = "0.4.0"


class ReplayError(Exception):
    """A user-facing error: printed as one line, exit code 1 (never a traceback)."""
