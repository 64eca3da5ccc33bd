#!/usr/bin/env bash
# The one test command (README): installs what the tests need, builds once, runs every suite.
#   tests/run.sh            everything
# Needs: cargo, python3, a C compiler (cc); numpy, cantools, python-can, hdrhistogram, fmpy,
# mcap (with zstandard), asammdf, autosar-e2e and the client kit (pip), can-utils, rt-tests, systemd (apt) are installed when missing.
set -euo pipefail
cd "$(dirname "$0")/.."

t0=$(date +%s)
# Each step's start and name, for the table of times printed at the end (also on a failure).
stage_names=()
stage_starts=()
step() {
    stage_names+=("${1%%:*}")
    stage_starts+=("$(date +%s)")
    printf '\n== [%4d s] %s\n' "$(( $(date +%s) - t0 ))" "$*"
}
vm_pid=""
vm_seconds=""
times_table() {
    local status=$? now i end
    [ -n "$vm_pid" ] && kill "$vm_pid" 2>/dev/null || true
    now=$(date +%s)
    printf '\n== times (s), %s\n' "$([ "$status" = 0 ] && echo "all passed" || echo "ended with exit $status")"
    for i in "${!stage_names[@]}"; do
        end=${stage_starts[$((i + 1))]:-$now}
        printf '%6d  %s\n' "$(( end - stage_starts[i] ))" "${stage_names[i]}"
    done
    [ -z "$vm_seconds" ] || printf '%6d  %s\n' "$vm_seconds" "rt/vcan-vm: the SocketCAN suite, beside the host suites (its stages above, 'socketcan: [N s]')"
    printf '%6d  total\n' "$(( now - t0 ))"
    exit "$status"
}
trap times_table EXIT

step "python packages for the independent cross-checks"
if ! python3 -c 'import numpy, scipy, cantools, can, hdrh, fmpy, mcap, zstandard, asammdf, e2e' 2>/dev/null; then
    python3 -m pip install --quiet --disable-pip-version-check numpy scipy cantools python-can hdrhistogram fmpy mcap zstandard asammdf autosar-e2e
fi
python3 -c 'import numpy, scipy, cantools; print("numpy", numpy.__version__, "scipy", scipy.__version__, "cantools", cantools.__version__)'

step "the client kit: pip install ./clients/python (rigsim, with iceoryx2's binding and pytest)"
python3 -m pip install --quiet --disable-pip-version-check "./clients/python[test]" selenium
python3 -c 'import rigsim, iceoryx2; print("rigsim", rigsim.__file__)'

step "system packages: can-utils (candump, cansend, cangen), rt-tests (cyclictest), systemd (systemd-analyze), valgrind, g++, chromium"
need=()
command -v candump >/dev/null && command -v cansend >/dev/null && command -v cangen >/dev/null || need+=(can-utils)
command -v cyclictest >/dev/null || need+=(rt-tests)
command -v systemd-analyze >/dev/null || need+=(systemd)
# librigsim's misuse test runs under valgrind; the headers compile as C++ too.
command -v valgrind >/dev/null || need+=(valgrind)
command -v c++ >/dev/null || need+=(g++)
# The monitor's browser tests: Debian's headless Chromium and its WebDriver.
{ [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; } || need+=(chromium chromium-driver)
if [ ${#need[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"; } >/dev/null
    else
        echo "run.sh: missing ${need[*]}: apt-get install ${need[*]}" >&2
        exit 1
    fi
fi

step "build the executables (release, once): rig-sim and rig-probe, all the SocketCAN suite runs"
cargo build --release --locked --bins

# Where the kernel has no vcan, the SocketCAN suite runs in rt/vcan-vm, beside the rest of the
# build and the host suites: the guest mostly waits on its paced daemons, the host suites on
# theirs, so the two overlap instead of queueing. The guest runs copies of the executables
# (cargo may link target/release's again while it builds the tests). Its output is printed
# whole when it ends.
vm_bin=target/socketcan-bin
rm -rf "$vm_bin" && mkdir -p "$vm_bin" && cp target/release/rig-sim target/release/rig-probe "$vm_bin/"
vcan_out=$(mktemp -d)
native_vcan=false
if [ "$(id -u)" = 0 ] && modprobe vcan 2>/dev/null; then
    native_vcan=true
else
    step "SocketCAN suite started in rt/vcan-vm (this kernel has no vcan), beside the host suites"
    # The monitor's page is read on the host, through a port the VM forwards
    # (tests/socketcan/beside.sh): Chromium under emulation is slow and may not start at all.
    vm_started=$(date +%s)
    RIG_SIM_BIN=$vm_bin rt/vcan-vm --keep-out "$vcan_out" --timeout 3300 --forward 18080 \
        --beside tests/socketcan/beside.sh -- tests/socketcan/run.sh > "$vcan_out.log" 2>&1 &
    vm_pid=$!
fi

# While the VM runs the SocketCAN suite on the executables, the rest is built (every suite
# reuses these binaries): the test binaries, librigsim and the FMU's library.
step "build the rest (release, once): every test binary, librigsim, the FMU's library"
cargo test --release --no-run --locked
cargo build --release --locked -p librigsim -p rig-sim-fmu

step "cargo test"
cargo test --release --locked

step "client kit: pytest against real daemons (clients/python/tests)"
python3 -m pytest -q clients/python/tests

step "FMU: rig_sim.fmu in FMPy against rig-sim lockstep runs (tests/fmu)"
python3 -m pytest -q tests/fmu

step "recordings: --record-format mcap and mf4 read by the mcap library and asammdf (tests/recording)"
python3 -m pytest -q tests/recording

step "monitor: headless Chromium against rig-sim monitor (tests/browser)"
python3 -m pytest -q tests/browser

step "SocketCAN suite (real vcan: natively where the kernel has it, else in rt/vcan-vm)"
# The suite's outputs (the runs' recordings among them) are kept in $vcan_out; their MCAP and
# MDF4 files are then read on the host, where the Python readers run at full speed.
if $native_vcan; then
    rt/vcan-up.sh vcan0
    RIG_SIM_VM_OUT=$vcan_out tests/socketcan/run.sh
else
    vm_status=0
    wait "$vm_pid" || vm_status=$?
    vm_pid=""
    # The VM's own time: up to its last line of output (the host may have come to wait for it
    # long after it ended).
    vm_seconds=$(( $(stat -c %Y "$vcan_out.log") - vm_started ))
    cat "$vcan_out.log"
    [ "$vm_status" = 0 ] || { echo "run.sh: the SocketCAN suite in rt/vcan-vm failed (exit $vm_status)" >&2; exit "$vm_status"; }
fi
step "SocketCAN suite's runs checked on the host (tests/socketcan/checks.sh): cantools against the bus and the recordings, MCAP and MDF4 by the mcap library and asammdf, device timing against candump's timestamps and the E2E oracle"
tests/socketcan/checks.sh "$vcan_out" | tee "$vcan_out/checks.out"
# What a loaded machine kept a check from showing is named, never passed in silence.
skips=$(grep -h -E '^skip |: skip ' "$vcan_out/checks.out" "$vcan_out.log" 2>/dev/null || true)
printf '\nchecks skipped, with the reason: %s\n' "$([ -n "$skips" ] && echo || echo none)"
[ -z "$skips" ] || printf '  %s\n' "$skips"
step "all suites passed"
