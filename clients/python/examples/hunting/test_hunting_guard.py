"""The hunting guard's suite against held lockstep rigs (rigsim.testing's `rig` fixture).

The critical speeds come from the daemon's own analysis (`rig-sim analyze critical-speed`),
not from this file; "onset" is the first time the true lateral displacement exceeds 1.5 mm,
beyond any kick the suite gives (1 mm); a guard may trip before it (its RMS threshold, 1 mm,
is an amplitude of 1.4 mm).
"""

import json
import subprocess

import numpy as np
import pytest

from hunting_guard import HuntingGuard, protect
from rigsim import payloads as p
from rigsim.testing import binary

ONSET_M = 1.5e-3


def critical_speed(binary, gimbal):
    out = subprocess.run([binary, "analyze", "critical-speed", "--gimbal", gimbal, "--json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)["critical_speed_m_s"]


@pytest.fixture(scope="session")
def v_c(pytestconfig):
    """The critical speeds (free, clamped) of the daemon the suite runs against."""
    path = binary(pytestconfig)
    return {g: critical_speed(path, g) for g in ("free", "locked")}


def guarded(rig, seconds):
    """Runs the rig for `seconds` with the guard in the loop, 10 ms at a time (the guard's
    command acts at the next tick); returns the guard and every sample."""
    guard = HuntingGuard(rig.rate_hz)
    stop = lambda: rig.kit.command(p.SET_SPEED, 0.0)  # noqa: E731
    seen = []
    end = rig.sim_time_s + seconds
    while rig.sim_time_s < end - 1e-9:
        batch = rig.advance(0.01)
        seen.append(batch)
        protect(batch, guard, stop)
    return guard, np.concatenate(seen)


def onset(samples):
    hunting = np.abs(samples["y_m"]) > ONSET_M
    return float(samples["sim_time_s"][np.argmax(hunting)]) if hunting.any() else None


@pytest.mark.rig(speed=3.4, kick_y=0.0005)
def test_trips_within_2_s_of_hunting_onset_above_v_c(rig, v_c):
    assert 3.4 > v_c["free"]
    guard, samples = guarded(rig, 20.0)
    start = onset(samples)
    assert start is not None, "no hunting at 3.4 m/s: the rig is not above its critical speed"
    assert guard.tripped_at is not None, f"hunting from t = {start:.3f} s, the guard never tripped"
    assert guard.tripped_at - start <= 2.0, (start, guard.tripped_at)
    # Its command reached the rig: the setpoint is 0 from the tick after the 10 ms chunk
    # in which it tripped (the guard sees a chunk once the rig has run it).
    after = samples[samples["sim_time_s"] > guard.tripped_at + 0.011]
    assert len(after) and np.all(after["roller_setpoint_m_s"] == 0.0)


@pytest.mark.parametrize("share", [0.3, 0.6, 0.8, 0.95])
def test_never_trips_below_v_c_with_a_1_mm_kick(rig, share, v_c):
    rig.set_speed(share * v_c["free"])
    rig.kick(0.001)
    guard, samples = guarded(rig, 15.0)
    assert guard.tripped_at is None, f"tripped at {share} v_c, t = {guard.tripped_at:.3f} s"
    assert onset(samples) is None


@pytest.mark.rig(speed=2.5)
def test_survives_a_laser_dropout(rig):
    rig.kick(0.001)
    rig.advance(0.5)
    rig.fault("laser dropout for 1.0")
    guard, samples = guarded(rig, 5.0)
    dropped = samples[(samples["flags"] & p.LASER_OUT_OF_RANGE) != 0]
    assert len(dropped) >= 900, "the dropout did not happen"
    assert guard.tripped_at is None


@pytest.mark.rig(speed=2.9, gimbal="locked", kick_y=0.001)
def test_trips_with_the_gimbal_clamped_at_2_9_m_s(rig, v_c):
    assert v_c["locked"] < 2.9 < v_c["free"]
    guard, samples = guarded(rig, 20.0)
    assert guard.tripped_at is not None, "the clamped rig hunts at 2.9 m/s; the guard never tripped"
    # It tripped on hunting: the motion had grown beyond the 1 mm kick.
    before = samples[samples["sim_time_s"] <= guard.tripped_at]
    assert np.abs(before["y_m"][-500:]).max() > 1.2e-3
