"""Checks a daemon run on vcan0 (tests/socketcan/daemon.sh): candump's recording decoded with
config/rig.dbc by cantools, against rig-probe's iceoryx2 samples and the daemon's report."""
import csv
import json
import pathlib
import sys

import cantools

sys.path.insert(0, "tests/socketcan")
import capture  # noqa: E402

out = pathlib.Path(sys.argv[1])
TICKS = int(sys.argv[2])  # the daemon's --duration at 1 kHz
# Ticks per frame at 1 kHz with tests/socketcan/vcan-suite.toml.
DIVIDERS = {"ENCODER": 4, "LASER": 4, "GIMBAL": 20}
db = cantools.database.load_file("config/rig.dbc")
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


samples = {}
with open(out / "ipc.csv") as f:
    for row in csv.DictReader(f):
        samples[int(row["sequence"])] = row
check(len(samples) == TICKS and min(samples) == 1 and max(samples) == TICKS,
      f"iceoryx2: {TICKS} contiguous samples (got {len(samples)})")

frames = []  # (time, name, decoded)
bus = capture.read(out / "candump.log")
for stamp, _iface, frame in bus.lines:
    can_id, data = frame.split("#")
    can_id = int(can_id, 16)
    if can_id >= 0x200:
        continue  # the commands cansend put on the bus
    msg = db.get_message_by_frame_id(can_id)
    frames.append((stamp, msg.name, msg.decode(bytes.fromhex(data))))
names = {n for _, n, _ in frames}
check(names == {"ENCODER", "LASER", "GIMBAL", "STATUS"}, f"every sensor frame seen: {sorted(names)}")

# Sensor frames carry the tick modulo 4096. Each lies between the STATUS frames around it
# (STATUS carries the simulated time in ms, so its tick, every 100 ticks): after the one
# before it and no later than the one after it. When those two are less than 4096 ticks
# apart, that fixes the wrap. When an outage puts them further apart (vcan0 down for more
# than 4.096 s on a loaded VM: a CI run had 4400 ticks between two STATUS frames), the frame
# belongs to the side it is nearer to on candump's clock: the last frames before the outage
# follow the STATUS before it, the first after it precede the STATUS after it.
status_at = [(i, t, round(d["sim_time"] * 1000)) for i, (t, n, d) in enumerate(frames)
             if n == "STATUS"]


def tick_of(i, wrapped):
    when = frames[i][0]
    before = max(((t, tick) for j, t, tick in status_at if j < i), default=None)
    after = next(((t, tick) for j, t, tick in status_at if j > i), None)
    from_after = after and after[1] - ((after[1] - wrapped) % 4096)
    from_before = before and before[1] + ((wrapped - before[1]) % 4096)
    if after is None:
        return from_before if before else wrapped
    if before is None or after[1] - before[1] <= 4096:
        return from_after
    return from_before if when - before[0] <= after[0] - when else from_after


