"""examples/daq.py end to end against a daemon, its output checked."""

import csv

import numpy as np
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "daq.py"
KICK_M = 0.001


def test_daq_example_runs_the_staircase(daemon, tmp_path):
    # Passive rotor, n = 6: hunting from about 3.05 m/s (the paper's table, and an
    # independent eigenvalue check in tools/crosscheck_critical.py).
    d = daemon(20)
    out = tmp_path / "daq.csv"
    run = subprocess.run(
        [sys.executable, str(EXAMPLE), "--instance", d.instance, "--csv", str(out), "--stairs", "2.0,2.5,3.5,4.0", "--kick-m", str(KICK_M)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    assert lines[0].split() == ["speed", "m/s", "samples", "laser", "rms", "mm", "peak", "mm"]
    rows = [line.split() for line in lines[1:5]]
    speeds = [float(r[0]) for r in rows]
    assert speeds == [2.0, 2.5, 3.5, 4.0]
    peaks_mm = [float(r[3]) for r in rows]
    rms_mm = [float(r[2]) for r in rows]
    assert all(int(r[1]) == 1000 for r in rows), rows
    # Below the critical speed the kick has decayed by the stair's second half; above, grown.
    assert peaks_mm[0] < KICK_M * 1e3 and peaks_mm[1] < KICK_M * 1e3, rows
    assert peaks_mm[2] > KICK_M * 1e3 and peaks_mm[3] > peaks_mm[2], rows
    assert lines[-1].startswith("samples ") and ", gaps 0," in lines[-1]
    # The CSV holds every sample it saw, contiguous, with the setpoints of the stairs.
    with open(out) as f:
        logged = list(csv.DictReader(f))
    seqs = [int(r["sequence"]) for r in logged]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert {float(r["roller_setpoint_m_s"]) for r in logged} >= {2.0, 2.5, 3.5, 4.0}
    # The RMS printed per stair, recomputed from the CSV: the 1000 samples that precede each
    # stair's last logged sample (its second half), numpy's own RMS.
    for v, printed in zip(speeds, rms_mm):
        ys = np.array([float(r["laser_y_m"]) for r in logged if float(r["roller_setpoint_m_s"]) == v])
        tail = ys[-1000:]
        assert abs(np.sqrt(np.mean(tail**2)) * 1e3 - printed) <= 0.02 * printed + 1e-3, (v, printed)
    d.finish()
