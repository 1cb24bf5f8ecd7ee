#!/bin/bash
# Builds what tests/socketcan/test_socketcan_qemu.py boots: Debian's own kernel (which has AF_CAN
# and vcan as modules, unlike the host's) and a minimal initramfs whose /init brings up vcan0 and
# runs hapnet-drives and hapnet-slave on socketcan:vcan0, with candump recording the bus.
#
# Usage: build_initramfs.sh OUTDIR BUILD_DIR SOURCE_DIR
#   OUTDIR      cache and output: OUTDIR/vmlinuz, OUTDIR/initrd.gz (the kernel .deb is kept in
#               OUTDIR/kernel so that reruns do not download it again)
#   BUILD_DIR   hapnet build tree (BUILD_DIR/bin/hapnet-drives, BUILD_DIR/bin/hapnet-slave)
#   SOURCE_DIR  hapnet source tree (deploy/config, deploy/scenarios, deploy/dds)
# Environment (optional): HAPNET_VM_DURATION_S (hapnet-slave --duration, default 6),
#   HAPNET_VM_FAULT_AT_S (default 3.0), HAPNET_VM_FAULT_AXIS (default 2), HAPNET_VM_RATE_HZ
#   (default 500), HAPNET_VM_MAX_MISSED_TPDO (default 250), HAPNET_VM_HEARTBEAT_TIMEOUT_S
#   (default 1.0), HAPNET_VM_RPDO_TIMEOUT_S (default 1.0): supervision limits widened for
#   software emulation, see the configs written below.
# Nothing is installed from the kernel package: it is unpacked with dpkg -x. Missing host tools
# (qemu-system-x86, busybox-static, cpio, can-utils) are installed with apt-get when running as
# root. Exit code 77 (CTest skip) when the tools or the kernel cannot be obtained, 1 on other
# errors, 0 on success.
set -euo pipefail

SKIP=77
skip() { echo "build_initramfs.sh: SKIP: $*" >&2; exit "$SKIP"; }
die() { echo "build_initramfs.sh: error: $*" >&2; exit 1; }
log() { echo "build_initramfs.sh: $*" >&2; }

