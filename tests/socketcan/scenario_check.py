"""Checks tests/socketcan/scenario.sh's runs of config/scenarios/every-fault.toml: each fault on
the --record log (decoded with config/rig.dbc by cantools, read by python-can's candump-log
reader), the bus as candump saw it against the log, and the frames and order of the log
played back by `rig-sim replay` and by canplayer."""
import csv
import json
import pathlib
import sys

import can
import cantools

sys.path.insert(0, "tests/socketcan")
import capture  # noqa: E402

out = pathlib.Path(sys.argv[1])
db = cantools.database.load_file("config/rig.dbc")
failures = []
# vcan-suite.toml at 1 kHz: ticks per ENCODER, LASER, GIMBAL, STATUS frame.
EVERY = {"ENCODER": 4, "LASER": 4, "GIMBAL": 20, "STATUS": 100}


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


# python-can reads the log (the candump format with the T/R flag).
log = list(can.CanutilsLogReader(out / "paced" / "can.log"))
check(len(log) > 3000 and all(not m.is_rx for m in log),
      f"python-can reads {len(log)} frames, all sent (no commands in this run)")
frames = []  # (time_s, name, decoded)
for m in log:
    msg = db.get_message_by_frame_id(m.arbitration_id)
    frames.append((round(m.timestamp, 6), msg.name, msg.decode(bytes(m.data))))


def within(name, start, end):
    """Frames of `name` with start < t <= end (t the simulated time of the tick that sent it)."""
    return [(t, d) for t, n, d in frames if n == name and start < t <= end]


def count(name, start, end):
    return len(within(name, start, end))


samples = {}
with open(out / "paced" / "samples.csv") as f:
    for row in csv.DictReader(f):
        samples[int(row["sequence"])] = row
check(sorted(samples) == list(range(1, 8501)), f"samples.csv: 8500 samples, sequence 1..8500")

# Sensor faults, as the firmware sees them in the frames.
stuck = {d["laser_y"] for _, d in within("LASER", 1.0, 1.5)}
check(len(stuck) == 1, f"laser stuck 1.0-1.5 s: LASER.laser_y takes {len(stuck)} value(s)")
offset = [d["laser_y"] - float(samples[round(t * 1000)]["y_m"]) for t, d in within("LASER", 1.5, 2.0)]
mean = sum(offset) / len(offset)
check(abs(mean - 0.002) < 1e-5, f"laser offset 1.5-2.0 s: LASER.laser_y - y = {mean:.6f} m (0.002)")
gain = [(d["gimbal_xi"], float(samples[round(t * 1000)]["xi_rad"])) for t, d in within("GIMBAL", 2.0, 2.5)]
check(all(abs(g - 2 * x) <= 1e-4 for g, x in gain) and any(abs(x) > 1e-3 for _, x in gain),
      f"gimbal gain x2 2.0-2.5 s: GIMBAL.gimbal_xi = 2 xi in {len(gain)} frames")
noise = [d["laser_y"] - float(samples[round(t * 1000)]["y_m"]) for t, d in within("LASER", 2.5, 3.0)]
sigma = (sum(x * x for x in noise) / len(noise)) ** 0.5
check(0.6e-4 < sigma < 1.4e-4, f"laser noise 2.5-3.0 s: rms {sigma:.2e} m (1e-4)")
dropout = {d["encoder_count"] for _, d in within("ENCODER", 3.0, 3.5)}
check(dropout == {0}, f"encoder dropout 3.0-3.5 s: ENCODER.encoder_count {sorted(dropout)[:3]}")
sat = {d["rotor_speed"] for _, d in within("GIMBAL", 3.5, 4.0)}
after = {d["rotor_speed"] for _, d in within("GIMBAL", 4.0, 4.5)}
check(sat == {50.0} and after == {100.0}, f"rotor saturation 3.5-4.0 s: {sat}, then {after}")

# Bus faults.
normal, dropped = count("LASER", 3.5, 4.5), count("LASER", 4.5, 5.5)
check(normal == 250 and 80 <= dropped <= 170,
      f"LASER drop 0.5, 4.5-5.5 s: {dropped} of 250 frames sent (250 in the second before)")
lag = {(round(t * 1000) - int(d["tick"])) % 4096 for t, d in within("ENCODER", 5.53, 6.5)}
before = {(round(t * 1000) - int(d["tick"])) % 4096 for t, d in within("ENCODER", 5.0, 5.5)}
check(lag == {20} and before == {0}, f"ENCODER delay 20 ms, 5.5-6.5 s: sent {lag} ticks late ({before} before)")
check(count("GIMBAL", 6.5, 7.5) == 0 and count("GIMBAL", 6.0, 6.5) == 25 and count("GIMBAL", 8.0, 8.5) == 25,
      f"GIMBAL stop 6.5-7.5 s: {count('GIMBAL', 6.5, 7.5)} frames (25 per 0.5 s around it)")
silent = [n for t, n, _ in frames if 7.5 < t <= 8.0]
check(not silent and count("ENCODER", 8.0, 8.5) == 125,
      f"bus-off 7.5-8.0 s: {len(silent)} frames sent; frames again after ({count('ENCODER', 8.0, 8.5)} ENCODER)")
report = json.loads((out / "paced.json").read_text())
f = report["faults"]
check(f["frames_dropped"] == 250 - dropped and f["frames_delayed"] == 250 and f["frames_suppressed"] > 0,
      f"the report counts them: {f}")

# The bus carried what the log says was sent, in order; so did replay and canplayer. A frame
# candump lost of its own (it counted it) is told apart from one the sender lost.
recorded = [l.split()[2] for l in (out / "paced" / "can.log").read_text().splitlines()]
skipped = []
for log, who in [("bus.log", "the daemon's paced run"), ("replay-bus.log", "rig-sim replay"),
                 ("canplayer-bus.log", "canplayer")]:
    verdict, text = capture.against(capture.read(out / log), recorded)
    if verdict == "capture":
        print(f"skip {who}: candump on vcan0 against the {len(recorded)} recorded frames: {text}")
        skipped.append(who)
    else:
        check(verdict == "ok", f"{who}: candump on vcan0 saw the {len(recorded)} recorded frames in order ({text})")

if failures:
    sys.exit(f"{len(failures)} check(s) failed")
print(f"scenario_check: all passed ({len(skipped)} skipped: {skipped})")
