#!/usr/bin/env python3
"""AUTOSAR E2E Profiles 1, 2 and 5, written here from the profiles' published specification
(not from rig-sim's code), and cross-checked against the `autosar-e2e` package (PyPI, module
`e2e`) when it is installed: the oracle of tests/e2e.rs.

  e2e_oracle.py protect PROFILE CONFIG COUNTER HEX      the frame protected: counter, CRC
  e2e_oracle.py check PROFILE CONFIG HEX                 "ok" or "bad" (CRC and Data ID nibble)
  e2e_oracle.py frames COUNT SEED                        random protected frames, one JSON list

PROFILE: p01, p02 or p05. CONFIG: p01 `DATAID:MODE` (MODE both, alt, low, nibble); p02 the
16 Data IDs as 32 hex digits; p05 `DATAID:OFFSET`. Data IDs in hex.

The layouts are the standard ones: Profile 1 and 2 put the CRC in byte 0 and the counter in
the low nibble of byte 1 (Profile 1's nibble mode puts the Data ID's high nibble in byte 1's
high nibble); Profile 5 puts the CRC, low byte first, at OFFSET and the counter after it.
The CRCs, bit by bit from their parameters:
  Profile 1: CRC-8 SAE J1850, polynomial 0x1D, computed as the profile chains the AUTOSAR
             routine: start 0x00, no final XOR, over the Data ID bytes the mode names and the
             frame's bytes 1..n.
  Profile 2: CRC-8H2F, polynomial 0x2F, start 0xFF, final XOR 0xFF, over bytes 1..n and then
             the Data ID the counter picks from the list.
  Profile 5: CRC-16 CCITT-FALSE, polynomial 0x1021, start 0xFFFF, no final XOR, over the bytes
             other than the CRC's two and then the Data ID, low byte first.
"""
import json
import random
import sys


def crc(data, width, poly, init, xorout):
    top, mask, r = 1 << (width - 1), (1 << width) - 1, init
    for b in data:
        r ^= b << (width - 8)
        for _ in range(8):
            r = ((r << 1) ^ poly) & mask if r & top else (r << 1) & mask
    return r ^ xorout


def parse(profile, config):
    if profile == "p01":
        data_id, mode = config.split(":")
        return {"data_id": int(data_id, 16), "mode": mode}
    if profile == "p02":
        return {"data_ids": bytes.fromhex(config)}
    data_id, offset = config.split(":")
    return {"data_id": int(data_id, 16), "offset": int(offset)}


def counter_of(profile, c, data):
    return data[1] & 0x0F if profile in ("p01", "p02") else data[c["offset"] + 2]


def crc_of(profile, c, data):
    n = counter_of(profile, c, data)
    if profile == "p01":
        low, high = c["data_id"] & 0xFF, c["data_id"] >> 8
        ids = {"both": [low, high], "alt": [low] if n % 2 == 0 else [high], "low": [low],
               "nibble": [low, 0]}[c["mode"]]
        return crc(bytes(ids) + bytes(data[1:]), 8, 0x1D, 0x00, 0x00)
    if profile == "p02":
        return crc(bytes(data[1:]) + bytes([c["data_ids"][n]]), 8, 0x2F, 0xFF, 0xFF)
    o = c["offset"]
    return crc(bytes(data[:o]) + bytes(data[o + 2:]) + c["data_id"].to_bytes(2, "little"),
               16, 0x1021, 0xFFFF, 0x0000)


def protect(profile, c, counter, data):
    data = bytearray(data)
    if profile == "p01":
        counter %= 15
        high = ((c["data_id"] >> 8) & 0x0F) << 4 if c["mode"] == "nibble" else data[1] & 0xF0
        data[1] = high | counter
        data[0] = crc_of(profile, c, data)
    elif profile == "p02":
        data[1] = (data[1] & 0xF0) | (counter % 16)
        data[0] = crc_of(profile, c, data)
    else:
        o = c["offset"]
        data[o + 2] = counter % 256
        data[o:o + 2] = crc_of(profile, c, data).to_bytes(2, "little")
    cross_check(profile, c, counter, data)
    return bytes(data)


def check(profile, c, data):
    if profile == "p01" and c["mode"] == "nibble" and data[1] >> 4 != (c["data_id"] >> 8) & 0x0F:
        return False
    if profile in ("p01", "p02"):
        return data[0] == crc_of(profile, c, data)
    o = c["offset"]
    return int.from_bytes(data[o:o + 2], "little") == crc_of(profile, c, data)


def cross_check(profile, c, counter, data):
    """The same frame by autosar-e2e, when installed: protect a copy with the counter one
    below (its protect increments it) and compare byte for byte."""
    try:
        import e2e.p01
        import e2e.p02
        import e2e.p05
    except ImportError:
        return
    other = bytearray(data)
    if profile == "p01":
        modes = {"both": e2e.p01.E2E_P01_DATAID_BOTH, "alt": e2e.p01.E2E_P01_DATAID_ALT,
                 "low": e2e.p01.E2E_P01_DATAID_LOW, "nibble": e2e.p01.E2E_P01_DATAID_NIBBLE}
        e2e.p01.e2e_p01_protect(other, c["data_id"], data_id_mode=modes[c["mode"]],
                                increment_counter=False)
    elif profile == "p02":
        e2e.p02.e2e_p02_protect(other, c["data_ids"], increment_counter=False)
    else:
        e2e.p05.e2e_p05_protect(other, c["data_id"], offset=c["offset"], increment_counter=False)
    assert bytes(other) == bytes(data), f"autosar-e2e disagrees: {other.hex()} vs {data.hex()}"


def frames(count, seed):
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        profile = rng.choice(["p01", "p02", "p05"])
        if profile == "p01":
            mode = rng.choice(["both", "alt", "low", "nibble"])
            data_id = rng.randrange(0x100) if mode == "low" else rng.randrange(0x10000)
            if mode == "nibble":
                data_id &= 0x0FFF
            config = f"{data_id:04X}:{mode}"
        elif profile == "p02":
            config = bytes(rng.randrange(256) for _ in range(16)).hex().upper()
        else:
            config = f"{rng.randrange(0x10000):04X}:{rng.randrange(0, 5)}"
        c = parse(profile, config)
        length = rng.choice([8, 12, 16, 32, 64]) if profile == "p05" else rng.randrange(2, 9)
        length = max(length, c.get("offset", 0) + 3)
        data = bytes(rng.randrange(256) for _ in range(length))
        counter = rng.randrange(256)
        out.append({"profile": profile, "config": config, "counter": counter,
                    "data": data.hex().upper(), "protected": protect(profile, c, counter, data).hex().upper()})
    return out


def main():
    cmd = sys.argv[1]
    if cmd == "protect":
        profile, config, counter, data = sys.argv[2:6]
        print(protect(profile, parse(profile, config), int(counter), bytes.fromhex(data)).hex().upper())
    elif cmd == "check":
        profile, config, data = sys.argv[2:5]
        print("ok" if check(profile, parse(profile, config), bytes.fromhex(data)) else "bad")
    elif cmd == "frames":
        print(json.dumps(frames(int(sys.argv[2]), int(sys.argv[3]))))
    else:
        sys.exit(f"unknown command {cmd!r}")


if __name__ == "__main__":
    main()
