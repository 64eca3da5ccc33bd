#!/usr/bin/env python3
"""Frames by python cantools, the oracle of tests/dbc_corners.rs (JSON on stdout).

  cantools_frames.py decode DBC MESSAGE HEX      cantools' decoding of one frame, raw
                                                 integers exact (scaling=False) and scaled
  cantools_frames.py commands DBC COUNT SEED     command frames of the firmware DBC (DRIVE_CMD,
                                                 MODE_CMD, KICK_FD) with random values, rolling
                                                 counters and checksums (CRC-8 SAE J1850, XOR:
                                                 the client kit's plain Python from the
                                                 published algorithms), and cantools' decoding
  cantools_frames.py int64 COUNT SEED            random 64-bit integers encoded by cantools into
                                                 an unsigned and a signed 64-bit signal
"""
import json
import os
import random
import sys

import cantools

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "clients", "python"))
from rigsim.can import crc8_sae_j1850, xor8  # noqa: E402


def decode(path, name, hexdata):
    m = cantools.database.load_file(path).get_message_by_name(name)
    data = bytes.fromhex(hexdata)
    raw = m.decode(data, decode_choices=False, scaling=False)
    scaled = m.decode(data, decode_choices=False, scaling=True)
    # Raw integers as strings: JSON readers may hold numbers as doubles.
    return {"raw": {k: str(v) for k, v in raw.items()},
            "scaled": {k: float(v) for k, v in scaled.items()}}


def protect(m, data, counter_name, count, check_name, check):
    """Writes the counter `count` and then the checksum over the other bytes."""
    values = m.decode(data, decode_choices=False, scaling=False)
    values[counter_name] = count
    data = bytearray(m.encode(values, scaling=False, strict=False))
    sig = m.get_signal_by_name(check_name)
    byte = sig.start // 8
    data[byte] = check(bytes(data[:byte] + data[byte + 1:]))
    return bytes(data)


def commands(path, count, seed):
    db = cantools.database.load_file(path)
    rng = random.Random(seed)
    out = []
    counters = {"DRIVE_CMD": 0, "MODE_CMD": 0, "KICK_FD": 0}
    for i in range(count):
        name = ["DRIVE_CMD", "MODE_CMD", "KICK_FD"][i % 3]
        m = db.get_message_by_name(name)
        if name == "DRIVE_CMD":
            values = {"speed_set": rng.uniform(0, 21.5), "clamp": rng.randint(0, 1),
                      "rotor_rpm": rng.uniform(-1500, 1500), "alive": 0, "crc": 0}
            data = m.encode(values, scaling=True, strict=True)
            data = protect(m, data, "alive", counters[name] % 16, "crc", crc8_sae_j1850)
        elif name == "MODE_CMD":
            page = rng.randint(0, 1)
            values = {"page": page, "seq": 0, "chk": 0}
            if page == 0:
                values["rotor_mode"] = rng.choice([1, 2])
            else:
                values["reset_key"] = 90
            data = m.encode(values, scaling=True, strict=True)
            data = protect(m, data, "seq", counters[name] % 16, "chk", xor8)
        else:
            values = {"kick_y_um": rng.randint(-5000, 5000), "kick_psi": rng.uniform(-20, 20),
                      "alive": 0, "crc": 0}
            data = m.encode(values, scaling=True, strict=True)
            data = protect(m, data, "alive", counters[name] % 256, "crc", crc8_sae_j1850)
        counters[name] += 1
        decoded = m.decode(data, decode_choices=False, scaling=True)
        out.append({"name": name, "id": m.frame_id, "fd": m.is_fd, "data": data.hex(),
                    "values": {k: float(v) for k, v in decoded.items()}})
    return out


INT64_DBC = """VERSION ""
NS_ :
BS_:
BU_: A
BO_ 2147483905 WIDE: 16 A
 SG_ u : 0|64@1+ (1,0) [0|0] "" A
 SG_ s : 71|64@0- (1,0) [0|0] "" A
"""


def int64(count, seed):
    db = cantools.database.load_string(INT64_DBC, database_format="dbc")
    m = db.get_message_by_name("WIDE")
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        u = rng.getrandbits(64)
        s = rng.getrandbits(64) - (1 << 63)
        data = m.encode({"u": u, "s": s}, scaling=False, strict=False)
        back = m.decode(data, scaling=False)
        assert back["u"] == u and back["s"] == s
        out.append({"u": str(u), "s": str(s), "data": data.hex()})
    return out


def main():
    mode = sys.argv[1]
    if mode == "decode":
        result = decode(sys.argv[2], sys.argv[3], sys.argv[4])
    elif mode == "commands":
        result = commands(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    elif mode == "int64":
        result = int64(int(sys.argv[2]), int(sys.argv[3]))
    else:
        sys.exit(f"unknown mode {mode!r}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
