#!/usr/bin/env python3
"""A candump log of the rig's frames made from a samples.csv by python cantools, the oracle
encoder of tests/identify.rs's candump test: config/rig.dbc's ENCODER and LASER every sample,
GIMBAL every GIMBAL_EVERY samples, STATUS every 100, with their 12-bit ticks and 4-bit
counters, the timestamps the sample times plus a jitter of up to 200 us (as a bus logger's
receive times would have). A few frames the rig received (SPEED_CMD, direction R) are mixed
in; the decoder must skip them.

  candump_from_samples.py SAMPLES.CSV OUT.LOG [GIMBAL_EVERY]
"""
import csv
import random
import sys

import cantools

db = cantools.database.load_file("config/rig.dbc")
samples, out = sys.argv[1], sys.argv[2]
gimbal_every = int(sys.argv[3]) if len(sys.argv) > 3 else 10
rng = random.Random(7)
with open(samples) as f:
    rows = list(csv.DictReader(f))


def line(t, name, values, direction="T"):
    m = db.get_message_by_name(name)
    data = m.encode(values, strict=False)
    return f"({t:.6f}) vcan0 {m.frame_id:03X}#{data.hex().upper()} {direction}\n"


with open(out, "w") as f:
    for r in rows:
        seq = int(r["sequence"])
        t = float(r["sim_time_s"]) + 1000.0 + rng.uniform(0, 200e-6)
        tick, counter = seq % 4096, seq % 16
        flags = int(r["flags"])
        f.write(line(t, "ENCODER", {
            "encoder_count": int(r["encoder_count"]) % 2**32,
            "roller_speed": float(r["roller_speed_m_s"]), "tick": tick, "counter": counter}))
        f.write(line(t, "LASER", {
            "laser_y": float(r["laser_y_m"]), "out_of_range": 0, "plant_fault": 0,
            "tick": tick, "counter": counter}))
        if seq % gimbal_every == 0:
            f.write(line(t, "GIMBAL", {
                "gimbal_xi": float(r["gimbal_xi_rad"]), "rotor_speed": float(r["rotor_rad_s"]),
                "gimbal_locked": flags & 1, "rotor_driven": (flags >> 1) & 1,
                "tick": tick, "counter": counter}))
        if seq % 100 == 0:
            f.write(line(t, "STATUS", {
                "sim_time": float(r["sim_time_s"]), "overruns": 0, "rejected": 0,
                "gimbal_locked": flags & 1, "rotor_driven": (flags >> 1) & 1,
                "laser_out_of_range": 0, "can_dropped": 0, "counter": counter}))
            f.write(line(t, "SPEED_CMD", {"speed_setpoint": 3.0, "counter": counter}, "R"))
