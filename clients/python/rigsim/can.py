"""The daemon's CAN side, from Python: its frames on a SocketCAN interface, decoded with its
DBC, and command frames encoded from the same DBC with each message's rolling counter."""

import os
import random
import time

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

import can
import cantools

from .errors import RigSimError

#: The DBC the daemon uses unless its config names another (`[can] dbc`).
DEFAULT_DBC = "rig.dbc"


def crc8_sae_j1850(data):
    """CRC-8 SAE J1850: polynomial 0x1D, initial value and final XOR 0xFF (check: 0x4B)."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def xor8(data):
    """The XOR of the bytes."""
    x = 0
    for b in data:
        x ^= b
    return x


CHECKSUMS = {"checksum.crc8-sae-j1850": crc8_sae_j1850, "checksum.xor": xor8}


def _protection_of(config):
    """Per received message of the config's mapping: its counter signal and its checksum
    (signal, function). Without a mapping: rig.dbc's `counter` signals, no checksum."""
    if config is None:
        return None
    with open(config, "rb") as f:
        c = tomllib.load(f)
    source = c.get("can", {}).get("map")
    if source is None:
        return None
    if isinstance(source, str):
        with open(os.path.join(os.path.dirname(os.path.abspath(config)), source), "rb") as f:
            source = tomllib.load(f)
    out = {}
    for name, entries in source.get("receive", {}).items():
        counter, checksum = None, None
        for signal, entry in entries.items():
            q = entry if isinstance(entry, str) else entry.get("quantity") if isinstance(entry, dict) else None
            if q == "counter":
                counter = signal
            elif q in CHECKSUMS:
                checksum = (signal, CHECKSUMS[q])
        out[name] = (counter, checksum)
    return out


def _dbc_of(config):
    """The DBC path a daemon config names, relative to the config file."""
    with open(config, "rb") as f:
        try:
            c = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise RigSimError(f"{config}: {e}") from None
    here = os.path.dirname(os.path.abspath(config))
    name = c.get("can", {}).get("dbc")
    if name is not None:
        return os.path.join(here, name), c.get("can", {}).get("interface")
    # Today's daemon speaks config/rig.dbc: beside its config, or the repository's.
    for candidate in (os.path.join(here, DEFAULT_DBC), os.path.join(here, "..", "..", "config", DEFAULT_DBC)):
        if os.path.exists(candidate):
            return os.path.normpath(candidate), c.get("can", {}).get("interface")
    raise RigSimError(f"{config}: no {DEFAULT_DBC} beside it; pass dbc=PATH")