seq_of = {i: tick_of(i, int(d["tick"])) for i, (_, n, d) in enumerate(frames) if n != "STATUS"}
matched = {"ENCODER": 0, "LASER": 0, "GIMBAL": 0}
bad = []
for i, (_, name, d) in enumerate(frames):
    if name == "STATUS":
        continue
    seq = seq_of[i]
    s = samples.get(seq)
    if s is None:
        bad.append(f"{name} tick {seq} has no iceoryx2 sample")
        continue
    divider = DIVIDERS[name]
    if int(d["counter"]) != ((seq // divider) - 1) % 16:
        bad.append(f"{name} tick {seq}: counter {d['counter']}")
    if name == "ENCODER":
        ok = (int(d["encoder_count"]) == int(s["encoder_count"])
              and abs(d["roller_speed"] - float(s["roller_speed_m_s"])) <= 0.0005 + 1e-9)
    elif name == "LASER":
        ok = abs(d["laser_y"] - float(s["laser_y_m"])) <= 0.5e-7 + 1e-12
    else:
        ok = abs(d["gimbal_xi"] - float(s["gimbal_xi_rad"])) <= 0.5e-4 + 1e-12
    if not ok:
        bad.append(f"{name} tick {seq}: {d} vs sample {s}")
    matched[name] += 1
check(not bad, f"decoded frames equal the iceoryx2 samples of their ticks {matched}: {bad[:3]}")
check(matched["ENCODER"] > 1000 and matched["LASER"] > 1000 and matched["GIMBAL"] > 200,
      "most frames arrived")

r = json.loads((out / "report.json").read_text())
can = r["can"]

# The interface went down for about a second: a gap of many ticks, then frames again.
seqs = [seq_of[i] for i, (_, n, _) in enumerate(frames) if n == "ENCODER"]
gaps = [b - a for a, b in zip(seqs, seqs[1:])]
biggest = max(gaps)
after = len(seqs) - gaps.index(biggest) - 1
check(biggest >= 100, f"a gap of {biggest} ticks while vcan0 was down")
check(seqs[-1] >= TICKS - 100, f"ENCODER frames ran to the end of the run (the last at tick {seqs[-1]} of {TICKS})")
check(can["reopened"] >= 1 and after >= 50,
      f"frames resumed after the interface came back ({after} ENCODER frames, {can['reopened']} reopen(s))")
check(can["enabled"] and can["interface"] == "vcan0", "the report names vcan0")
check(can["dropped_interface_down"] > 0, f"frames dropped while down: {can['dropped_interface_down']}")
check(r["ticks"] == TICKS and r["exit"] == "duration", "the loop kept running through it all")
want = {"stale_counter": 1, "wrong_dlc": 1, "out_of_range": 1, "unknown_id": 1,
        "bad_checksum": 0, "bad_mux": 0, "e2e_repeated": 0, "e2e_wrong_sequence": 0,
        "e2e_error": 0}
check(can["rejected_by_reason"] == want, f"rejected by reason {can['rejected_by_reason']}")
check(r["commands_applied"] == 2, f"two commands applied ({r['commands_applied']})")

last = samples[TICKS]
check(float(last["roller_setpoint_m_s"]) == 2.5, "SPEED_CMD set the setpoint to 2.5 m/s")
status = [d for _, n, d in frames if n == "STATUS"]
check(status[-1]["rejected"] == 4, f"STATUS reports 4 rejected ({status[-1]['rejected']})")

# --record: the frames the daemon received, in order, as cansend sent them, and every
# sensor frame the bus carried (candump on the bus against the daemon's own log).
recorded = [l.split() for l in (out / "rec" / "can.log").read_text().splitlines()]
received = [f for _, _, f, d in recorded if d == "R"]
check(received == ["200#C409000000000010", "200#C409000000000010", "200#C409", "200#581B000000000020",
                   "20F#0000000000000000", "202#6400000000000010"],
      f"can.log holds the six received frames in order: {received}")
on_bus = [f for f in bus.texts if int(f.split("#")[0], 16) < 0x200]
sent = [f for _, _, f, d in recorded if d == "T"]
check(all(f in set(sent) for f in on_bus) and len(sent) >= len(on_bus),
      f"every sensor frame on the bus is in can.log ({len(on_bus)} on the bus, {len(sent)} recorded as sent, "
      f"{can['dropped']} dropped while down)")
check(r["record"]["sequence_gaps"] == 0 and r["record"]["samples"] == TICKS,
      f"samples.csv: {r['record']['samples']} samples, {r['record']['sequence_gaps']} gaps")

if failures:
    print("report, can section:", json.dumps(can, indent=1))
    log = (out / "candump.log").read_text()
    for frame in ["200#C409000000000010", "200#C409", "200#581B000000000020", "20F#0000000000000000",
                  "202#6400000000000010"]:
        print(f"candump saw {frame}: {sum(1 for l in log.splitlines() if l.endswith(' ' + frame))} time(s)")
    print("daemon stderr:", (out / "daemon.err").read_text()[-2000:])
    sys.exit(f"{len(failures)} check(s) failed")
