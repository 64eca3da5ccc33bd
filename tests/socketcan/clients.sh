#!/usr/bin/env bash
# The client kit on a real vcan0: rigsim.CanRig decodes the daemon's frames and its commands
# are applied (canrig.py). Needs vcan0 up and the rigsim package installed; run by run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1/clients
mkdir -p "$out"
python3 tests/socketcan/canrig.py "$out"
