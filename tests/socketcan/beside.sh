#!/usr/bin/env bash
# What the SocketCAN suite does on the host while rt/vcan-vm runs it (rt/vcan-vm --beside):
# reads the monitor's page in headless Chromium, which under emulation took 89 s and failed to
# start on a loaded machine. supervision.sh in the guest serves the page on the forwarded port,
# asks by writing supervision/page-wanted into the shared output directory and waits for
# supervision/page-done (monitor_page.py's exit code; its output in page.out, the cells in
# page.json). Ends when rt/vcan-vm stops it.
set -uo pipefail
cd "$(dirname "$0")/../.."
dir=$RIG_SIM_VM_OUT/supervision
while :; do
    if [ -e "$dir/page-wanted" ] && [ ! -e "$dir/page-done" ]; then
        python3 tests/socketcan/monitor_page.py "http://$RIG_SIM_VM_FORWARD_HOST/" "$dir/page.json" \
            > "$dir/page.out" 2>&1
        echo $? > "$dir/page-done.tmp" && mv "$dir/page-done.tmp" "$dir/page-done"
    fi
    sleep 0.2
done
