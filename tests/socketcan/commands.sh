#!/usr/bin/env bash
# Commands the firmware sends, on a real vcan0: GIMBAL_CMD and RESET_CMD encoded by cantools
# and sent with cansend, SPEED_CMD and GIMBAL_CMD from `rig-probe send --can`, each seen by
# `rig-sim ctl status` before the next; `rig-probe can` decodes the daemon's frames beside
# rig-probe ipc. Then full queues both ways (tx-queue-frames = 1, cangen flooding the command
# block) counted exactly, the CAN-thread design beside the default (the loop writing its own
# frames), and `rig-sim replay --frames received|all` of the recording.
# commands_check.py (on the host afterwards, tests/socketcan/checks.sh) checks it all. Needs vcan0 up; run by run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1/commands
bin=${RIG_SIM_BIN:-target/release}
. tests/socketcan/lib.sh
mkdir -p "$out"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
# The firmware's frames, encoded by cantools before anything runs (one Python start).
python3 tests/socketcan/encode.py \
    "GIMBAL_CMD clamp=1 rotor_mode=0 rotor_speed=0 counter=1" \
    "GIMBAL_CMD clamp=0 rotor_mode=1 rotor_speed=100 counter=2" \
    "RESET_CMD confirm=165 counter=1" > "$out/firmware-frames.txt"
mapfile -t cmd < "$out/firmware-frames.txt"
[ "${#cmd[@]}" = 3 ] || fail "encode.py gave ${#cmd[@]} frames"

# Until the daemon has ended: its publisher lingers after its last sample, then it is gone,
# and the probe ends with every sample read.
"$bin/rig-probe" ipc --instance vcan-cmd --csv "$out/ipc.csv" --timeout 300 2> "$out/probe.err" &
probe=$!; pids+=("$probe")
for _ in $(seq 100); do grep -q subscribed "$out/probe.err" && break; sleep 0.1; done
grep -q subscribed "$out/probe.err" || fail "rig-probe ipc did not subscribe: $(cat "$out/probe.err")"
"$bin/rig-probe" can --iface vcan0 --count 400 --timeout 30 --csv "$out/probe-can.csv" 2> "$out/probe-can.err" &
probe_can=$!; pids+=("$probe_can")
dump_start "$out/candump.log"

"$bin/rig-sim" run --config tests/socketcan/vcan-suite.toml --can vcan0 --clock virtual --time-scale 1 \
    --duration 300 --speed 2 --kick-y 0.002 --instance vcan-cmd \
    --report-json "$out/report.json" --record "$out/rec" --record-format csv,mcap,mf4 2> "$out/daemon.err" &
daemon=$!; pids+=("$daemon")
for _ in $(seq 300); do grep -q "publishing on iceoryx2" "$out/daemon.err" && break; sleep 0.1; done
grep -q "publishing on iceoryx2" "$out/daemon.err" || fail "the daemon did not start: $(cat "$out/daemon.err")"

cansend vcan0 "${cmd[0]}"
until_status vcan-cmd "gimbal locked, rotor passive"
cansend vcan0 "${cmd[1]}"
until_status vcan-cmd "gimbal free, rotor driven at 100.00 rad/s"
"$bin/rig-probe" send --can vcan0 --counter 3 free 2>> "$out/send.err" || fail "rig-probe send failed: $(cat "$out/send.err")"
until_status vcan-cmd "gimbal free, rotor passive"
"$bin/rig-probe" send --can vcan0 --counter 1 speed 1.5 2>> "$out/send.err" || fail "rig-probe send failed: $(cat "$out/send.err")"
until_status vcan-cmd "setpoint 1.500 m/s"
cansend vcan0 "${cmd[2]}"
until_status vcan-cmd "wheelset y 0.000000 m"
# Every step seen: end the run (its report and recording are written on SIGTERM).
kill -TERM "$daemon"
wait "$daemon" || fail "the daemon exited with $? ($(tail -5 "$out/daemon.err"))"
# The same run as MCAP and MDF4 (sent and received frames): checked after the VM, on the host
# (tests/socketcan/recordings_check.sh).
wait "$probe" || fail "rig-probe ipc exited with $?"
wait "$probe_can" || fail "rig-probe can exited with $? ($(cat "$out/probe-can.err"))"
dump_stop "$out/candump.log"

# Full queues: one frame each way; cangen floods the command block with 3000 frames of an
# unknown ID (each one the loop takes is rejected; the rest are lost to the full queue).
"$bin/rig-sim" run --config tests/socketcan/vcan-queue.toml --can vcan0 --clock virtual --time-scale 1 \
    --duration 20 --instance vcan-queue --report-json "$out/queue.json" 2> "$out/queue.err" &
daemon=$!; pids+=("$daemon")
for _ in $(seq 300); do grep -q "publishing on iceoryx2" "$out/queue.err" && break; sleep 0.1; done
grep -q "publishing on iceoryx2" "$out/queue.err" || fail "the queue daemon did not start: $(cat "$out/queue.err")"
cangen vcan0 -I 20F -L 8 -D i -g 0 -n 3000 || fail "cangen failed"
kill -TERM "$daemon"
wait "$daemon" || fail "the queue daemon exited with $? ($(tail -5 "$out/queue.err"))"

# The other CAN design, frames handed to the CAN thread (write-from-loop = false): every
# frame on the bus, equal to the samples of its tick (checked by commands_check.py).
"$bin/rig-probe" ipc --instance vcan-direct --csv "$out/direct-ipc.csv" --count 3000 --timeout 30 2> "$out/direct-probe.err" &
probe=$!; pids+=("$probe")
for _ in $(seq 100); do grep -q subscribed "$out/direct-probe.err" && break; sleep 0.1; done
grep -q subscribed "$out/direct-probe.err" || fail "rig-probe ipc (CAN thread) did not subscribe: $(cat "$out/direct-probe.err")"
dump_start "$out/direct-candump.log"
"$bin/rig-sim" run --config tests/socketcan/vcan-thread.toml --can vcan0 --clock virtual --time-scale 1 \
    --duration 3 --speed 2 --kick-y 0.002 --instance vcan-direct --report-json "$out/direct.json" \
    2> "$out/direct.err" || fail "the CAN-thread daemon exited with $? ($(tail -5 "$out/direct.err"))"
wait "$probe" || fail "rig-probe ipc (CAN thread) exited with $?"
dump_stop "$out/direct-candump.log"

# Replay the commands run's recording: the received frames alone, then every frame.
for which in received all; do
    dump_start "$out/replay-$which.log"
    "$bin/rig-sim" replay "$out/rec/can.log" --can vcan0 --frames "$which" --time-scale 0 \
        2> "$out/replay-$which.err" || fail "replay --frames $which exited with $? ($(cat "$out/replay-$which.err"))"
    dump_stop "$out/replay-$which.log"
done

echo "socketcan: commands run done; tests/socketcan/checks.sh runs commands_check.py on the host"
