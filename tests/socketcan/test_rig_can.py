"""rigsim.testing's rig_can fixture on a real vcan0 (run by tests/socketcan/clients.sh in
the SocketCAN suite): a held rig on the bus, a CAN device under test beside it. The frames of
a step (handed to the CAN thread before the step is answered; read here with a timeout)
decoded by cantools from the daemon's DBC, each equal to its tick's sample;
a command frame the device sends while the rig is held acts at exactly the next tick."""

import time
from pathlib import Path

import cantools
import pytest

DBC = cantools.database.load_file(str(Path(__file__).resolve().parents[2] / "config" / "rig.dbc"))


def laser_frames(bus, count, timeout=5.0):
    """The LASER frames read from the bus until ``count`` of them came (or the timeout)."""
    laser = DBC.get_message_by_name("LASER")
    got, deadline = [], time.monotonic() + timeout
    while len(got) < count and time.monotonic() < deadline:
        m = bus.recv(0.1)
        if m is not None and m.arbitration_id == laser.frame_id:
            got.append(laser.decode(m.data))
    return got


@pytest.mark.rig(can="vcan0", speed=2.0, kick_y=0.001)
def test_a_can_device_beside_a_held_rig(rig_can):
    import can
    rig, bus = rig_can
    samples = rig.step(20)
    frames = laser_frames(bus, 20)
    assert len(frames) == 20, f"{len(frames)} LASER frames for 20 ticks"
    for f, s in zip(frames, samples):
        assert f["tick"] == s["sequence"] % 4096
        assert abs(f["laser_y"] - s["laser_y_m"]) <= 1e-7
    # The device commands 3.25 m/s while the rig is held: it acts at tick 21.
    cmd = DBC.get_message_by_name("SPEED_CMD")
    before = rig.can_received()
    bus.send(can.Message(arbitration_id=cmd.frame_id, is_extended_id=False,
                         data=cmd.encode({"speed_setpoint": 3.25, "counter": 1})))
    rig.wait_can_received(before + 1)
    nxt = rig.step(1)
    assert nxt["roller_setpoint_m_s"][0] == pytest.approx(3.25, abs=1e-9)
    assert samples["roller_setpoint_m_s"][-1] == 2.0
