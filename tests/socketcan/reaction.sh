#!/usr/bin/env bash
# Reaction latency on a real vcan0: the daemon runs tests/data/e2e.toml, whose mapping declares
# [reaction.brake] (from the clamp closing, sent on change in RIG_EVENT, to the first valid
# DRIVE_CMD asking for less than 2.5 m/s). A Python DUT (reaction_dut.py) answers each closing
# 20 ms and then 60 ms after it saw it (and, half-way, sends a speed that is no answer); the shell closes and opens the clamp with `rig-sim ctl`.
# reaction_check.py (on the host, after the suite) holds the rig's latencies to candump's
# kernel timestamps (never shorter, longer by a tick's compute time at most), and the budget: reaction.brake.p99=50ms fails (exit 4,
# named), reaction.brake.p50=80ms and reaction.brake.unanswered.max=0 pass; `ctl status`'s
# reaction line and `rig-sim monitor`'s /api/rx (fetched once the daemon has ended) must agree
# with the report.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1/reaction
bin=${RIG_SIM_BIN:-target/release}
cfg=tests/data/e2e.toml
answers=6
. tests/socketcan/lib.sh
mkdir -p "$out"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

dump_start "$out/candump.log"
python3 tests/socketcan/reaction_dut.py "$out/answers.json" "$out/go" "$answers" > "$out/dut.out" 2>&1 &
dut=$!; pids+=("$dut")
"$bin/rig-sim" monitor --instance vcan-react --listen 127.0.0.1:0 --duration 600 2> "$out/monitor.err" &
monitor=$!; pids+=("$monitor")
until_line "$out/dut.out" ready "$dut"
until_line "$out/monitor.err" "serving http://" "$monitor"
port=$(sed -n 's|^rig-sim monitor: serving http://[^ ]*:\([0-9]*\)/ .*|\1|p' "$out/monitor.err")
"$bin/rig-sim" run --config "$cfg" --can vcan0 --clock virtual --time-scale 1 \
    --duration 300 --speed 3 --instance vcan-react --report-json "$out/report.json" \
    --budget reaction.brake.p99=50ms,reaction.brake.p50=80ms,reaction.brake.unanswered.max=0 \
    2> "$out/daemon.err" &
daemon=$!; pids+=("$daemon")
until_line "$out/daemon.err" "publishing on iceoryx2" "$daemon" 300
touch "$out/go"
for i in $(seq "$answers"); do
    "$bin/rig-sim" ctl vcan-react set gimbal locked > /dev/null
    until_line "$out/dut.out" "answered $i\$" "$dut" 600
    "$bin/rig-sim" ctl vcan-react set gimbal free > /dev/null
done
wait "$dut" || fail "reaction_dut.py failed: $(cat "$out/dut.out")"
until_taken vcan-react $((2 * answers)) "$daemon"
"$bin/rig-sim" ctl vcan-react status > "$out/status.txt"
dump_stop "$out/candump.log"
kill -TERM "$daemon"
status=0
wait "$daemon" || status=$?
[ "$status" = 4 ] || fail "the daemon exited with $status, not 4 (a failed budget): $(tail -5 "$out/daemon.err")"
curl -sf "http://127.0.0.1:$port/api/rx" > "$out/rx_monitor.json" || fail "the monitor's /api/rx: $(tail -5 "$out/monitor.err")"
kill -INT "$monitor"; wait "$monitor" || fail "the monitor exited with $?: $(tail -5 "$out/monitor.err")"
echo "socketcan: reaction run done ($answers answers; the daemon failed the p99 budget as it must); tests/socketcan/reaction_check.py checks it on the host"
