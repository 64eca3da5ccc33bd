"""Command frames for cansend, encoded by cantools from config/rig.dbc (the firmware's side of
the bus, independent of rig-sim's own encoder). One frame per argument, one per line:
    python3 tests/socketcan/encode.py "GIMBAL_CMD clamp=1 rotor_mode=0 rotor_speed=0 counter=1" ...
(One process for all of them: under the emulated VM, starting Python with cantools takes long.)"""
import sys

import cantools


def frame(db, spec):
    """`NAME sig=value ...` as cansend's `ID#HEX`."""
    name, *pairs = spec.split()
    msg = db.get_message_by_name(name)
    values = {k: float(v) for k, v in (p.split("=") for p in pairs)}
    return f"{msg.frame_id:03X}#{msg.encode(values).hex().upper()}"


if __name__ == "__main__":
    db = cantools.database.load_file("config/rig.dbc")
    for spec in sys.argv[1:]:
        print(frame(db, spec))
