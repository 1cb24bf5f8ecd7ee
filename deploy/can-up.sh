#!/usr/bin/env bash
# Brings up a real CAN interface for hapnet (run as root).
# Usage: deploy/can-up.sh can0 [bitrate] [data-bitrate|none] [restart-ms] [txqueuelen]
#   classic CAN at 1 Mbit/s:  deploy/can-up.sh can0 1000000 none
#   CAN FD 1 / 5 Mbit/s:      deploy/can-up.sh can0 1000000 5000000
# restart-ms lets the controller recover from bus-off by itself (hapnet still goes safe and
# reports it); a short txqueuelen keeps stale frames from piling up behind unpowered drives.
set -euo pipefail
iface="${1:?usage: can-up.sh IFACE [bitrate] [dbitrate|none] [restart-ms] [txqueuelen]}"
bitrate="${2:-1000000}"
dbitrate="${3:-none}"
restart_ms="${4:-100}"
txqueuelen="${5:-32}"
ip link set "$iface" down 2>/dev/null || true
if [ "$dbitrate" = "none" ]; then
  ip link set "$iface" type can bitrate "$bitrate" restart-ms "$restart_ms"
else
  ip link set "$iface" type can bitrate "$bitrate" dbitrate "$dbitrate" fd on restart-ms "$restart_ms"
  ip link set "$iface" mtu 72
fi
ip link set "$iface" txqueuelen "$txqueuelen"
ip link set "$iface" up
ip -details link show "$iface"
