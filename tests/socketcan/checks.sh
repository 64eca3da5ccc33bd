#!/usr/bin/env bash
# The SocketCAN suite's runs checked where Python runs at full speed: on the host, after the
# suite (in rt/vcan-vm the emulated CPU took 5 minutes for check.py alone). The suite's scripts
# only run the daemon against the bus and its peers and keep what they saw in OUT; these
# checks decode it with cantools, numpy, the mcap library and asammdf. OUT is the suite's
# output directory (run.sh's). Each check fails by name.
#   tests/socketcan/checks.sh OUT
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1
fail() { echo "socketcan: FAIL: $*" >&2; exit 1; }
[ -d "$out/dut" ] || fail "$out holds no finished SocketCAN suite (no dut/)"
python3 tests/socketcan/check.py "$out" "$(cat "$out/daemon-ticks")" \
    || fail "check.py: the daemon's recording does not match"
echo "socketcan: daemon check passed"
python3 tests/socketcan/scenario_check.py "$out/scenario" \
    || fail "scenario_check.py: the recording does not show the faults"
echo "socketcan: scenario check passed"
python3 tests/socketcan/commands_check.py "$out/commands" || fail "commands_check.py failed"
echo "socketcan: commands check passed"
python3 tests/socketcan/dut_check.py "$out/dut" || fail "dut_check.py (see above)"
echo "socketcan: DUT DBC on the bus passed"
tests/socketcan/recordings_check.sh "$out"
python3 tests/socketcan/supervision_check.py "$out/supervision" || fail "supervision_check.py"
python3 tests/socketcan/reaction_check.py "$out/reaction" || fail "reaction_check.py"
echo "socketcan: host checks passed"
# The checks themselves must be able to fail: each again on a copy of these outputs with one
# thing made wrong (tests/socketcan/test_checks.py).
RIG_SIM_SOCKETCAN_OUT=$out python3 -m pytest -q -p no:cacheprovider tests/socketcan/test_checks.py \
    || fail "test_checks.py: a check passed a mutated input, or failed the unchanged one"
echo "socketcan: every mutated input rejected by its check"
