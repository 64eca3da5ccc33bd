"""Careless and hostile use of the kit: each misuse raises RigSimError naming the argument,
and nothing wrong reaches the daemon or the bus (against a real daemon; CAN on python-can's
virtual bus, so no interface is needed)."""

import gc
import os
import math

import can
import cantools
import numpy as np
import iceoryx2 as iox2
import pytest

import rigsim
from rigsim import payloads as p

from rigdaemon import REPO

FIRMWARE = REPO / "tests" / "data" / "firmware.toml"
FIRMWARE_DBC = REPO / "tests" / "data" / "firmware.dbc"


@pytest.mark.parametrize("name", ["a b", "", "x" * 65, "a/b", None, 7])
def test_an_invalid_instance_name_is_named(name):
    with pytest.raises(rigsim.RigSimError, match="invalid instance name"):
        rigsim.Rig(name)


def node_names():
    names = []
    for state in iox2.Node.list(iox2.ServiceType.Ipc, iox2.config.global_config()):
        details = state[0].details
        if details is not None:
            names.append(details.name.as_str())
    return names


def stats_after(rig, ticks):
    """The first statistics message whose tick count is past ``ticks``."""
    while True:
        s = rig.stats(timeout=5)
        assert s is not None, "no statistics from the daemon"
        if s["ticks"] > ticks:
            return s


def test_bad_arguments_are_refused_before_anything_is_sent(daemon):
    d = daemon(20)
    rig = rigsim.Rig(d.instance)
    cases = [
        (lambda: rig.set_speed(math.nan), "speed_m_s = nan: must be finite"),
        (lambda: rig.set_speed(math.inf), "speed_m_s = inf: must be finite"),
        (lambda: rig.set_speed(-1), "speed_m_s = -1: must be at least 0"),
        (lambda: rig.set_speed("2.5"), "speed_m_s = '2.5': a number is needed"),
        (lambda: rig.kick(math.nan), "y_m = nan"),
        (lambda: rig.kick(0.001, psi_rad=True), "psi_rad = True: a number is needed"),
        (lambda: rig.release(rotor="x"), "rotor = 'x'"),
        (lambda: rig.release(rotor="driven", rotor_rad_s=math.nan), "rotor_rad_s = nan"),
        (lambda: rig.command(99), "command kind 99"),
        (lambda: rig.ctl(b"status"), "words = b'status': the request is a str"),
        (lambda: rig.ctl(""), "an empty request"),
        (lambda: rig.ctl("status", timeout=math.nan), "timeout = nan"),
        (lambda: rig.stats(timeout="1"), "timeout = '1'"),
        (lambda: rig.batch(max_samples=0), "max_samples = 0"),
        (lambda: rig.samples(count=-1), "count = -1"),
        (lambda: rig.batch(max_samples=2.5), "max_samples = 2.5: a whole number"),
        (lambda: rig.command(True), "command kind True"),
    ]
    for call, message in cases:
        with pytest.raises(rigsim.RigSimError, match=message.replace("(", r"\(").replace(")", r"\)")):
            call()
    before = stats_after(rig, 0)
    # None of them reached the daemon; one command it rejects does (the counter works).
    assert before["commands_rejected_ipc"] == 0, before
    assert before["commands_applied"] == 0, before
    rig.command(p.SET_SPEED, 1e6)
    after = stats_after(rig, before["ticks"])
    assert after["commands_rejected_ipc"] == 1, after
    # The helpers learn what became of their command: no silent success.
    with pytest.raises(rigsim.RigSimError, match="rejected by the daemon at tick"):
        rig.set_speed(99)
    tick = rig.set_speed(np.float64(0.5))
    assert isinstance(tick, int) and tick > after["ticks"]
    assert rig.latest()["roller_setpoint_m_s"] == 0.5
    with pytest.raises(rigsim.RigSimError, match="refused by the rig at tick"):
        rig.kick(0.05)  # beyond the 4 mm lateral stop
    assert isinstance(rig.lock(), int)
    rig.close()
    d.finish()


