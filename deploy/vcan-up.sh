#!/usr/bin/env bash
# Creates a virtual CAN interface (needs the vcan kernel module; run as root).
# Usage: deploy/vcan-up.sh [vcan0] [fd]     ("fd" sets MTU 72 for CAN FD frames)
set -euo pipefail
iface="${1:-vcan0}"
modprobe vcan 2>/dev/null || { echo "vcan-up: no vcan module in this kernel" >&2; exit 1; }
ip link show "$iface" >/dev/null 2>&1 || ip link add dev "$iface" type vcan
if [ "${2:-}" = "fd" ]; then ip link set "$iface" mtu 72; fi
ip link set "$iface" up
ip -details link show "$iface"