class CanRig:
    """A python-can bus on ``iface`` and the cantools database of the daemon's config.

    ``frames()`` yields each frame as a dict: ``name``, ``id``, ``timestamp`` and every
    signal's value (scaled, in the DBC's units). The command methods encode from the DBC
    and set each message's rolling counter to its next value (the daemon rejects a
    repeated one as stale) and its checksum (CRC-8 SAE J1850 or XOR over the other bytes),
    where the config's mapping (`[can] map`) places them; without a mapping, rig.dbc's
    `counter` signals. A DBC with checksum signals and no mapping is refused rather than
    sent wrong.
    """

    def __init__(self, iface=None, config="config/rig.toml", dbc=None, fd=False):
        path, configured_iface = _dbc_of(config) if dbc is None else (dbc, None)
        # Counters and checksums as the daemon's mapping places them (its `[can] map`).
        self._protection = _protection_of(config) if dbc is None else None
        try:
            self.db = cantools.database.load_file(path)
        except (OSError, cantools.database.UnsupportedDatabaseFormatError) as e:
            raise RigSimError(f"cannot load the DBC {path}: {e}") from None
        self.iface = iface or configured_iface or "vcan0"
        try:
            self.bus = can.Bus(interface="socketcan", channel=self.iface, fd=fd)
        except (OSError, can.CanError) as e:
            raise RigSimError(f"cannot open CAN interface {self.iface}: {e}") from None
        # Each message's rolling counter starts at a random value: the daemon rejects a
        # counter equal to the last one it saw of that ID, which may be another client's.
        self._counters = {m.frame_id: random.randrange(1 << 16) for m in self.db.messages}
        self.sent = 0
        self.received = 0
        self.unknown = 0
        self.undecodable = 0
        self.last_error = None

    # -- receiving -----------------------------------------------------------------------

    def decode(self, msg):
        """A python-can message as a dict, or None when its ID is not in the DBC (counted in
        ``unknown``) or its data do not decode (counted in ``undecodable``, the reason in
        ``last_error``)."""
        try:
            m = self.db.get_message_by_frame_id(msg.arbitration_id)
        except KeyError:
            self.unknown += 1
            return None
        try:
            values = m.decode(msg.data, decode_choices=False)
        except (cantools.database.DecodeError, ValueError) as e:
            self.undecodable += 1
            self.last_error = f"{m.name} ({msg.arbitration_id:#x}, {len(msg.data)} bytes): {e}"
            return None
        return {"name": m.name, "id": msg.arbitration_id, "timestamp": msg.timestamp, **values}

    def frames(self, timeout=2.0, count=None, names=None):
        """Decoded frames as they arrive (only the DBC messages in ``names``, if given);
        ends after ``count`` frames or when none came for ``timeout`` seconds."""
        taken = 0
        while count is None or taken < count:
            msg = self.bus.recv(timeout)
            if msg is None:
                return
            d = self.decode(msg)
            if d is None:
                continue
            self.received += 1
            if names is not None and d["name"] not in names:
                continue
            taken += 1
            yield d

    # -- sending -------------------------------------------------------------------------

    def send(self, message, **signals):
        """Encodes ``message`` (a DBC message name) with ``signals`` and the next rolling
        counter, and sends it. Signals left out take 0 (or their DBC minimum)."""
        try:
            m = self.db.get_message_by_name(message)
        except KeyError:
            raise RigSimError(f"the DBC has no message {message!r}") from None
        if self._protection is None:
            counter_name, checksum = "counter", None
            if any(s.name in ("crc", "checksum") for s in m.signals):
                raise RigSimError(f"{message}: a checksum signal, and no mapping says which: "
                                  "pass the daemon's config (its [can] map)")
        else:
            counter_name, checksum = self._protection.get(message, (None, None))
        values = {}
        for s in m.signals:
            if s.name == counter_name:
                width = s.length
                n = (self._counters.get(m.frame_id, -1) + 1) % (1 << width)
                self._counters[m.frame_id] = n
                values[s.name] = n
            elif checksum is not None and s.name == checksum[0]:
                values[s.name] = 0
            elif s.name in signals:
                values[s.name] = signals.pop(s.name)
            else:
                values[s.name] = s.minimum if s.minimum is not None and s.minimum > 0 else 0
        if signals:
            raise RigSimError(f"{message} has no signal(s) {', '.join(sorted(signals))}")
        data = bytearray(m.encode(values, strict=True))
        if checksum is not None:
            byte = m.get_signal_by_name(checksum[0]).start // 8
            data[byte] = checksum[1](bytes(data[:byte] + data[byte + 1:]))
        data = bytes(data)
        self.bus.send(
            can.Message(
                arbitration_id=m.frame_id,
                is_extended_id=m.is_extended_frame,
                is_fd=m.is_fd,
                data=data,
            )
        )
        self.sent += 1
        return data

    def set_speed(self, speed_m_s):
        return self.send("SPEED_CMD", speed_setpoint=speed_m_s)

    def gimbal(self, locked, rotor="passive", rotor_rad_s=0.0):
        mode = {"passive": 0, "driven": 1}[rotor]
        return self.send("GIMBAL_CMD", clamp=int(bool(locked)), rotor_mode=mode, rotor_speed=rotor_rad_s)

    def kick(self, y_m, psi_rad=0.0):
        return self.send("KICK_CMD", kick_y=y_m, kick_psi=psi_rad)

    def reset(self):
        return self.send("RESET_CMD", confirm=0xA5)

    def close(self):
        self.bus.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def wait_for(rig, predicate, timeout=5.0):
    """Reads decoded frames until ``predicate(frame)`` holds; the frame, or None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for f in rig.frames(timeout=max(0.01, deadline - time.monotonic()), count=1):
            if predicate(f):
                return f
    return None
