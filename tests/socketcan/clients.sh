#!/usr/bin/env bash
# The client kit on a real vcan0: rigsim.CanRig decodes the daemon's frames and its commands
# are applied (canrig.py). Needs vcan0 up and the rigsim package installed; run by run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1/clients
mkdir -p "$out"
python3 tests/socketcan/canrig.py "$out"
# rigsim.testing's rig_can fixture: a held rig on vcan0 and a CAN device beside it.
python3 -m pytest -q -p no:cacheprovider --rig-sim "${RIG_SIM_BIN:-target/release}/rig-sim" \
    tests/socketcan/test_rig_can.py
echo "socketcan: rigsim.testing's rig_can passed"