[ $# -eq 3 ] || die "usage: $0 OUTDIR BUILD_DIR SOURCE_DIR"
mkdir -p "$1"
OUT=$(cd "$1" && pwd)
BUILD=$(cd "$2" && pwd) || die "no build dir $2"
SRC=$(cd "$3" && pwd) || die "no source dir $3"

DURATION_S=${HAPNET_VM_DURATION_S:-6}
FAULT_AT_S=${HAPNET_VM_FAULT_AT_S:-3.0}
FAULT_AXIS=${HAPNET_VM_FAULT_AXIS:-2}
RATE_HZ=${HAPNET_VM_RATE_HZ:-500}
MISSED_TPDO=${HAPNET_VM_MAX_MISSED_TPDO:-250}
HB_TIMEOUT_S=${HAPNET_VM_HEARTBEAT_TIMEOUT_S:-1.0}
RPDO_TIMEOUT_S=${HAPNET_VM_RPDO_TIMEOUT_S:-1.0}

DRIVES_BIN=$BUILD/bin/hapnet-drives
SLAVE_BIN=$BUILD/bin/hapnet-slave
for b in "$DRIVES_BIN" "$SLAVE_BIN"; do
  [ -x "$b" ] || die "$b is missing (build hapnet first)"
done

# --- host tools -------------------------------------------------------------------------------
busybox_static() { [ -x /bin/busybox ] && ! ldd /bin/busybox >/dev/null 2>&1; }
have_tools() {
  command -v qemu-system-x86_64 >/dev/null && command -v cpio >/dev/null &&
    command -v candump >/dev/null && command -v cansend >/dev/null && busybox_static &&
    { [ -x /usr/sbin/ip ] || [ -x /sbin/ip ]; }
}
if ! have_tools; then
  if [ "$(id -u)" -ne 0 ]; then
    skip "qemu-system-x86_64, static busybox, cpio, candump/cansend or ip missing, and not root" \
         "to apt-get install qemu-system-x86 busybox-static cpio can-utils iproute2"
  fi
  log "installing qemu-system-x86 busybox-static cpio can-utils iproute2 xz-utils"
  if ! { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
           --no-install-recommends qemu-system-x86 busybox-static cpio can-utils iproute2 \
           xz-utils; } >"$OUT/apt-install.log" 2>&1; then
    tail -5 "$OUT/apt-install.log" >&2 || true
    skip "apt-get install of the host tools failed (see $OUT/apt-install.log)"
  fi
  have_tools || skip "host tools still missing after apt-get install"
fi
IP_BIN=$(command -v ip || true)
[ -n "$IP_BIN" ] || IP_BIN=/usr/sbin/ip
IP_BIN=$(readlink -f "$IP_BIN")
CANDUMP_BIN=$(readlink -f "$(command -v candump)")
CANSEND_BIN=$(readlink -f "$(command -v cansend)")

# --- kernel -----------------------------------------------------------------------------------
KDIR=$OUT/kernel
mkdir -p "$KDIR"
PKG=$(apt-cache depends linux-image-amd64 2>/dev/null |
        awk '/Depends: linux-image-[0-9]/ {print $2; exit}' || true)
DEB=""
if [ -n "$PKG" ]; then
  DEB=$(ls -1 "$KDIR/${PKG}"_*_amd64.deb 2>/dev/null | sort -V | tail -1 || true)
  if [ -z "$DEB" ]; then
    log "downloading $PKG into $KDIR"
    # apt-get download writes into the current directory; as root it warns that _apt cannot
    # write there, which is harmless.
    if ! (cd "$KDIR" && apt-get download "$PKG") >"$KDIR/download.log" 2>&1; then
      tail -3 "$KDIR/download.log" >&2 || true
    fi
    DEB=$(ls -1 "$KDIR/${PKG}"_*_amd64.deb 2>/dev/null | sort -V | tail -1 || true)
  fi
fi
if [ -z "$DEB" ]; then
  # apt-cache or the mirror unavailable: fall back to any kernel downloaded before.
  DEB=$(ls -1 "$KDIR"/linux-image-*-amd64_*_amd64.deb 2>/dev/null | sort -V | tail -1 || true)
  [ -n "$DEB" ] || skip "cannot obtain the kernel package (linux-image-amd64 -> '${PKG:-?}')"
  log "using the cached $DEB"
fi
KROOT=$KDIR/$(basename "$DEB" .deb)
if [ ! -f "$KROOT/.unpacked" ]; then
  rm -rf "$KROOT"
  dpkg -x "$DEB" "$KROOT" || die "dpkg -x $DEB failed"
  touch "$KROOT/.unpacked"
fi
VMLINUZ=$(ls -1 "$KROOT"/boot/vmlinuz-* | head -1)
[ -f "$VMLINUZ" ] || die "no vmlinuz in $DEB"
KVER=${VMLINUZ##*/vmlinuz-}
MODDIR=$KROOT/lib/modules/$KVER/kernel
cp -f "$VMLINUZ" "$OUT/vmlinuz"

# --- initramfs tree ---------------------------------------------------------------------------
ROOT=$OUT/rootfs
rm -rf "$ROOT"
mkdir -p "$ROOT"/{bin,sbin,usr/bin,usr/sbin,proc,sys,dev,tmp,run,modules,etc}

# Modules, in load order (vcan needs can-dev; can-raw needs can). Debian 12's 6.1 ships them as
# plain .ko; a .ko.xz (other kernels) is decompressed for busybox insmod.
MODULES="net/can/can net/can/can-raw drivers/net/can/dev/can-dev drivers/net/can/vcan"
for m in $MODULES; do
  name=${m##*/}
  if [ -f "$MODDIR/$m.ko" ]; then
    cp "$MODDIR/$m.ko" "$ROOT/modules/$name.ko"
  elif [ -f "$MODDIR/$m.ko.xz" ]; then
    xz -dc "$MODDIR/$m.ko.xz" >"$ROOT/modules/$name.ko"
  elif [ -f "$MODDIR/$m.ko.zst" ] && command -v zstd >/dev/null; then
    zstd -qdc "$MODDIR/$m.ko.zst" >"$ROOT/modules/$name.ko"
  else
    die "module $m(.ko|.ko.xz) not in $DEB"
  fi
done

cp /bin/busybox "$ROOT/bin/busybox"
for a in sh ash cat echo mount umount mkdir sleep kill insmod poweroff sync ls ps dmesg \
         timeout grep wc head tail date uname true false rm cp ln env; do
  ln -sf busybox "$ROOT/bin/$a"
done

# Copies a program (to PATH_IN_VM) with every library ldd lists, at the same paths.
copy_with_libs() {
  local src=$1 dst=$2
  mkdir -p "$ROOT$(dirname "$dst")"
  cp -L "$src" "$ROOT$dst"
  ldd "$src" | awk '/=> \// {print $3} /^[ \t]*\/[^ ]+ \(0x/ {print $1}' | while read -r lib; do
    [ -e "$ROOT$lib" ] && continue
    mkdir -p "$ROOT$(dirname "$lib")"
    cp -L "$lib" "$ROOT$lib"
  done
}
copy_with_libs "$IP_BIN" /usr/sbin/ip
copy_with_libs "$CANDUMP_BIN" /usr/bin/candump
copy_with_libs "$CANSEND_BIN" /usr/bin/cansend
copy_with_libs "$DRIVES_BIN" "$DRIVES_BIN"
copy_with_libs "$SLAVE_BIN" "$SLAVE_BIN"
# The dynamic loader under both names ld.so may be asked for.
for ld in /lib64/ld-linux-x86-64.so.2 /lib/x86_64-linux-gnu/ld-linux-x86-64.so.2; do
  if [ -e "$ld" ] && [ ! -e "$ROOT$ld" ]; then mkdir -p "$ROOT$(dirname "$ld")"; cp -L "$ld" "$ROOT$ld"; fi
done
echo "root:x:0:0:root:/:/bin/sh" >"$ROOT/etc/passwd"
echo "root:x:0:" >"$ROOT/etc/group"
echo "127.0.0.1 localhost hapnet-vm" >"$ROOT/etc/hosts"
echo "hapnet-vm" >"$ROOT/etc/hostname"

# Configs at their absolute source paths (the configs name each other by relative paths).
for d in deploy/config deploy/scenarios deploy/dds; do
  mkdir -p "$ROOT$SRC/$d"
done
cp "$SRC"/deploy/config/*.yaml "$ROOT$SRC/deploy/config/"
cp "$SRC"/deploy/scenarios/*.yaml "$ROOT$SRC/deploy/scenarios/"
cp "$SRC"/deploy/dds/*.xml "$ROOT$SRC/deploy/dds/"

# The node's config for the VM: slave-can.yaml on socketcan:vcan0, classic CAN, next to
# slave-can.yaml (it exists only inside the VM; a copy is left in OUTDIR).
SLAVE_CFG=$SRC/deploy/config/slave-socketcan-qemu.yaml
cat >"$ROOT$SLAVE_CFG" <<EOF
# hapnet-slave inside the qemu VM of tests/socketcan: the CAN backend on a real SocketCAN
# interface (vcan0), classic CAN at 1 Mbit/s. 5 axes at 1 kHz would need 120% of a classic bus
# (1205 us per cycle), so the loop runs at ${RATE_HZ} Hz.
# Under software emulation (one vCPU shared by the node, hapnet-drives and candump; qemu
# translating code on its first run stalls a process for up to ~0.1 s) a process falls several
# cycles behind at times, so the supervision limits are widened: only the injected fault may
# trip it. ${MISSED_TPDO} missed TPDOs (slave-can.yaml: 3), ${HB_TIMEOUT_S} s without a heartbeat (0.05 s).
base: $SRC/deploy/config/slave-can.yaml
rate_hz: ${RATE_HZ}
drive:
  can:
    max_missed_tpdo: ${MISSED_TPDO}
    heartbeat_timeout_s: ${HB_TIMEOUT_S}
    buses:
      - transport: "socketcan:vcan0"
        bitrate_bps: 1000000
        fd: false
        nodes: [1, 2, 3, 4, 5]
EOF
cp "$ROOT$SLAVE_CFG" "$OUT/slave-socketcan-qemu.yaml"
# The drives: drives-slave.yaml with only rpdo_timeout_s widened (0.1 s there), for the same
# reason: a stalled node must not make the drives fault on their own.
DRIVES_CFG=$SRC/deploy/config/drives-slave-qemu.yaml
grep -q '^rpdo_timeout_s:' "$SRC/deploy/config/drives-slave.yaml" ||
  die "deploy/config/drives-slave.yaml has no top-level rpdo_timeout_s to widen"
sed "s/^rpdo_timeout_s:.*/rpdo_timeout_s: ${RPDO_TIMEOUT_S}   # widened for qemu (tests\/socketcan)/" \
  "$SRC/deploy/config/drives-slave.yaml" >"$ROOT$DRIVES_CFG"
cp "$ROOT$DRIVES_CFG" "$OUT/drives-slave-qemu.yaml"
CYCLE_S=$(awk -v r="$RATE_HZ" 'BEGIN {printf "%.6f", 1.0 / r}')

# --- /init ------------------------------------------------------------------------------------
cat >"$ROOT/init" <<EOF
#!/bin/sh
# PID 1 of the hapnet SocketCAN test VM (written by tests/socketcan/build_initramfs.sh).
export PATH=/bin:/sbin:/usr/bin:/usr/sbin
export LD_LIBRARY_PATH=/lib/x86_64-linux-gnu:/usr/lib/x86_64-linux-gnu
export HOME=/tmp
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mkdir -p /dev/shm /dev/pts
# No tmpfs on /tmp: the build tree (and its binaries) may live under /tmp, and the
# initramfs root is already writable memory.
mount -t tmpfs tmpfs /dev/shm
mount -t tmpfs tmpfs /run
echo "===VM-INIT=== \$(uname -r)"
for m in can can-raw can-dev vcan; do
  insmod /modules/\$m.ko || echo "===VM-ERROR=== insmod \$m.ko failed"
done
/usr/sbin/ip link add dev vcan0 type vcan || echo "===VM-ERROR=== ip link add vcan0 failed"
/usr/sbin/ip link set vcan0 up
/usr/sbin/ip link set lo up
/usr/sbin/ip -details link show vcan0
echo "===VM-SETUP-DONE==="

/usr/bin/candump -L vcan0 >/candump.log 2>/candump.err &
CANDUMP=\$!
sleep 0.5
# can-utils' own frame first (extended id, nobody else uses it): proves vcan0 and candump work
# independently of hapnet.
/usr/bin/cansend vcan0 1FFFFFFF#C0FFEE || echo "===VM-ERROR=== cansend failed"
$DRIVES_BIN -c $DRIVES_CFG --transport socketcan:vcan0 \\
    --fault-at $FAULT_AT_S --fault-axis $FAULT_AXIS --cycle-period $CYCLE_S >/drives.log 2>&1 &
DRIVES=\$!
sleep 0.5
echo "===VM-SLAVE-START==="
timeout -s KILL 120 $SLAVE_BIN -c $SLAVE_CFG --no-realtime -q --duration $DURATION_S \\
    --stats-file /tmp/x.json >/slave.out 2>/slave.err
echo "===SLAVE-RC=\$?==="
sleep 0.3
kill -INT \$DRIVES 2>/dev/null
sleep 0.3
kill -INT \$CANDUMP 2>/dev/null
sleep 0.3
kill -KILL \$DRIVES \$CANDUMP 2>/dev/null
wait 2>/dev/null
sync

echo "===CANDUMP-BEGIN==="
cat /candump.log
echo "===CANDUMP-END==="
echo "===CANDUMP-STDERR-BEGIN==="
cat /candump.err
echo "===CANDUMP-STDERR-END==="
echo "===SLAVE-STDERR-BEGIN==="
cat /slave.err
echo "===SLAVE-STDERR-END==="
echo "===SLAVE-STDOUT-BEGIN==="
cat /slave.out
echo "===SLAVE-STDOUT-END==="
echo "===STATS-BEGIN==="
cat /tmp/x.json 2>/dev/null
echo
echo "===STATS-END==="
echo "===DRIVES-LOG-BEGIN==="
cat /drives.log
echo "===DRIVES-LOG-END==="
echo "===VM-DONE==="
sync
poweroff -f
EOF
chmod +x "$ROOT/init"

(cd "$ROOT" && find . | cpio -o -H newc --quiet | gzip -1) >"$OUT/initrd.gz.tmp"
mv -f "$OUT/initrd.gz.tmp" "$OUT/initrd.gz"
log "kernel $KVER ($(basename "$DEB")), initramfs $(du -h "$OUT/initrd.gz" | cut -f1)"
echo "$OUT/vmlinuz"
echo "$OUT/initrd.gz"
