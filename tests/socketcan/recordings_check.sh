#!/usr/bin/env bash
# The SocketCAN suite's recordings, read where Python runs at full speed (after the VM, on the
# host): the scenario and commands runs' recording.mcap by the mcap library against its can.log and samples.csv (the
# scenario's sent frames also against candump's capture of the bus), each recording.mf4 by
# asammdf against the same, its bus logging decoded by asammdf with the run's DBC against
# python cantools' decoding of can.log. OUT is the suite's output directory (run.sh's).
#   tests/socketcan/recordings_check.sh OUT
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1
fail() { echo "socketcan: FAIL: $*" >&2; exit 1; }
[ -d "$out/scenario/fast" ] && [ -d "$out/commands/rec" ] \
    || fail "no recordings in $out (did tests/socketcan/run.sh run to its end?)"
python3 tests/socketcan/mcap_check.py "$out/scenario/fast" "$out/scenario/fast.json" "$out/scenario/bus.log" \
    || fail "mcap_check.py: the scenario run's recording.mcap does not match"
python3 tests/socketcan/mf4_check.py "$out/scenario/fast" "$out/scenario/fast.json" config/rig.dbc \
    || fail "mf4_check.py: the scenario run's recording.mf4 does not match"
python3 tests/socketcan/mcap_check.py "$out/commands/rec" "$out/commands/report.json" \
    || fail "mcap_check.py: the commands run's recording.mcap does not match"
python3 tests/socketcan/mf4_check.py "$out/commands/rec" "$out/commands/report.json" config/rig.dbc \
    || fail "mf4_check.py: the commands run's recording.mf4 does not match"
echo "socketcan: recordings check passed (2 runs, MCAP and MDF4)"
