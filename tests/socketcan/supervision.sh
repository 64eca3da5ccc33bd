#!/usr/bin/env bash
# The device's timing on a real vcan0: the daemon runs tests/data/e2e.toml (AUTOSAR E2E on
# three sent messages and on the received DRIVE_CMD, which is supervised with on-timeout =
# "stop"); a Python DUT (supervision_dut.py, python-can) sends DRIVE_CMD every 20 ms with
# jitter, one bad CRC, one repeat and one counter jump, stops for 5 cycles, resumes.
# supervision_check.py (run on the host afterwards by tests/run.sh, where numpy is fast) holds
# the report to candump's kernel timestamps and the oracle's
# E2E checks, the roller's ramp in samples.csv to the drive's acceleration limit, and the
# budget: rx.DRIVE_CMD.timeouts.max=1 (the gap's and the end's) and rx.DRIVE_CMD.period.p99=25ms
# fail (exit 4, named), rx.DRIVE_CMD.period.p50=40ms passes. The device's timing on iceoryx2
# is read by the client kit in another process (rx_subscriber.py) and by `rig-sim monitor`
# (its /api/rx, fetched once the daemon has ended, and its page's table in headless
# Chromium, monitor_page.py): all must equal the report. Needs vcan0
# up; run by run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1/supervision
bin=${RIG_SIM_BIN:-target/release}
cfg=tests/data/e2e.toml
. tests/socketcan/lib.sh
mkdir -p "$out"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

dump_start "$out/candump.log"
# The DUT first: its Python imports take long under emulation; it sends once told to go.
python3 tests/socketcan/supervision_dut.py "$out/sent.json" "$out/go" > "$out/dut.out" 2>&1 &
dut=$!; pids+=("$dut")
python3 tests/socketcan/rx_subscriber.py vcan-sup "$out/rx_kit.json" "$out/go" > "$out/rx_kit.out" 2>&1 &
kit=$!; pids+=("$kit")
# In rt/vcan-vm the page is read on the host (tests/socketcan/beside.sh): the monitor listens
# on the port the VM forwards there.
listen=127.0.0.1:0
[ -z "${RIG_SIM_VM_FORWARD:-}" ] || listen=0.0.0.0:$RIG_SIM_VM_FORWARD
"$bin/rig-sim" monitor --instance vcan-sup --listen "$listen" --duration 600 2> "$out/monitor.err" &
monitor=$!; pids+=("$monitor")
until_line "$out/dut.out" ready "$dut"
until_line "$out/rx_kit.out" ready "$kit"
until_line "$out/monitor.err" "serving http://" "$monitor"
port=$(sed -n 's|^rig-sim monitor: serving http://[^ ]*:\([0-9]*\)/ .*|\1|p' "$out/monitor.err")
"$bin/rig-sim" run --config "$cfg" --can vcan0 --clock virtual --time-scale 1 \
    --duration 120 --speed 2 --instance vcan-sup --report-json "$out/report.json" \
    --record "$out/rec" --budget rx.DRIVE_CMD.timeouts.max=1,rx.DRIVE_CMD.period.p50=40ms,rx.DRIVE_CMD.period.p99=25ms \
    2> "$out/daemon.err" &
daemon=$!; pids+=("$daemon")
until_line "$out/daemon.err" "publishing on iceoryx2" "$daemon" 300
touch "$out/go"
wait "$dut" || fail "supervision_dut.py failed: $(cat "$out/dut.out")"
n=$(sed -n 's/^supervision_dut: sent \([0-9]*\) .*/\1/p' "$out/dut.out")
[ -n "$n" ] || fail "supervision_dut.py did not say what it sent: $(cat "$out/dut.out")"
# Every frame taken by the daemon, applied or rejected, before it stops.
until_taken vcan-sup "$n" "$daemon"
dump_stop "$out/candump.log"
kill -TERM "$daemon"
status=0
wait "$daemon" || status=$?
[ "$status" = 4 ] || fail "the daemon exited with $status, not 4 (a failed budget): $(tail -5 "$out/daemon.err")"
wait "$kit" || fail "rx_subscriber.py failed: $(cat "$out/rx_kit.out")"
# The monitor keeps the daemon's last message (its final totals) after the daemon is gone.
curl -sf "http://127.0.0.1:$port/api/rx" > "$out/rx_monitor.json" \
    || fail "the monitor's /api/rx: $(curl -s "http://127.0.0.1:$port/api/rx"; tail -5 "$out/monitor.err")"
# The page's device-timing table, in headless Chromium: on the host when in rt/vcan-vm.
started=$(date +%s)
if [ -n "${RIG_SIM_VM_FORWARD:-}" ]; then
    touch "$out/page-wanted"
    for _ in $(seq 3000); do
        [ -e "$out/page-done" ] && break
        kill -0 "$monitor" 2>/dev/null || fail "the monitor ended before the host read its page: $(tail -5 "$out/monitor.err")"
        sleep 0.1
    done
    [ -e "$out/page-done" ] || fail "the host never read the monitor's page (is rt/vcan-vm run with --beside tests/socketcan/beside.sh?)"
    [ "$(cat "$out/page-done")" = 0 ] || fail "monitor_page.py on the host: $(tail -5 "$out/page.out")"
    where="on the host, through the VM's forwarded port"
else
    python3 tests/socketcan/monitor_page.py "http://127.0.0.1:$port/" "$out/page.json" > "$out/page.out" 2>&1 \
        || fail "monitor_page.py: $(tail -5 "$out/page.out")"
    where="beside the daemon"
fi
echo "socketcan: the monitor's page read in headless Chromium $where in $(( $(date +%s) - started )) s"
kill -INT "$monitor"; wait "$monitor" || fail "the monitor exited with $?: $(tail -5 "$out/monitor.err")"
echo "socketcan: supervision run done ($n DRIVE_CMD frames; the daemon failed the timeouts budget as it must); tests/socketcan/supervision_check.py checks it on the host"
