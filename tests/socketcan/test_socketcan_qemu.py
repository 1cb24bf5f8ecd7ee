#!/usr/bin/python3
"""SocketCAN for real: boots Debian's own kernel under qemu (software emulation) with a minimal
initramfs (tests/socketcan/build_initramfs.sh) in which vcan0 exists, runs hapnet-drives and
hapnet-slave on socketcan:vcan0 with candump -L recording the bus, and checks the recording:
the CANopen boot of the five drives (NMT reset communication, boot-up, SDO downloads with their
replies, NMT start), the cycle (SYNC, one RPDO per drive per cycle, one TPDO per drive per
SYNC), the CiA 402 enable sequence, and the injected fault of axis 2 with the node's reaction
(quick stop to the enabled drives), plus the node's log and statistics.

The host kernel has no AF_CAN, hence the VM. Inside it programs run several times slower than
natively, so the checks are on frames and their order, not on timing.

Usage: test_socketcan_qemu.py --build BUILD_DIR --source SOURCE_DIR --cache CACHE_DIR
Exit code 0 on success, 1 on a failed check, 2 on a set-up error, 77 (CTest skip) when qemu,
the kernel package or the host packages cannot be obtained. Stdlib only.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
import itest  # noqa: E402
from itest import check  # noqa: E402

SKIP = 77
NODES = [1, 2, 3, 4, 5]
FAULT_AXIS = 2                  # --fault-axis given to hapnet-drives inside the VM
FAULT_NODE = NODES[FAULT_AXIS - 1]
FAULT_AT_S = 3.0                # --fault-at: seconds after the first NMT start
DURATION_S = 6.0                # hapnet-slave --duration inside the VM
RATE_HZ = 500                   # classic CAN, 5 axes: 1 kHz exceeds the bus (1205 us per cycle)
DEADLINE_S = 180.0              # whole test (CTest TIMEOUT is 400 s)
BUILD_TIMEOUT_S = 120.0         # first run downloads and unpacks the kernel (~70 MB)
# SYNCs required after NMT start: enough cycles on both sides of the fault (at 3 s of a 6 s run)
# for the checks of the loop below. Not the rate: the guest runs under pure emulation (no KVM),
# and its loop overruns by the host's speed. 500 Hz for 6 s is 3 000 cycles nominal; on a loaded
# hour of this VM the guest managed 414-480 in three runs in a row (2026-12-21).
MIN_CYCLES = 200
FAULT_REACTION_CYCLES = 5       # the quick stop must come within this many cycles of the EMCY
EMCY_INJECTED = 0x2310          # continuous over-current, what hapnet-drives sends

# SDO downloads the node writes to every drive (drive::ConfigurationRequests), in order, and
# the only SDO requests it may send at all:
# (command byte, index, subindex, value, size). The command byte is 0x2F/0x2B/0x23 for 1/2/4
# bytes; the value is little-endian in bytes 4..4+size-1.
def expected_sdos(n):
    rpdo, tpdo = 0x200 + n, 0x180 + n
    return [
        (0x2F, 0x6060, 0, 10, 1),                    # modes of operation = CST (10)
        (0x23, 0x1400, 1, 0x80000000 | rpdo, 4),     # RPDO1 COB-ID, disabled
        (0x2F, 0x1600, 0, 0, 1),                     # clear RPDO1 mapping
        (0x23, 0x1600, 1, 0x60400010, 4),            # map controlword
        (0x23, 0x1600, 2, 0x60710010, 4),            # map target torque
        (0x2F, 0x1600, 0, 2, 1),                     # RPDO1 mapping count
        (0x2F, 0x1400, 2, 1, 1),                     # RPDO1 synchronous
        (0x23, 0x1400, 1, rpdo, 4),                  # RPDO1 enabled
        (0x23, 0x1800, 1, 0x80000000 | tpdo, 4),     # TPDO1 COB-ID, disabled
        (0x2F, 0x1A00, 0, 0, 1),                     # clear TPDO1 mapping
        (0x23, 0x1A00, 1, 0x60410010, 4),            # map statusword
        (0x23, 0x1A00, 2, 0x60640020, 4),            # map position actual
        (0x23, 0x1A00, 3, 0x60770010, 4),            # map torque actual
        (0x2F, 0x1A00, 0, 3, 1),                     # TPDO1 mapping count
        (0x2F, 0x1800, 2, 1, 1),                     # TPDO1 every SYNC
        (0x23, 0x1800, 1, tpdo, 4),                  # TPDO1 enabled
        (0x2B, 0x1017, 0, 10, 2),                    # heartbeat producer 10 ms
        # slave-can.yaml's limits, written so that the drive enforces them if the host dies:
        (0x23, 0x607D, 1, (-5000000) & 0xFFFFFFFF, 4),  # software position limit min, -0.05 m
        (0x23, 0x607D, 2, 5000000, 4),               # max, +0.05 m (1e8 counts per m)
        (0x2B, 0x6072, 0, 65535, 2),                 # max torque: 10 A x 33 N/A of 5 N, clamped
    ]


def sdo_bytes(cs, index, sub, value, size):
    return bytes([cs, index & 0xFF, index >> 8, sub]) + value.to_bytes(4, "little")[:size]


def skip(why):
    print("SKIP: " + why, flush=True)
    sys.exit(SKIP)


def setup_error(why):
    print("SET-UP ERROR: " + why, flush=True)
    sys.exit(2)


class Frame:
    __slots__ = ("pos", "t", "id", "eff", "data", "line")

    def __init__(self, pos, t, can_id, eff, data, line):
        self.pos, self.t, self.id, self.eff, self.data, self.line = pos, t, can_id, eff, data, line

    def u16(self, at=0):
        return self.data[at] | (self.data[at + 1] << 8)


CANDUMP_RE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#([0-9A-Fa-f]*)$")


def section(lines, name):
    begin, end = "===%s-BEGIN===" % name, "===%s-END===" % name
    try:
        a = lines.index(begin)
        b = lines.index(end, a)
    except ValueError:
        return None
    return lines[a + 1:b]


def parse_candump(lines):
    frames, bad = [], []
    for line in lines:
        m = CANDUMP_RE.match(line)
        if not m:
            if line.strip():
                bad.append(line)
            continue
        if m.group(2) != "vcan0":
            bad.append(line)
            continue
        ident = m.group(3)
        frames.append(Frame(len(frames), float(m.group(1)), int(ident, 16), len(ident) == 8,
                            bytes.fromhex(m.group(4)), line))
    return frames, bad


def show(label, frame):
    print("        %-34s %s" % (label, frame.line if frame else "(none)"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--cache", required=True)
    args = ap.parse_args()
    t0 = time.monotonic()
    build, source, cache = (os.path.abspath(p) for p in (args.build, args.source, args.cache))
    here = os.path.dirname(os.path.abspath(__file__))
    if itest.executables(build, ("drives", "slave")) is None:
        return 2
    os.makedirs(cache, exist_ok=True)

    # 1. Kernel and initramfs.
    env = dict(os.environ, HAPNET_VM_DURATION_S=str(DURATION_S), HAPNET_VM_FAULT_AT_S=str(FAULT_AT_S),
               HAPNET_VM_FAULT_AXIS=str(FAULT_AXIS), HAPNET_VM_RATE_HZ=str(RATE_HZ))
    print("building the kernel + initramfs in %s" % cache, flush=True)
    try:
        r = subprocess.run(["/bin/bash", os.path.join(here, "build_initramfs.sh"), cache, build, source],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           timeout=BUILD_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        setup_error("build_initramfs.sh took longer than %.0f s" % BUILD_TIMEOUT_S)
    sys.stdout.write(r.stderr)
    if r.returncode == SKIP:
        skip("build_initramfs.sh could not obtain what it needs (see above)")
    if r.returncode != 0:
        setup_error("build_initramfs.sh failed with exit code %d" % r.returncode)
    vmlinuz, initrd = os.path.join(cache, "vmlinuz"), os.path.join(cache, "initrd.gz")
    qemu = "/usr/bin/qemu-system-x86_64"
    if not os.access(qemu, os.X_OK):
        skip("%s not available" % qemu)
    print("build: %.1f s" % (time.monotonic() - t0), flush=True)

    # 2. Boot. No KVM: pure emulation (TCG).
    cmd = [qemu, "-nographic", "-no-reboot", "-m", "1024", "-nic", "none",
           "-kernel", vmlinuz, "-initrd", initrd, "-append", "console=ttyS0 quiet panic=-1"]
    budget = DEADLINE_S - (time.monotonic() - t0)
    print("booting: %s (timeout %.0f s)" % (" ".join(cmd), budget), flush=True)
    t_boot = time.monotonic()
    timed_out = False
    try:
        q = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=budget)
        console_bytes = q.stdout
    except subprocess.TimeoutExpired as e:
        timed_out = True
        console_bytes = e.stdout or b""
    except OSError as e:
        skip("cannot run qemu: %s" % e)
    console = console_bytes.decode("utf-8", errors="replace").replace("\r", "")
    with open(os.path.join(cache, "console.log"), "w") as f:
        f.write(console)
    lines = console.split("\n")
    print("qemu: %.1f s, %d console lines (saved to %s/console.log)"
          % (time.monotonic() - t_boot, len(lines), cache), flush=True)
    if timed_out or "===VM-DONE===" not in lines:
        print("\n".join(l for l in lines if not l.startswith("("))[-6000:])
        print("FAIL: the VM %s" % ("timed out" if timed_out else "did not reach ===VM-DONE==="))
        return 1
    for l in lines:
        if l.startswith("===VM-ERROR==="):
            check(False, "VM set-up: " + l)

    slave_err = "\n".join(section(lines, "SLAVE-STDERR") or [])
    slave_out = "\n".join(section(lines, "SLAVE-STDOUT") or [])
    drives_log = "\n".join(section(lines, "DRIVES-LOG") or [])
    print("--- hapnet-slave stdout (spdlog) ---\n" + slave_out)
    print("--- hapnet-slave stderr ---\n" + slave_err)
    print("--- hapnet-drives ---\n" + drives_log)
    print("--- checks ---")

    dump = section(lines, "CANDUMP")
    if not check(dump is not None, "candump section present"):
        return 1
    frames, bad = parse_candump(dump)
    print("        candump: %d frames" % len(frames))
    check(len(bad) <= 5, "candump lines all parse (%d do not%s)" % (len(bad), (": " + repr(bad[:3])) if bad else ""))
    check(any(l.startswith("===SLAVE-RC=0===") for l in lines), "hapnet-slave exited with 0")

    # vcan0 itself, via can-utils only.
    probe = [f for f in frames if f.eff and f.id == 0x1FFFFFFF and f.data == bytes.fromhex("C0FFEE")]
    check(len(probe) == 1, "cansend's frame 1FFFFFFF#C0FFEE recorded by candump (vcan0 works)")

    # 3. Boot of each drive.
    print("  boot sequence")
    starts = {}
    last_boot_reply = -1
    prev_node_done = -1
    for n in NODES:
        reset = next((f for f in frames if f.id == 0 and f.data == bytes([0x82, n])), None)
        if not check(reset is not None, "node %d: NMT reset communication 000#82%02X" % (n, n)):
            continue
        check(reset.pos > prev_node_done, "node %d: reset after node %d finished its boot" % (n, n - 1))
        bootup = next((f for f in frames[reset.pos:] if f.id == 0x700 + n and f.data == b"\x00"), None)
        if not check(bootup is not None, "node %d: boot-up %03X#00 after the reset" % (n, 0x700 + n)):
            continue
        reqs = [f for f in frames[bootup.pos:] if f.id == 0x600 + n]
        exp = expected_sdos(n)
        ok_reqs = len(reqs) >= len(exp)
        answered = 0
        for k, e in enumerate(exp):
            if k >= len(reqs):
                break
            want = sdo_bytes(*e)
            req = reqs[k]
            if len(req.data) != 8 or req.data[:len(want)] != want:
                ok_reqs = False
                print("        node %d SDO %d: expected %s..., got %s" % (n, k, want.hex().upper(), req.line))
                continue
            nxt = reqs[k + 1].pos if k + 1 < len(reqs) else len(frames)
            reply = next((f for f in frames[req.pos + 1:nxt] if f.id == 0x580 + n), None)
            if reply is not None and len(reply.data) == 8 and reply.data[0] == 0x60 and reply.data[1:4] == want[1:4]:
                answered += 1
                last_boot_reply = max(last_boot_reply, reply.pos)
                if k == len(exp) - 1:
                    prev_node_done = reply.pos
            else:
                print("        node %d SDO %04X:%02X: no 60 reply before the next request (%s)"
                      % (n, e[1], e[2], reply.line if reply else "none"))
        check(ok_reqs and len(reqs) == len(exp),
              "node %d: the %d SDO downloads to %03X in order with the expected bytes (got %d requests)"
              % (n, len(exp), 0x600 + n, len(reqs)))
        check(answered == len(exp), "node %d: every download answered by %03X#60<index><sub> (%d/%d)"
              % (n, 0x580 + n, answered, len(exp)))
        start = next((f for f in frames if f.id == 0 and f.data == bytes([0x01, n])), None)
        if check(start is not None, "node %d: NMT start 000#01%02X" % (n, n)):
            starts[n] = start
        if n in (1, FAULT_NODE):
            show("node %d NMT reset" % n, reset)
            show("node %d boot-up" % n, bootup)
            for k in (0, 3, 11, 16):
                if k < len(reqs):
                    nxt = reqs[k + 1].pos if k + 1 < len(reqs) else len(frames)
                    show("node %d SDO %04X:%02X" % (n, exp[k][1], exp[k][2]), reqs[k])
                    show("  reply", next((f for f in frames[reqs[k].pos + 1:nxt] if f.id == 0x580 + n), None))
            show("node %d NMT start" % n, starts.get(n))
    if len(starts) != len(NODES):
        return report(t0)
    # Nothing but the configured objects, over the whole capture (no vendor object, no write
    # after the boot).
    configured = {(e[1], e[2]) for e in expected_sdos(1)}
    touched = {(f.u16(1), f.data[3]) for f in frames
               if 0x601 <= f.id <= 0x67F and len(f.data) == 8}
    check(touched == configured,
          "the node's SDO requests address exactly the configured objects (extra %s, missing %s)"
          % (sorted("%04X:%02X" % k for k in touched - configured),
             sorted("%04X:%02X" % k for k in configured - touched)))
    first_start = min(s.pos for s in starts.values())
    check(first_start > last_boot_reply, "NMT start only after the last SDO reply of the last drive")

    # 4. The cycle.
    print("  cycle")
    node_ids = {0x000, 0x080} | {0x200 + n for n in NODES} | {0x600 + n for n in NODES}
    syncs = [f for f in frames if f.id == 0x080 and not f.eff]
    check(all(len(s.data) == 0 for s in syncs), "every SYNC is 080# with no data (%d SYNCs)" % len(syncs))
    syncs = [s for s in syncs if s.pos > first_start]
    check(len(syncs) >= MIN_CYCLES, "%d SYNCs after NMT start (at least %d)" % (len(syncs), MIN_CYCLES))
    print("        (information) the guest's loop: %d SYNCs in %.0f s at a nominal %d Hz (%.0f%%)"
          % (len(syncs), DURATION_S, RATE_HZ, 100.0 * len(syncs) / (DURATION_S * RATE_HZ)))
    if len(syncs) < 2:
        return report(t0)
    # Activation: after NMT start the node sends SYNC (again every 5 ms) until every drive has
    # answered with a TPDO; then the loop: RPDOs to every drive, then SYNC, every cycle.
    first_rpdo = next((f for f in frames if f.id == 0x200 + NODES[0] and f.pos > first_start), None)
    if not check(first_rpdo is not None, "RPDOs after NMT start"):
        return report(t0)
    activation = [s for s in syncs if s.pos < first_rpdo.pos]
    act_other = [f for f in frames[first_start:first_rpdo.pos]
                 if f.id in node_ids and not f.eff and f.id != 0x080 and f.id != 0]
    check(len(activation) >= 1 and not act_other,
          "activation: %d SYNC(s) and nothing else from the node before its first RPDO" % len(activation))
    loop_syncs = [s for s in syncs if s.pos >= activation[-1].pos] if activation else syncs
    bad_cycles = 0
    for a, b in zip(loop_syncs, loop_syncs[1:]):
        between = [f.id for f in frames[a.pos + 1:b.pos] if f.id in node_ids and not f.eff]
        if between != [0x200 + n for n in NODES]:
            bad_cycles += 1
            if bad_cycles <= 3:
                print("        between SYNCs at %.6f and %.6f the node sent %s"
                      % (a.t, b.t, [hex(i) for i in between]))
    check(bad_cycles == 0, "between consecutive SYNCs the node sends exactly RPDOs %s (%d cycles, %d not)"
          % ("/".join("%03X" % (0x200 + n) for n in NODES), len(loop_syncs) - 1, bad_cycles))
    tpdos, rpdos = {}, {}
    for n in NODES:
        tpdos[n] = [f for f in frames if f.id == 0x180 + n and not f.eff]
        rpdos[n] = [f for f in frames if f.id == 0x200 + n and not f.eff]
        check(all(len(f.data) == 8 for f in tpdos[n]) and all(len(f.data) == 4 for f in rpdos[n]),
              "node %d: TPDOs %03X have 8 bytes, RPDOs %03X 4 bytes" % (n, 0x180 + n, 0x200 + n))
        # One TPDO per SYNC, each after its SYNC (under emulation a reply may come after the
        # next SYNC, so this counts, in order, rather than looking inside each cycle).
        causal = len(tpdos[n]) == len(syncs) and all(t.pos > s.pos for t, s in zip(tpdos[n], syncs))
        check(causal, "node %d: one TPDO %03X per SYNC, the k-th after the k-th SYNC (%d TPDOs, %d SYNCs)"
              % (n, 0x180 + n, len(tpdos[n]), len(syncs)))
    prompt = 0
    for a, b in zip(syncs, syncs[1:]):
        ids = sorted(f.id for f in frames[a.pos + 1:b.pos] if 0x181 <= f.id <= 0x180 + max(NODES))
        prompt += ids == [0x180 + n for n in NODES]
    print("        (information) cycles with all %d TPDOs before the next SYNC: %d of %d"
          % (len(NODES), prompt, len(syncs) - 1))
    s0 = syncs[1]
    show("a cycle: SYNC", s0)
    for f in frames[s0.pos + 1:s0.pos + 12]:
        show("", f)

    # 5. CiA 402 enable sequence.
    print("  enable sequence")
    for n in NODES:
        cws = [(f.pos, f.u16()) for f in rpdos[n]]
        sws = [(f.pos, f.u16()) for f in tpdos[n]]
        dedup_cw = [v for k, (_, v) in enumerate(cws) if k == 0 or cws[k - 1][1] != v]
        dedup_sw = [v for k, (_, v) in enumerate(sws) if k == 0 or sws[k - 1][1] != v]
        print("        node %d controlwords %s, statuswords %s" % (
            n, " ".join("%04X" % v for v in dedup_cw), " ".join("%04X" % v for v in dedup_sw)))
        check(dedup_cw[:3] == [0x06, 0x07, 0x0F],
              "node %d: controlword 0600 -> 0700 -> 0F00 (shutdown, switch on, enable operation)" % n)

        def first(seq, pred, after=-1):
            return next((p for p, v in seq if p > after and pred(v)), None)
        sw_ready = first(sws, lambda v: v & 0x6F == 0x21)
        sw_on = first(sws, lambda v: v & 0x6F == 0x23)
        sw_enabled = first(sws, lambda v: v == 0x37)
        cw_on = first(cws, lambda v: v == 0x07)
        cw_enable = first(cws, lambda v: v == 0x0F)
        check(sw_enabled is not None, "node %d: statusword reaches 3700 (Operation Enabled)" % n)
        check(None not in (sw_ready, sw_on, cw_on, cw_enable) and sw_ready < cw_on < sw_on < cw_enable < sw_enabled,
              "node %d: each controlword step follows the statusword before it "
              "(3100 < 0700 < 3300 < 0F00 < 3700)" % n)
        if n in (1, FAULT_NODE):
            for label, pos in (("0700 after ready", cw_on), ("0F00 after switched on", cw_enable),
                               ("statusword 3700", sw_enabled)):
                show("node %d %s" % (n, label), frames[pos] if pos is not None else None)

    # 6. The injected fault and the node's reaction.
    print("  fault of axis %d (node %d)" % (FAULT_AXIS, FAULT_NODE))
    emcys = [f for f in frames if 0x081 <= f.id <= 0x0FF and not f.eff]
    for e in emcys:
        show("EMCY", e)
    mine = [e for e in emcys if e.id == 0x080 + FAULT_NODE and len(e.data) == 8 and e.u16() == EMCY_INJECTED]
    check(len(emcys) == 1 and len(mine) == 1,
          "exactly one EMCY on the bus, %03X#1023... (code 0x%04X) from node %d"
          % (0x080 + FAULT_NODE, EMCY_INJECTED, FAULT_NODE))
    if not mine:
        return finish(t0, lines, slave_out, slave_err)
    emcy = mine[0]
    dt = emcy.t - starts[FAULT_NODE].t
    check(FAULT_AT_S - 0.05 <= dt <= FAULT_AT_S + 1.5,
          "EMCY %.3f s after the NMT start (--fault-at %.1f)" % (dt, FAULT_AT_S))
    faulted = next((f for f in tpdos[FAULT_NODE] if f.pos > emcy.pos and f.u16() & 0x4F == 0x08), None)
    check(faulted is not None and faulted.data[:2] == b"\x18\x00",
          "node %d: TPDO statusword shows Fault (18 00) after the EMCY" % FAULT_NODE)
    show("node %d fault statusword" % FAULT_NODE, faulted)
    before_ok = all(
        [f for f in rpdos[n] if f.pos < emcy.pos][-1].u16() == 0x0F and
        [f for f in tpdos[n] if f.pos < emcy.pos][-1].u16() == 0x37 for n in NODES)
    check(before_ok, "just before the EMCY every drive was enabled (last RPDO 0F00, last TPDO 3700)")
    after_syncs = [s for s in syncs if s.pos > emcy.pos]
    limit = after_syncs[FAULT_REACTION_CYCLES].pos if len(after_syncs) > FAULT_REACTION_CYCLES else len(frames)
    for n in NODES:
        after = [f for f in rpdos[n] if f.pos > emcy.pos]
        qs = next((f for f in after if f.u16() == 0x02), None)
        if n != FAULT_NODE:
            check(qs is not None and qs.pos < limit,
                  "node %d: quick stop RPDO %03X#0200 within %d cycles of the EMCY"
                  % (n, 0x200 + n, FAULT_REACTION_CYCLES))
            show("node %d quick stop" % n, qs)
            if qs is not None:
                qsa = next((f for f in tpdos[n] if f.pos > qs.pos and f.u16() & 0x6F == 0x07), None)
                check(qsa is not None, "node %d: the drive answers with Quick Stop Active (statusword 17 00)" % n)
        check(qs is None or all(f.u16() in (0x02, 0x00) for f in after if f.pos > qs.pos),
              "node %d: after the quick stop only 0200/0000, never enable again" % n)
        check(not any(f.u16() == 0x0F for f in after if f.pos >= limit),
              "node %d: no 0F00 more than %d cycles after the EMCY" % (n, FAULT_REACTION_CYCLES))
    return finish(t0, lines, slave_out, slave_err, frames)


def finish(t0, lines, slave_out, slave_err, frames=None):
    # 7. The node's own account.
    print("  node output")
    log = slave_out + "\n" + slave_err
    m = re.search(r"SAFE STATE \(drive fault\): (axis (\d+) \(node (\d+)[^\n]*)", log)
    check(m is not None and m.group(2) == str(FAULT_AXIS) and m.group(3) == str(FAULT_NODE),
          "the node logs its drive-fault message naming axis %d (node %d)" % (FAULT_AXIS, FAULT_NODE))
    if m:
        print("        %s (in the node's %s)" % (m.group(0), "stderr" if m.group(0) in slave_err else "stdout"))
    stats_text = "\n".join(section(lines, "STATS") or [])
    try:
        stats = json.loads(stats_text)
    except ValueError:
        check(False, "the node's statistics JSON parses")
        return report(t0)
    drive = stats.get("drive", {})
    bus = (drive.get("buses") or [{}])[0]
    check(stats.get("final_reason") == "drive fault", "stats: final_reason 'drive fault'")
    check("axis %d (node %d on socketcan:vcan0)" % (FAULT_AXIS, FAULT_NODE) in drive.get("fault", ""),
          "stats: drive.fault names axis %d on socketcan:vcan0: %r" % (FAULT_AXIS, drive.get("fault")))
    check(bus.get("name") == "socketcan:vcan0" and bus.get("state") == "error-active" and
          bus.get("tx_queue_full") == 0 and bus.get("error_frames") == 0,
          "stats: bus socketcan:vcan0 error-active, no TX queue full, no error frames: %s" % bus)
    if frames:
        node_ids = {0x000, 0x080} | {0x200 + n for n in NODES} | {0x600 + n for n in NODES}
        sent = sum(1 for f in frames if f.id in node_ids and not f.eff)
        check(bus.get("sent") == sent,
              "stats: the transport's sent count %s equals the node's frames on the bus (%d)"
              % (bus.get("sent"), sent))
        # Received: the node reads the bus at the start of every cycle and not after its last
        # one, so it must have read every drive frame recorded before the SYNC of the cycle
        # before its last one (SocketCAN delivers a frame to all sockets within the sender's
        # write), and none recorded after its own last frame (NMT pre-operational at exit).
        syncs = [f for f in frames if f.id == 0x080 and not f.eff]
        last_node = max(f.pos for f in frames if f.id in node_ids and not f.eff)
        drive_frames = [f for f in frames if not f.eff and f.id not in node_ids]
        lower = sum(1 for f in drive_frames if len(syncs) >= 3 and f.pos < syncs[-3].pos)
        upper = sum(1 for f in drive_frames if f.pos < last_node)
        rec = bus.get("received", -1)
        check(lower <= rec <= upper,
              "stats: received %s: no drive frame lost (%d recorded before the node's last full "
              "cycle, %d before its last frame)" % (rec, lower, upper))
    return report(t0)


def report(t0):
    print("total %.1f s" % (time.monotonic() - t0))
    return itest.exit_code()


if __name__ == "__main__":
    sys.exit(main())
