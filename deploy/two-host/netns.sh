#!/bin/bash
# Separate network stacks on one machine standing in for the hosts of a two-host deployment:
# a "master host", a "slave host" and an "analyzer host", each a network namespace with its own
# eth0 and address, cabled by veth pairs to a switch (a bridge in a fourth namespace). The
# addresses are those of the per-host Cyclone XML files beside this script, so the nodes run with
# the two-host configs unchanged. Nothing outside the namespaces is created or changed.
#
# Usage (root):
#   netns.sh up [--name PFX]              create PFX-master, PFX-slave, PFX-analyzer, PFX-switch
#   netns.sh down [--name PFX]            kill what runs in them and delete them
#   netns.sh cut HOST [--name PFX]        pull HOST's cable (its switch port down); HOST is
#   netns.sh restore HOST [--name PFX]    master, slave or analyzer; restore plugs it back in
#   netns.sh partition [--name PFX]       cut master and slave off from each other (isolated
#   netns.sh heal [--name PFX]            switch ports; both still reach the analyzer); undo
#   netns.sh status [--name PFX]          links and addresses
# Run a program on a host:  ip netns exec PFX-master hapnet-master -c deploy/two-host/master.yaml
# PFX defaults to "hapnet". Exit codes: 0 done, 1 failed, 2 bad usage, 77 namespaces cannot be
# made here (no root, no CAP_SYS_ADMIN, no veth or bridge support).
set -euo pipefail

HOSTS=(master slave analyzer)
declare -A ADDRESS=([master]=192.0.2.1 [slave]=192.0.2.2 [analyzer]=192.0.2.3)

usage() {
  sed -n '8,18p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[ $# -ge 1 ] || usage
cmd=$1
shift
host=""
if [ "$cmd" = cut ] || [ "$cmd" = restore ]; then
  [ $# -ge 1 ] || usage
  host=$1
  shift
  [ -n "${ADDRESS[$host]+x}" ] || { echo "netns.sh: unknown host '$host' (master, slave or analyzer)" >&2; exit 2; }
fi
name=hapnet
while [ $# -gt 0 ]; do
  case $1 in
    --name) [ $# -ge 2 ] || usage; name=$2; shift 2 ;;
    *) echo "netns.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
# Interface names are limited to 15 characters, namespace names to what a file name allows.
[[ $name =~ ^[A-Za-z0-9_-]{1,24}$ ]] || { echo "netns.sh: --name '$name' must be 1-24 of [A-Za-z0-9_-]" >&2; exit 2; }
sw="$name-switch"

exists() { ip netns list | awk '{print $1}' | grep -qx "$1"; }

down() {
  local ns failed=0
  for ns in "${HOSTS[@]/#/$name-}" "$sw"; do
    exists "$ns" || continue
    # Processes keep running in a deleted namespace (without a network): stop them first.
    local pids
    pids=$(ip netns pids "$ns" 2>/dev/null || true)
    if [ -n "$pids" ]; then
      # shellcheck disable=SC2086
      kill -TERM $pids 2>/dev/null || true
      sleep 0.5
      # shellcheck disable=SC2086
      kill -KILL $pids 2>/dev/null || true
    fi
    # Go on with the others if one cannot be deleted; report it at the end.
    ip netns delete "$ns" || failed=1
  done
  return "${failed:-0}"
}

up() {
  if [ "$(id -u)" != 0 ]; then
    echo "netns.sh: needs root to create network namespaces" >&2
    exit 77
  fi
  if ! ip netns add "$sw" 2>/dev/null; then
    if exists "$sw"; then
      echo "netns.sh: namespace $sw already exists; run 'netns.sh down --name $name' first" >&2
      exit 1
    fi
    echo "netns.sh: cannot create network namespaces here (ip netns add failed)" >&2
    exit 77
  fi
  trap 'down' ERR
  if ! ip -n "$sw" link add br0 type bridge 2>/dev/null; then
    down
    echo "netns.sh: no bridge support in this kernel" >&2
    exit 77
  fi
  ip -n "$sw" link set lo up
  ip -n "$sw" link set br0 up
  local h ns
  for h in "${HOSTS[@]}"; do
    ns="$name-$h"
    ip netns add "$ns"
    # Both ends are created inside the namespaces: the machine's own stack never sees them.
    if ! ip -n "$sw" link add "p-$h" type veth peer name eth0 netns "$ns" 2>/dev/null; then
      down
      echo "netns.sh: no veth support in this kernel" >&2
      exit 77
    fi
    ip -n "$sw" link set "p-$h" master br0
    ip -n "$sw" link set "p-$h" up
    ip -n "$ns" link set lo up
    ip -n "$ns" addr add "${ADDRESS[$h]}/24" dev eth0
    ip -n "$ns" link set eth0 up
  done
  trap - ERR
  # Wait until every switch port forwards and every host's link has carrier.
  for h in "${HOSTS[@]}"; do
    local ok=0
    for _ in $(seq 50); do
      if ip -n "$sw" -d link show "p-$h" | grep -q 'state forwarding' &&
        ip -n "$name-$h" link show eth0 | grep -q 'LOWER_UP'; then
        ok=1
        break
      fi
      sleep 0.1
    done
    if [ $ok = 0 ]; then
      down
      echo "netns.sh: the $h host's link did not come up" >&2
      exit 1
    fi
  done
  echo "netns.sh: hosts up: ${HOSTS[*]/#/$name-} (192.0.2.1-3 on eth0), switch $sw"
}

case $cmd in
  up) up ;;
  down) down ;;
  cut) ip -n "$sw" link set "p-$host" down ;;
  restore) ip -n "$sw" link set "p-$host" up ;;
  # Isolated bridge ports forward to non-isolated ports only: master and slave no longer reach
  # each other (nor resolve each other's address), while both still reach the analyzer host.
  partition | heal)
    state=$([ "$cmd" = partition ] && echo on || echo off)
    for h in master slave; do
      if ! bridge -n "$sw" link set dev "p-$h" isolated "$state"; then
        echo "netns.sh: cannot set 'isolated $state' on switch port p-$h" \
          "(bridge port isolation: Linux and iproute2 4.18 or later)" >&2
        exit 1
      fi
    done
    ;;
  status)
    for ns in "${HOSTS[@]/#/$name-}" "$sw"; do
      exists "$ns" || { echo "$ns: absent"; continue; }
      echo "== $ns"
      ip -n "$ns" -brief addr
    done
    ;;
  *) usage ;;
esac
