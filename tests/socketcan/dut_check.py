"""Checks tests/socketcan/dut.sh: every frame the daemon sent with the firmware DBC (decoded by
cantools through tools/dut_check.py, against the recorded samples; and byte for byte between
the bus capture and the recording), the commands' effects in the samples, each bad frame rejected for its
reason in the report, the bus fault by DBC name, and rig-probe can's decoding."""
import csv
import json
import pathlib
import subprocess
import sys

out = pathlib.Path(sys.argv[1])
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


report = json.loads((out / "report.json").read_text())
rec = out / "rec"
# The frames of the bus capture (candump -L) and the recording's sent frames. The fault stops
# WHEELSET_STATE's frames for a while: its counter (advanced for every encoded frame) jumps
# there, which tools/dut_check.py is told.
r = subprocess.run(
    [sys.executable, "tools/dut_check.py", "--dbc", "tests/data/firmware.dbc",
     "--map", "tests/data/firmware-map.toml", "--samples", str(rec / "samples.csv"),
     "--log", str(rec / "can.log"), "--bus", str(out / "candump.log"),
     "--counter-gaps", "WHEELSET_STATE"],
    capture_output=True, text=True)
print(r.stdout[-3000:], r.stderr[-2000:])
check(r.returncode == 0,
      "every sent frame decodes (cantools) to its sample; CRCs, counters, pages; the bus "
      "capture = the recording")
checked = json.loads(r.stdout)["frames"] if r.stdout.strip().startswith("{") else {}
for name in ["WHEELSET_STATE", "ROLLER", "TRUTH_FD", "MUX_STATUS"]:
    check(checked.get(name, 0) > 10, f"{name}: {checked.get(name, 0)} frames checked")

can = report["can"]
reasons = can["rejected_by_reason"]
check(reasons["bad_checksum"] == 1, f"wrong CRC rejected once: {reasons}")
check(reasons["stale_counter"] == 1, f"stale counter rejected once: {reasons}")
check(reasons["bad_mux"] == 1, f"bad multiplexor value rejected once: {reasons}")
check(reasons["wrong_dlc"] == 2, f"wrong lengths (7 bytes; CAN FD as classic) rejected: {reasons}")
check(reasons["unknown_id"] == 0 and reasons["out_of_range"] == 0, f"nothing else rejected: {reasons}")
msgs = {m["name"]: m for m in can["messages"]}
check(msgs["DRIVE_CMD"]["applied"] == 3 and msgs["MODE_CMD"]["applied"] == 2
      and msgs["KICK_FD"]["applied"] == 1, f"per message: {msgs}")
check(msgs["DRIVE_CMD"]["rejected"]["bad_checksum"] == 1 and msgs["KICK_FD"]["rejected"]["wrong_dlc"] == 1,
      "rejections counted per message")
check(report["faults"]["frames_suppressed"] == 500,
      f"WHEELSET_STATE stopped for 0.5 s = 500 frames: {report['faults']['frames_suppressed']}")

rows = list(csv.DictReader(open(rec / "samples.csv")))
speeds = {round(float(x["roller_setpoint_m_s"]), 3) for x in rows}
check({1.5, 0.5, 1.0} <= speeds,
      f"setpoints 1.5 m/s (cansend, km/h), 0.5 (rig-probe send), 1.0 (CanRig): {sorted(speeds)[:6]}")
flags = [int(x["flags"]) for x in rows]
check(any(f & 1 for f in flags) and any(f & 2 for f in flags), "the clamp and the driven rotor in the samples")
# The kick: 1.5 mm lateral added at once.
ys = [float(x["y_m"]) for x in rows]
jumps = [b - a for a, b in zip(ys, ys[1:])]
check(any(abs(j - 1.5e-3) < 1e-4 for j in jumps), f"a 1.5 mm kick in y: largest step {max(jumps):.6f} m")
check(abs(ys[-1]) < 1e-9 or any(abs(y) == 0.0 for y in ys[-50:]), "reset by MODE_CMD page 1")

# rig-probe can with the config's DBC: the CAN FD frame and the extended IDs decoded.
probe = list(csv.DictReader(open(out / "probe-can.csv")))
names = {x["frame"] for x in probe}
check({"WHEELSET_STATE", "ROLLER", "TRUTH_FD"} <= names, f"rig-probe can decoded {sorted(names)}")
check(any(x["id"] == "0x18FF0102" and x["signal"] == "psi_true" for x in probe), "rig-probe can: TRUTH_FD's double")

if failures:
    sys.exit(f"{len(failures)} check(s) failed")
print("dut checks passed")
