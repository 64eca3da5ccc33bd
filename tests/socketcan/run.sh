#!/usr/bin/env bash
# The SocketCAN suite. Runs where vcan0 exists and is up: natively after rt/vcan-up.sh, or
# inside rt/vcan-vm. tests/run.sh picks which. Every check fails loudly; nothing is skipped.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${RIG_SIM_VM_OUT:-$(mktemp -d)}
fail() { echo "socketcan: FAIL: $*" >&2; exit 1; }
ip link show dev vcan0 >/dev/null 2>&1 || fail "vcan0 does not exist"

# 1. The bus itself: candump must see exactly what cansend puts on vcan0, standard and
#    extended IDs, in order.
candump -L -n 3 vcan0 > "$out/bus.log" &
dump=$!
sleep 0.5
cansend vcan0 123#DEADBEEF
cansend vcan0 7FF#0102030405060708
cansend vcan0 1ABCDEF0#11
timeout 10 tail --pid=$dump -f /dev/null || fail "candump did not receive 3 frames within 10 s"
frames=$(awk '{print $3}' "$out/bus.log" | tr '\n' ' ')
[ "$frames" = "123#DEADBEEF 7FF#0102030405060708 1ABCDEF0#11 " ] || fail "candump saw '$frames'"
echo "socketcan: bus check passed (3 frames, standard and extended IDs)"

# 2. The daemon against candump, cansend, cantools and its own iceoryx2 samples.
tests/socketcan/daemon.sh "$out"

# 3. Scenarios, faults, recording and replay on the bus.
tests/socketcan/scenario.sh "$out"

echo "socketcan: 3 passed, 0 failed"
