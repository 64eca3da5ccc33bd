#!/usr/bin/env python3
"""A candump log in tests/data/identify-layouts.dbc made from a samples.csv by python cantools,
the oracle encoder of tests/identify.rs's layouts test. Every sample:
  mux     RIG_MUX page 1 (roller speed, clamp, rotor) then page 0 (laser, sim time in ms);
  stamps  DRIVE_STATE (km/h, clamp, rotor) then LASER_PLAIN (laser in um), no time in either.
The timestamps are the sample times times STRETCH (4: a run at a quarter of real time) plus
1000 s and a jitter of up to 200 us, as a bus logger's receive times would have.

  candump_layouts.py SAMPLES.CSV OUT.LOG mux|stamps [STRETCH]
"""
import csv
import random
import sys

import cantools

db = cantools.database.load_file("tests/data/identify-layouts.dbc")
samples, out, layout = sys.argv[1], sys.argv[2], sys.argv[3]
stretch = float(sys.argv[4]) if len(sys.argv) > 4 else 1.0
rng = random.Random(11)
with open(samples) as f:
    rows = list(csv.DictReader(f))


def line(t, name, values):
    m = db.get_message_by_name(name)
    data = m.encode(values, strict=False)
    return f"({t:.6f}) can0 {m.frame_id:03X}#{data.hex().upper()}\n"


with open(out, "w") as f:
    for r in rows:
        sim_s = float(r["sim_time_s"])
        t = sim_s * stretch + 1000.0 + rng.uniform(0, 200e-6)
        flags = int(r["flags"])
        clamp, driven = flags & 1, (flags >> 1) & 1
        speed, y = float(r["roller_speed_m_s"]), float(r["laser_y_m"])
        if layout == "mux":
            f.write(line(t, "RIG_MUX", {"page": 1, "speed": speed, "clamp": clamp,
                                        "driven": driven}))
            f.write(line(t, "RIG_MUX", {"page": 0, "lat_y": y, "t_ms": round(sim_s * 1e3)}))
        elif layout == "stamps":
            f.write(line(t, "DRIVE_STATE", {"speed_kmh": speed * 3.6, "clamp": clamp,
                                            "driven": driven}))
            f.write(line(t, "LASER_PLAIN", {"lat_um": y * 1e6}))
        else:
            sys.exit(f"layout {layout!r}: mux or stamps")
