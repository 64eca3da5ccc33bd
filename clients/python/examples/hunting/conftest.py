"""The example's files import each other (hunting_guard); rigsim.testing gives the `rig`."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
