#!/usr/bin/env bash
# rt/vcan-up.sh IFACE...: create (if needed) and raise virtual CAN interfaces. Needs root and a
# kernel with vcan (any distribution kernel; on one without CAN use rt/vcan-vm instead).
set -euo pipefail
[ $# -gt 0 ] || set -- vcan0
die() { echo "vcan-up: $*" >&2; exit 1; }
[ "$(id -u)" = 0 ] || die "must run as root (sudo rt/vcan-up.sh $*)"
command -v ip >/dev/null || die "ip not found: apt-get install iproute2"
if ! modprobe vcan 2>/dev/null && ! [ -d /sys/module/vcan ]; then
    die "this kernel has no vcan module (modprobe vcan failed); run the SocketCAN suite in rt/vcan-vm"
fi
for iface in "$@"; do
    if ! ip link show dev "$iface" >/dev/null 2>&1; then
        ip link add dev "$iface" type vcan || die "cannot create $iface (ip link add dev $iface type vcan)"
        # CAN FD too (MTU 72; classic frames as ever), for DBCs with CAN FD messages.
        ip link set dev "$iface" mtu 72 || die "cannot give $iface the CAN FD MTU (72)"
    fi
    ip link set up "$iface" || die "cannot raise $iface"
    echo "vcan-up: $iface is up"
done
