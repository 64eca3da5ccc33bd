"""Checks tests/socketcan/commands.sh: the commands' effects in rig-probe's iceoryx2 samples
and the daemon's report, rig-probe can's decoding against those samples, the full-queue
counts, and what replay put on the bus."""
import csv
import json
import pathlib
import sys

import cantools

sys.path.insert(0, "tests/socketcan")
import capture  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from encode import frame  # noqa: E402

out = pathlib.Path(sys.argv[1])
# The run ended on SIGTERM once every command was seen: its report says how many ticks.
TICKS = json.loads((out / "report.json").read_text())["ticks"]
GIMBAL_LOCKED, ROTOR_DRIVEN = 1, 2
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def frames_of(log):
    """The frames of a candump -L log, without tests/socketcan/lib.sh's sentinels."""
    return capture.read(out / log).texts


db = cantools.database.load_file("config/rig.dbc")


def enc(*args):
    return frame(db, " ".join(args))


samples = {}
with open(out / "ipc.csv") as f:
    for row in csv.DictReader(f):
        samples[int(row["sequence"])] = row
check(sorted(samples) == list(range(1, TICKS + 1)), f"{TICKS} contiguous iceoryx2 samples ({len(samples)})")


def state(s):
    flags = int(s["flags"])
    if flags & GIMBAL_LOCKED and not flags & ROTOR_DRIVEN:
        return "locked, passive"
    if flags & ROTOR_DRIVEN and not flags & GIMBAL_LOCKED and float(s["rotor_rad_s"]) == 100.0:
        return "driven 100"
    if not flags & (GIMBAL_LOCKED | ROTOR_DRIVEN):
        return "free, passive"
    return f"other {flags}"


order = []
for seq in sorted(samples):
    st = state(samples[seq])
    if not order or order[-1] != st:
        order.append(st)
check(order == ["free, passive", "locked, passive", "driven 100", "free, passive"],
      f"GIMBAL_CMD clamp, driven, free in order: {order}")
setpoints = []
for seq in sorted(samples):
    sp = float(samples[seq]["roller_setpoint_m_s"])
    if not setpoints or setpoints[-1] != sp:
        setpoints.append(sp)
check(setpoints == [2.0, 1.5, 0.0], f"SPEED_CMD 1.5 m/s, then RESET_CMD to rest: setpoints {setpoints}")
last = samples[TICKS]
check(float(last["y_m"]) == 0.0 and float(last["roller_speed_m_s"]) == 0.0, "RESET_CMD: wheelset and roller at rest")
locked = next(s for s in samples.values() if state(s) == "locked, passive")
geared = 6.0 * float(locked["roller_speed_m_s"]) / 0.0364
check(abs(float(locked["rotor_rad_s"]) - geared) <= 1e-9 * geared, "clamped, the rotor turns with the axle")

r = json.loads((out / "report.json").read_text())
check(r["commands_applied"] == 5 and r["can"]["rejected"] == 0,
      f"five commands applied, none rejected ({r['commands_applied']}, {r['can']['rejected_by_reason']})")
expected = [enc("GIMBAL_CMD", "clamp=1", "rotor_mode=0", "rotor_speed=0", "counter=1"),
            enc("GIMBAL_CMD", "clamp=0", "rotor_mode=1", "rotor_speed=100", "counter=2"),
            enc("GIMBAL_CMD", "clamp=0", "rotor_mode=0", "rotor_speed=0", "counter=3"),
            enc("SPEED_CMD", "speed_setpoint=1.5", "counter=1"),
            enc("RESET_CMD", "confirm=165", "counter=1")]
recorded = [l.split() for l in (out / "rec" / "can.log").read_text().splitlines()]
received = [f for _, _, f, d in recorded if d == "R"]
check(received == expected, f"can.log: the five command frames, as cantools encodes them: {received} vs {expected}")
on_bus_cmds = [f for f in frames_of("candump.log") if int(f.split("#")[0], 16) >= 0x200]
check(on_bus_cmds == expected, f"candump saw the same five on the bus: {on_bus_cmds}")

# rig-probe can: every decoded ENCODER and LASER frame equals the sample of its tick.
rows = list(csv.DictReader(open(out / "probe-can.csv")))
per_frame = {}
for row in rows:
    per_frame.setdefault((row["time_s"], row["frame"]), {})[row["signal"]] = float(row["value"])
