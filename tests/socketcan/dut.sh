#!/usr/bin/env bash
# The device under test's own DBC on a real vcan0 (CAN FD MTU): the daemon runs with
# tests/data/firmware.dbc and its mapping (extended IDs, Motorola signals, CRC-8 and XOR,
# counters, a multiplexed message, 64- and 12-byte CAN FD frames). cantools-encoded commands
# sent with cansend (the CAN FD one with `cansend ID##...`) and `rig-probe send` are applied,
# each seen by `rig-sim ctl status`; a wrong CRC, a stale counter, a bad multiplexor value and
# wrong lengths are each rejected and counted; a bus fault by DBC name stops its frames.
# dut_check.py (on the host afterwards, tests/socketcan/checks.sh) checks it all (tools/dut_check.py: every frame the daemon sent, decoded by
# cantools, equals its sample within the signal's resolution). Needs vcan0 up; run by run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1/dut
bin=${RIG_SIM_BIN:-target/release}
cfg=tests/data/firmware.toml
. tests/socketcan/lib.sh
mkdir -p "$out"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
[ "$(cat /sys/class/net/vcan0/mtu)" = 72 ] || fail "vcan0 has MTU $(cat /sys/class/net/vcan0/mtu), not CAN FD's 72"
"$bin/rig-sim" can check --config "$cfg" > "$out/can-check.txt" || fail "can check: $(tail -3 "$out/can-check.txt")"

# The firmware's frames, encoded by cantools before anything runs (one Python start).
python3 tests/socketcan/dut_encode.py \
    "DRIVE_CMD speed_set=5.4 clamp=1 rotor_rpm=0 alive=1" \
    "MODE_CMD page=0 rotor_mode=2 seq=1" \
    "KICK_FD kick_y_um=1500 kick_psi=-0.5 alive=7" \
    "DRIVE_CMD speed_set=5.4 clamp=1 rotor_rpm=0 alive=2 !crc" \
    "DRIVE_CMD speed_set=5.4 clamp=1 rotor_rpm=0 alive=1" \
    "MODE_CMD page=0 rotor_mode=1 seq=2 byte0=2" \
    "DRIVE_CMD speed_set=5.4 clamp=1 rotor_rpm=0 alive=3 len=7" \
    "KICK_FD kick_y_um=1500 kick_psi=0 alive=8 classic" \
    "MODE_CMD page=1 reset_key=90 seq=3" > "$out/firmware-frames.txt"
mapfile -t cmd < "$out/firmware-frames.txt"
[ "${#cmd[@]}" = 9 ] || fail "dut_encode.py gave ${#cmd[@]} frames"

"$bin/rig-probe" can --iface vcan0 --config "$cfg" --count 300 --timeout 60 --csv "$out/probe-can.csv" 2> "$out/probe-can.err" &
probe_can=$!; pids+=("$probe_can")
dump_start "$out/candump.log"
# A quarter of real time: the 1 ms frames at 500 per second real, which candump keeps up with
# in the emulated VM while the host is quiet. Beside the host suites it can still lose frames
# of its own (8454 in one CI run); it counts them (-d) and tools/dut_check.py places each loss.
"$bin/rig-sim" run --config "$cfg" --can vcan0 --clock virtual --time-scale 0.25 \
    --duration 600 --speed 2 --kick-y 0.002 --instance vcan-dut \
    --report-json "$out/report.json" --record "$out/rec" 2> "$out/daemon.err" &
daemon=$!; pids+=("$daemon")
for _ in $(seq 300); do grep -q "publishing on iceoryx2" "$out/daemon.err" && break; sleep 0.1; done
grep -q "publishing on iceoryx2" "$out/daemon.err" || fail "the daemon did not start: $(cat "$out/daemon.err")"

cansend vcan0 "${cmd[0]}"           # 5.4 km/h = 1.5 m/s, clamp on (CRC-8, Motorola, extended)
until_status vcan-dut "setpoint 1.500 m/s"
until_status vcan-dut "gimbal locked"
cansend vcan0 "${cmd[1]}"           # multiplexor page 0: rotor "driven" (2 in its value table; XOR)
until_status vcan-dut "rotor driven"
cansend vcan0 "${cmd[2]}"           # CAN FD: kick 1.5 mm (um) and -0.5 mrad
until_status vcan-dut "commands applied 4,"
# The bad ones, each rejected for its reason: wrong CRC, the first frame again (stale
# counter), page 2 (no such page), 7 bytes, the CAN FD message as a classic frame.
for i in 3 4 5 6 7; do cansend vcan0 "${cmd[$i]}"; done
until_status vcan-dut "rejected 5 (CAN)"
# rig-probe send, encoding from the same mapping (DRIVE_CMD also carries the clamp).
"$bin/rig-probe" send --can vcan0 --config "$cfg" --counter 9 --with command.clamp=0 speed 0.5 2>> "$out/send.err" || fail "rig-probe send failed: $(cat "$out/send.err")"
until_status vcan-dut "setpoint 0.500 m/s"
# The client kit's CanRig, with the CRC-8 and the counter where the mapping puts them (its
# counter pinned past rig-probe's 9, so the run does not depend on its random start).
python3 - <<'PY' || fail "CanRig with the firmware config"
import rigsim
bus = rigsim.CanRig("vcan0", config="tests/data/firmware.toml", fd=True)
bus._counters[bus.db.get_message_by_name("DRIVE_CMD").frame_id] = 11
bus.send("DRIVE_CMD", speed_set=3.6, clamp=0, rotor_rpm=0)
bus.close()
PY
until_status vcan-dut "setpoint 1.000 m/s"
# A bus fault by the DBC's name: WHEELSET_STATE stops for 0.5 s of simulated time.
"$bin/rig-sim" ctl vcan-dut fault WHEELSET_STATE stop for 0.5 > "$out/fault.txt"
until_status vcan-dut "faults: none"
cansend vcan0 "${cmd[8]}"           # page 1: reset with its key
until_status vcan-dut "wheelset y 0.000000 m"
kill -TERM "$daemon"
wait "$daemon" || fail "the daemon exited with $? ($(tail -5 "$out/daemon.err"))"
wait "$probe_can" || fail "rig-probe can exited with $? ($(cat "$out/probe-can.err"))"
dump_stop "$out/candump.log"

echo "socketcan: DUT run done; tests/socketcan/checks.sh runs dut_check.py on the host"
