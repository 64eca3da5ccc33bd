"""Prints a command frame for cansend, encoded by cantools from config/rig.dbc (the
firmware's side of the bus, independent of rig-sim's own encoder).
    python3 tests/socketcan/encode.py GIMBAL_CMD clamp=1 rotor_mode=0 rotor_speed=0 counter=1"""
import sys

import cantools

db = cantools.database.load_file("config/rig.dbc")
msg = db.get_message_by_name(sys.argv[1])
values = {k: float(v) for k, v in (a.split("=") for a in sys.argv[2:])}
print(f"{msg.frame_id:03X}#{msg.encode(values).hex().upper()}")
