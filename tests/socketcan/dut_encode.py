"""Command frames of the firmware-style test DBC (tests/data/firmware.dbc) for cansend, encoded
by cantools, with their rolling counters and checksums (CRC-8 SAE J1850 bit by bit and XOR, from
the client kit's rigsim.can: plain Python), the way the device's firmware would: independent of rig-sim's encoder. One frame
per argument, one per line; `#fd` frames come out in cansend's CAN FD form `ID##<flags><data>`.
    python3 tests/socketcan/dut_encode.py "DRIVE_CMD speed_set=5.4 clamp=1 rotor_rpm=0 alive=1" ...
A trailing `!crc` makes the checksum wrong on purpose; `len=N` cuts the payload to N bytes;
`classic` sends a CAN FD message as a classic 8-byte frame; `byte0=N` overwrites byte 0 (the
multiplexor of MODE_CMD: a page cantools would refuse) before the checksum."""
import sys

import cantools
from rigsim.can import crc8_sae_j1850, xor8

CHECKSUMS = {"DRIVE_CMD": ("crc", "crc8"), "MODE_CMD": ("chk", "xor"), "KICK_FD": ("crc", "crc8")}


def frame(db, spec):
    name, *words = spec.split()
    msg = db.get_message_by_name(name)
    flags = {w for w in words if "=" not in w}
    special = ("len=", "byte0=")
    values = {k: float(v) for k, v in (w.split("=") for w in words if "=" in w and not w.startswith(special))}
    cut = [int(w[4:]) for w in words if w.startswith("len=")]
    byte0 = [int(w[6:]) for w in words if w.startswith("byte0=")]
    signal, kind = CHECKSUMS[name]
    values[signal] = 0
    # Every signal of the multiplexor's page, the rest 0 (cantools wants them all).
    data = bytearray(msg.encode(values, strict=False, padding=False))
    if byte0:
        data[0] = byte0[0]
    byte = msg.get_signal_by_name(signal).start // 8
    others = bytes(data[:byte] + data[byte + 1:])
    want = crc8_sae_j1850(others) if kind == "crc8" else xor8(others)
    data[byte] = want ^ (0x5A if "!crc" in flags else 0)
    if cut:
        data = data[:cut[0]]
    if "classic" in flags:
        data = data[:8]
    ident = f"{msg.frame_id:08X}" if msg.is_extended_frame else f"{msg.frame_id:03X}"
    fd = msg.is_fd and "classic" not in flags
    return f"{ident}##0{data.hex().upper()}" if fd else f"{ident}#{data.hex().upper()}"


if __name__ == "__main__":
    db = cantools.database.load_file("tests/data/firmware.dbc")
    for spec in sys.argv[1:]:
        print(frame(db, spec))
