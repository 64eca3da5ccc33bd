#!/usr/bin/env bash
# config/scenarios/every-fault.toml on a real vcan0: played twice in lockstep (as fast as
# possible, then at real-time pace with candump on the bus), the two --record logs must be
# byte for byte the same; scenario_check.py (on the host afterwards) checks every fault on the recording and the bus;
# then `rig-sim replay` and can-utils' canplayer each send the recording back onto vcan0 and
# candump must see its frames, in order. Needs vcan0 up; run by run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1/scenario
bin=${RIG_SIM_BIN:-target/release}
. tests/socketcan/lib.sh
mkdir -p "$out"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
play() {  # play TIME_SCALE NAME [RUN OPTIONS]
    "$bin/rig-sim" run --config tests/socketcan/vcan-suite.toml --can vcan0 --clock virtual --time-scale "$1" \
        --scenario config/scenarios/every-fault.toml --record "$out/$2" --instance "scenario-$2" \
        --report-json "$out/$2.json" "${@:3}" 2> "$out/$2.err" || fail "the $2 run exited with $? ($(tail -5 "$out/$2.err"))"
}

play 0 fast --record-format csv,mcap,mf4
dump_start "$out/bus.log"
play 1 paced
dump_stop "$out/bus.log"
# The fast run's MCAP and MDF4 files are checked after the VM, on the host
# (tests/socketcan/recordings_check.sh: Python readers are slow under emulation).
# replay reads the MCAP file's frames as it reads can.log: the same schedule, line for line.
"$bin/rig-sim" replay "$out/fast/recording.mcap" --frames all --to "$out/from-mcap.log" 2> "$out/replay-mcap.err" || fail "replay of recording.mcap exited with $? ($(cat "$out/replay-mcap.err"))"
"$bin/rig-sim" replay "$out/fast/can.log" --frames all --to "$out/from-can-log.log" 2> "$out/replay-log.err" || fail "replay of can.log exited with $? ($(cat "$out/replay-log.err"))"
cmp "$out/from-mcap.log" "$out/from-can-log.log" || fail "replay schedules differ between recording.mcap and can.log"
echo "socketcan: replay from recording.mcap gives can.log's schedule ($(wc -l < "$out/from-mcap.log") frames)"
cmp "$out/fast/can.log" "$out/paced/can.log" || fail "can.log differs between two lockstep runs"
cmp "$out/fast/samples.csv" "$out/paced/samples.csv" || fail "samples.csv differs between two lockstep runs"
echo "socketcan: two lockstep runs recorded the same $(wc -l < "$out/fast/can.log") frames and $(($(wc -l < "$out/fast/samples.csv") - 1)) samples"

# Replay the recording at its own pace; candump must see exactly its sent frames, in order.
dump_start "$out/replay-bus.log"
"$bin/rig-sim" replay "$out/paced/can.log" --can vcan0 2> "$out/replay.err" || fail "replay exited with $? ($(cat "$out/replay.err"))"
dump_stop "$out/replay-bus.log"
cat "$out/replay.err" >&2

# canplayer (can-utils) reads the log too, kept on one CPU as rig-sim keeps its writers: Linux
# hands a frame to the bus's other sockets through the writing CPU's backlog queue, and a
# writer that moves between CPUs can see its frames overtake each other.
dump_start "$out/canplayer-bus.log"
taskset -c 0 canplayer -I "$out/paced/can.log" || fail "canplayer could not play the recording"
dump_stop "$out/canplayer-bus.log"

echo "socketcan: scenario run done; tests/socketcan/checks.sh runs scenario_check.py on the host"
