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
from .ipc import number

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


#: The mapping the daemon uses with rig.dbc (its built-in `[can] map`), beside rig.dbc.
DEFAULT_MAP = "rig-map.toml"


def _load_toml(path):
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as e:
        raise RigSimError(f"cannot read {path}: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise RigSimError(f"{path}: {e}") from None


def _protection(mapping):
    """Per received message of a mapping: its counter signal and its checksum (signal,
    function)."""
    out = {}
    for name, entries in mapping.get("receive", {}).items():
        counter, checksum = None, None
        for signal, entry in entries.items():
            q = entry if isinstance(entry, str) else entry.get("quantity") if isinstance(entry, dict) else None
            if q == "counter":
                counter = signal
            elif q in CHECKSUMS:
                checksum = (signal, CHECKSUMS[q])
            elif isinstance(q, str) and q.startswith("checksum."):
                raise RigSimError(f"[receive.{name}] {signal}: checksum {q!r} is not one this kit computes")
        out[name] = (counter, checksum)
    return out


def _mapping_of(config, dbc_path):
    """The mapping a daemon config uses: its `[can] map` (a file relative to the config, or
    inline), else, with rig.dbc, the rig-map.toml beside it."""
    c = _load_toml(config).get("can", {})
    source = c.get("map")
    if isinstance(source, str):
        return _load_toml(os.path.join(os.path.dirname(os.path.abspath(config)), source))
    if isinstance(source, dict):
        return source
    if c.get("dbc") is None:
        beside = os.path.join(os.path.dirname(dbc_path), DEFAULT_MAP)
        if os.path.exists(beside):
            return _load_toml(beside)
    return None


def _dbc_of(config):
    """The DBC path a daemon config names, relative to the config file."""
    c = _load_toml(config)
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

    ``interface`` is python-can's: "socketcan" (the default), or "virtual" for an in-process
    bus without any CAN hardware (encoding and decoding work the same).

    ``frames()`` yields each frame as a dict: ``name``, ``id``, ``timestamp`` and every
    signal's value (scaled, in the DBC's units). The command methods encode from the DBC
    and set each message's rolling counter to its next value (the daemon rejects a
    repeated one as stale) and its checksum (CRC-8 SAE J1850 or XOR over the other bytes),
    where the daemon's mapping places them: the config's `[can] map`, rig-map.toml beside
    rig.dbc, or ``map=`` (a mapping TOML) with ``dbc=``. A message whose protection no
    mapping gives (``dbc=`` alone) is refused rather than sent with a guessed counter.
    """

    def __init__(self, iface=None, config=None, dbc=None, fd=False, map=None, interface="socketcan"):
        if config is None and dbc is None:
            config = "config/rig.toml"
        for name, value in (("iface", iface), ("config", config), ("dbc", dbc), ("map", map)):
            if value is not None and not isinstance(value, (str, os.PathLike)):
                raise RigSimError(f"{name} = {value!r}: a path or name (str) is needed")
        if dbc is None:
            path, configured_iface = _dbc_of(config)
        else:
            path, configured_iface = os.fspath(dbc), None
        # Counters and checksums as the daemon's mapping places them.
        if map is not None:
            mapping = _load_toml(map)
        elif config is not None:
            mapping = _mapping_of(config, path)
        else:
            mapping = None
        self._protection = None if mapping is None else _protection(mapping)
        try:
            self.db = cantools.database.load_file(path)
        except (OSError, cantools.database.UnsupportedDatabaseFormatError) as e:
            raise RigSimError(f"cannot load the DBC {path}: {e}") from None
        self.iface = iface or configured_iface or "vcan0"
        try:
            self.bus = can.Bus(interface=interface, channel=self.iface, fd=fd)
        except (OSError, can.CanError, ValueError, ImportError, NotImplementedError) as e:
            raise RigSimError(f"cannot open CAN interface {self.iface} ({interface}): {e}") from None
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
            raise RigSimError(
                f"{message}: no mapping says where its counter and checksum are (dbc= alone): "
                "pass config= (the daemon's config, its [can] map) or map= (the mapping TOML)"
            )
        if message not in self._protection:
            raise RigSimError(
                f"{message}: the daemon's mapping does not receive it ([receive.{message}] is "
                f"not in it), so it would be rejected: one of {', '.join(sorted(self._protection))}"
            )
        counter_name, checksum = self._protection[message]
        switch = next((s for s in m.signals if s.is_multiplexer), None)
        if switch is not None and switch.name not in signals:
            raise RigSimError(f"{message} is multiplexed: give its page, {switch.name}=N")
        page = None if switch is None else signals[switch.name]
        values = {}
        for s in m.signals:
            if s.multiplexer_ids is not None and page not in s.multiplexer_ids:
                if s.name in signals:
                    raise RigSimError(f"{message}.{s.name} is not on page {switch.name}={page}")
                continue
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
        try:
            data = bytearray(m.encode(values, strict=True))
        except (cantools.database.EncodeError, ValueError, TypeError, KeyError) as e:
            raise RigSimError(f"{message}: cannot encode {values}: {e}") from None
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
        return self.send("SPEED_CMD", speed_setpoint=number("speed_m_s", speed_m_s, 0))

    def gimbal(self, locked, rotor="passive", rotor_rad_s=0.0):
        modes = {"passive": 0, "driven": 1}
        if not isinstance(rotor, str) or rotor not in modes:
            raise RigSimError(f"rotor = {rotor!r}: 'passive' or 'driven'")
        mode = modes[rotor]
        if locked not in (True, False, 0, 1) or isinstance(locked, str):
            raise RigSimError(f"locked = {locked!r}: True or False")
        return self.send("GIMBAL_CMD", clamp=int(bool(locked)), rotor_mode=mode,
                         rotor_speed=number("rotor_rad_s", rotor_rad_s))

    def kick(self, y_m, psi_rad=0.0):
        return self.send("KICK_CMD", kick_y=number("y_m", y_m), kick_psi=number("psi_rad", psi_rad))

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
