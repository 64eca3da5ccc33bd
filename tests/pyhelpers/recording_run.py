"""A 4 s lockstep run of the recording suite's scenario (3.2 m/s, a kick at 2.0 s), recorded:
shared by tests/recording's MCAP and MDF4 tests."""

import json
import os
import subprocess

from rigdaemon import binary

SCENARIO = """
[scenario]
name = "recording"
duration-s = 4.0
[[event]]
at-s = 0.0
speed-m-s = 3.2
[[event]]
at-s = 2.0
kick = { y-m = 0.001, psi-rad = 0.0 }
"""


def run(tmp_path, prefix, *extra):
    """(recording directory, report JSON, stderr) of `rig-sim run` with `extra` options."""
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO)
    rec = tmp_path / "rec"
    proc = subprocess.run(
        [binary("rig-sim"), "run", "--no-can", "--clock", "virtual", "--time-scale", "0",
         "--instance", f"{prefix}-{os.getpid()}-{tmp_path.name[-12:]}", "--scenario", str(scenario),
         "--record", str(rec), "--report-json", str(tmp_path / "report.json"), *extra],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return rec, json.loads((tmp_path / "report.json").read_text()), proc.stderr
