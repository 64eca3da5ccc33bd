"""The shared daemon helpers (tests/pyhelpers/rigdaemon.py) and their fixture."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "pyhelpers"))

from rigdaemon import Daemon, binary, daemon  # noqa: E402,F401
