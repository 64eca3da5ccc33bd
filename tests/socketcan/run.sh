#!/usr/bin/env bash
# The SocketCAN suite. Runs where vcan0 exists and is up: natively after rt/vcan-up.sh, or
# inside rt/vcan-vm. tests/run.sh picks which. Every check fails loudly; nothing is skipped.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${RIG_SIM_VM_OUT:-$(mktemp -d)}
. tests/socketcan/lib.sh
ip link show dev vcan0 >/dev/null 2>&1 || fail "vcan0 does not exist"

# Python as the suite starts it a dozen times. `python3` may be a version manager's shim (a
# shell script that forks a few more before the interpreter): 6 s a process under the VM's
# emulated CPU, against 0.8 s for the interpreter itself. Its own directory goes first on PATH.
# In the guest only, python-can is kept from importing asammdf (tests/socketcan/guest-python).
py_bin=$(python3 -c 'import os, sys; print(os.path.dirname(sys.executable))') \
    || fail "python3 does not run"
export PATH="$py_bin:$PATH"
if [ -n "${RIG_SIM_VM:-}" ]; then
    export PYTHONPATH="$PWD/tests/socketcan/guest-python${PYTHONPATH:+:$PYTHONPATH}"
fi
pids=()
t0=$(date +%s)
stage() { echo "socketcan: [$(( $(date +%s) - t0 )) s] $*"; }
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done' EXIT

# 1. The bus itself: candump must see exactly what cansend puts on vcan0, standard and
#    extended IDs, in order.
dump_start "$out/bus.log"
cansend vcan0 123#DEADBEEF
cansend vcan0 7FF#0102030405060708
cansend vcan0 1ABCDEF0#11
dump_stop "$out/bus.log"
frames=$(awk '/^\(/ {print $3}' "$out/bus.log" | grep -v "^$SENTINEL_ID#" | tr '\n' ' ')
[ "$frames" = "123#DEADBEEF 7FF#0102030405060708 1ABCDEF0#11 " ] || fail "candump saw '$frames'"
echo "socketcan: bus check passed (3 frames, standard and extended IDs)"

# 2. The daemon against candump, cansend, cantools and its own iceoryx2 samples.
stage "daemon.sh"
tests/socketcan/daemon.sh "$out"

# 3. Scenarios, faults, recording and replay on the bus.
stage "scenario.sh"
tests/socketcan/scenario.sh "$out"

# 4. GIMBAL_CMD and RESET_CMD from cantools, rig-probe send and rig-probe can on the bus,
#    full queues both ways, replay of received and all frames.
stage "commands.sh"
tests/socketcan/commands.sh "$out"

# 5. The client kit's CanRig (Python): decoding and commands.
stage "clients.sh"
tests/socketcan/clients.sh "$out"

# 6. The device's timing: E2E, supervision, a timeout and its stop ramp, DUT budgets.
stage "supervision.sh"
tests/socketcan/supervision.sh "$out"
stage "reaction.sh"
tests/socketcan/reaction.sh "$out"

# 7. The device under test's own DBC: extended IDs, Motorola, CAN FD, checksums, multiplexing.
stage "dut.sh"
tests/socketcan/dut.sh "$out"

stage "done"
echo "socketcan: 7 runs done; tests/socketcan/checks.sh OUT checks them on the host"
