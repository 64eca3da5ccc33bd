"""The shared daemon helpers (tests/pyhelpers/rigdaemon.py) and their fixture."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pyhelpers"))

from rigdaemon import REPO, Daemon, binary, daemon  # noqa: E402,F401
