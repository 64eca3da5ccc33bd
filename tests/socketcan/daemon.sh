#!/usr/bin/env bash
# The daemon on a real vcan0 against real peers: candump records the bus (on "any", so it
# survives vcan0 going down), cansend plays the
# firmware (good and malformed command frames), rig-probe records the daemon's own iceoryx2
# samples of the same ticks, the interface goes down and up mid-run; check.py (on the host
# afterwards, tests/socketcan/checks.sh) decodes the recording with config/rig.dbc (python
# cantools) and compares. Needs vcan0 up; run by run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1
bin=${RIG_SIM_BIN:-target/release}
. tests/socketcan/lib.sh
duration_s=24   # long enough for start-up, the commands, the outage and the recovery under TCG
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

"$bin/rig-probe" ipc --instance vcan-suite --csv "$out/ipc.csv" --count $((duration_s * 1000)) --timeout 30 2> "$out/probe.err" &
probe=$!; pids+=("$probe")
for _ in $(seq 100); do grep -q subscribed "$out/probe.err" && break; sleep 0.1; done
grep -q subscribed "$out/probe.err" || fail "rig-probe did not subscribe: $(cat "$out/probe.err")"

dump_start "$out/candump.log" any

# Lockstep at real-time pace: the VM's emulated clock makes wall-clock deadlines meaningless,
# but the frames, counters and commands are the same code path.
"$bin/rig-sim" run --config tests/socketcan/vcan-suite.toml --can vcan0 --clock virtual --time-scale 1 --duration "$duration_s" --speed 2 \
    --kick-y 0.002 --instance vcan-suite --report-json "$out/report.json" --record "$out/rec" 2> "$out/daemon.err" &
daemon=$!; pids+=("$daemon")
# Commands only once the daemon's CAN socket is open and its loop runs (start-up takes
# seconds under TCG): it says so on stderr just before the first tick.
for _ in $(seq 300); do grep -q "publishing on iceoryx2" "$out/daemon.err" && break; sleep 0.1; done
grep -q "publishing on iceoryx2" "$out/daemon.err" || fail "the daemon did not start: $(cat "$out/daemon.err")"

cansend vcan0 200#C409000000000010   # SPEED_CMD 2.5 m/s, counter 1: applied
cansend vcan0 200#C409000000000010   # the same counter again: stale
cansend vcan0 200#C409               # DLC 2: wrong DLC
cansend vcan0 200#581B000000000020   # 7 m/s, above roller.max-speed-m-s: out of range
cansend vcan0 20F#0000000000000000   # in the command block, not in the DBC: unknown ID
cansend vcan0 202#6400000000000010   # KICK_CMD y = 1 mm, counter 1: applied
# The daemon has taken all six before the interface goes down.
until_status vcan-suite "commands applied 2, rejected 4 (CAN)"
ip link set vcan0 down
echo "socketcan: vcan0 down" >&2
# The outage itself lasts a second (a stimulus, not a wait for readiness): check.py sees the
# gap and the socket's reopening.
sleep 1
ip link set vcan0 up
echo "socketcan: vcan0 up again" >&2

wait "$daemon" || fail "the daemon exited with $? (stderr: $(cat "$out/daemon.err"))"
wait "$probe" || fail "rig-probe exited with $?"
dump_stop "$out/candump.log"
echo $((duration_s * 1000)) > "$out/daemon-ticks"   # the ticks asked for, at 1 kHz
echo "socketcan: daemon run done; tests/socketcan/checks.sh runs check.py on the host"
