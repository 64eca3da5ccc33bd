#!/usr/bin/env bash
# The one test command (README): installs what the tests need, builds once, runs every suite.
#   tests/run.sh            everything
# Needs: cargo, python3 (numpy is installed with pip when missing).
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== %s\n' "$*"; }

step "python packages for the independent cross-checks"
if ! python3 -c 'import numpy' 2>/dev/null; then
    python3 -m pip install --quiet --disable-pip-version-check numpy
fi
python3 -c 'import numpy; print("numpy", numpy.__version__)'

step "build (release, once; every suite reuses these binaries)"
cargo test --release --no-run --locked

step "cargo test"
cargo test --release --locked