def test_a_closed_rig_says_so_and_releases_its_node(daemon):
    d = daemon(20)
    rig = rigsim.Rig(d.instance)
    assert rig.ctl("status").ok
    mine = [n for n in node_names() if n.startswith("rig-probe-py-")]
    assert mine, node_names()
    rig.close()
    rig.close()  # twice is harmless
    gc.collect()
    assert not [n for n in node_names() if n in mine], node_names()
    for call in (rig.poll, lambda: rig.ctl("status"), rig.stats, rig.latest, rig.batch,
                 lambda: rig.set_speed(1.0), lambda: next(rig.samples())):
        with pytest.raises(rigsim.RigSimError, match="is closed"):
            call()
    d.finish()


def xor(data):
    x = 0
    for b in data:
        x ^= b
    return x


def test_can_misuse_is_refused_and_protection_never_guessed():
    listener = can.Bus(interface="virtual", channel="misuse", fd=True, receive_own_messages=False)
    # dbc= alone: no mapping says where MODE_CMD's counter and XOR are: refused, not guessed.
    alone = rigsim.CanRig("misuse", dbc=str(FIRMWARE_DBC), interface="virtual", fd=True)
    with pytest.raises(rigsim.RigSimError, match="no mapping says where its counter and checksum are"):
        alone.send("MODE_CMD", page=0, rotor_mode=1)
    assert alone.sent == 0
    alone.close()
    assert listener.recv(0.05) is None
    # With the daemon's config: the mapping's counter (seq) and XOR (chk).
    bus = rigsim.CanRig("misuse", config=str(FIRMWARE), interface="virtual", fd=True)
    db = cantools.database.load_file(str(FIRMWARE_DBC))
    seen = []
    for mode in (1, 2, 1):
        bus.send("MODE_CMD", page=0, rotor_mode=mode)
        m = listener.recv(1)
        assert m is not None
        data = bytes(m.data)
        assert data[7] == xor(data[:7]), data.hex()
        seen.append(db.decode_message("MODE_CMD", data)["seq"])
    assert [(b - a) % 16 for a, b in zip(seen, seen[1:])] == [1, 1], seen
    cases = [
        (lambda: bus.send("DRIVE_CMD", speed_set=1e9), "DRIVE_CMD: cannot encode"),
        (lambda: bus.send("NOPE"), "the DBC has no message 'NOPE'"),
        (lambda: bus.send("WHEELSET_STATE"), "does not receive it"),
        (lambda: bus.send("MODE_CMD", rotor_mode=1), "give its page, page=N"),
        (lambda: bus.send("MODE_CMD", page=0, reset_key=90), "reset_key is not on page page=0"),
        (lambda: bus.send("DRIVE_CMD", speed_sets=1), "has no signal"),
    ]
    for call, message in cases:
        with pytest.raises(rigsim.RigSimError, match=message):
            call()
    bus.close()
    rig = rigsim.CanRig("misuse", config=str(REPO / "config" / "rig.toml"), interface="virtual")
    for call, message in [
        (lambda: rig.gimbal(True, rotor="x"), "rotor = 'x'"),
        (lambda: rig.set_speed(math.nan), "speed_m_s = nan"),
        (lambda: rig.kick("1"), "y_m = '1'"),
    ]:
        with pytest.raises(rigsim.RigSimError, match=message):
            call()
    assert rig.sent == 0
    rig.close()
    with pytest.raises(rigsim.RigSimError, match="config = 3"):
        rigsim.CanRig("misuse", config=3, interface="virtual")
    with pytest.raises(rigsim.RigSimError, match="cannot read"):
        rigsim.CanRig("misuse", config="/nonexistent/rig.toml", interface="virtual")
    listener.shutdown()


def test_a_rig_can_wait_for_its_daemon():
    import threading
    import time as t

    start = t.monotonic()
    with pytest.raises(rigsim.RigSimError, match="no rig-sim daemon with instance `nobody-waits`"):
        rigsim.Rig("nobody-waits", timeout=0.3)
    assert t.monotonic() - start >= 0.3
    # The daemon comes up while the Rig waits for it.
    box = {}
    name = f"py-waits-{os.getpid()}"
    waiter = threading.Thread(target=lambda: box.setdefault("rig", rigsim.Rig(name, timeout=30)))
    waiter.start()
    from rigdaemon import Daemon
    d = Daemon(name, 10)
    waiter.join(timeout=60)
    assert "rig" in box
    assert box["rig"].latest() is not None
    box["rig"].close()
    d.finish()