last_seq, bad, seen = {}, [], {"ENCODER": 0, "LASER": 0}
for (_, name), sig in per_frame.items():
    if name not in seen:
        continue
    prev = last_seq.get(name, 0)
    seq = prev + ((int(sig["tick"]) - prev) % 4096)
    last_seq[name] = seq
    s = samples.get(seq)
    if s is None:
        bad.append(f"{name} tick {seq}: no sample")
        continue
    if name == "ENCODER":
        ok = int(sig["encoder_count"]) == int(s["encoder_count"])
    else:
        ok = abs(sig["laser_y"] - float(s["laser_y_m"])) <= 0.5e-7 + 1e-12
    if not ok:
        bad.append(f"{name} tick {seq}: {sig} vs {s}")
    seen[name] += 1
check(not bad and seen["ENCODER"] > 50 and seen["LASER"] > 50,
      f"rig-probe can decoded {seen} frames equal to the samples of their ticks: {bad[:3]}")

q = json.loads((out / "queue.json").read_text())["can"]
unknown = q["rejected_by_reason"]["unknown_id"]
left = q["received"] - unknown - q["received_dropped_queue_full"]
# cangen sends back to back: the kernel drops some at the socket before the CAN thread reads
# them, as many as the emulated VM's load makes it (a CI run read 1549), which no counter
# here can see; what the thread read is bounded, and everything it read is counted.
check(0 < q["received"] <= 3000, f"the CAN thread read {q['received']} of cangen's 3000 frames")
check(q["received_dropped_queue_full"] > 0 and 0 <= left <= 1,
      f"received: {unknown} taken and rejected + {q['received_dropped_queue_full']} lost to the full queue "
      f"(+ {left} still queued at exit) = {q['received']}")
check(q["dropped_queue_full"] > 0 and q["dropped"] >= q["dropped_queue_full"],
      f"sent: {q['dropped_queue_full']} frames found the one-frame queue full")

sent = [f for _, _, f, d in recorded if d == "T"]
check(frames_of("replay-received.log") == received, "replay --frames received sent the five commands in order")
check(frames_of("replay-all.log") == [f for _, _, f, _ in recorded],
      f"replay --frames all sent all {len(recorded)} frames ({len(sent)} sent, {len(received)} received) in order")

# write-from-loop = false: the CAN thread put every frame on the bus, equal to the samples.
direct = {}
with open(out / "direct-ipc.csv") as f:
    for row in csv.DictReader(f):
        direct[int(row["sequence"])] = row
dr = json.loads((out / "direct.json").read_text())["can"]
direct_capture = capture.read(out / "direct-candump.log")
bus = [f for f in direct_capture.texts if int(f.split("#")[0], 16) < 0x200]
last_seq, bad, matched = {}, [], 0
for f in bus:
    can_id, data = f.split("#")
    msg = db.get_message_by_frame_id(int(can_id, 16))
    d = msg.decode(bytes.fromhex(data))
    if msg.name != "ENCODER":
        continue
    prev = last_seq.get(msg.name, 0)
    seq = prev + ((int(d["tick"]) - prev) % 4096)
    last_seq[msg.name] = seq
    s = direct.get(seq)
    if s is None or int(d["encoder_count"]) != int(s["encoder_count"]):
        bad.append(f"ENCODER tick {seq}: {d} vs {s}")
    matched += 1
# A frame candump lost of its own (-d counts them) is the capture's, not the rig's.
check(dr["sent"] == len(bus) + direct_capture.dropped and dr["dropped"] == 0,
      f"CAN thread: it sent {dr['sent']} frames, candump saw {len(bus)} and lost "
      f"{direct_capture.dropped} of its own, the rig dropped {dr['dropped']}")
check(not bad and 750 - direct_capture.dropped <= matched <= 750,
      f"CAN thread: {matched} ENCODER frames equal the samples of their ticks (750, less any "
      f"of the {direct_capture.dropped} candump lost): {bad[:3]}")

if failures:
    print("daemon stderr:", (out / "daemon.err").read_text()[-2000:])
    print("queue run stderr:", (out / "queue.err").read_text()[-1500:])
    sys.exit(f"{len(failures)} check(s) failed")
