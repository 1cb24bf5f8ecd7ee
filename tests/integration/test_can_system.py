#!/usr/bin/python3
"""Integration test of the CAN path: master and slave nodes on CiA 402 drives over CAN
(cannelloni over UDP on loopback) served by hapnet-drives, with DDS between the nodes.

Scenarios, each with fresh processes, its own DDS domain, topic prefix and UDP ports:
  scenario   the paper scenario runs; the tracking bounds of the DDS test still hold
  fault      a virtual drive faults -> the slave goes safe within one cycle, naming the axis
  heartbeat  the drives stop their heartbeats -> detected within the heartbeat timeout + 1 cycle
  killed     the drives process is killed -> detected within (max_missed_tpdo + 1) cycles
  drops      3% of the TPDOs are dropped -> counted, tolerated, the node stays coupled

Each scenario is a test of its own (test_scenario, ...; one alone: pytest -k NAME).
Run: /usr/bin/python3 -m pytest -s test_can_system.py [--build BUILD] [--source SOURCE] [--keep]
"""

import json
import os
import signal
import sys
import time

import pytest

import itest

PERIOD_S = 0.001
TOLERANCE_S = 0.008  # fixed scheduling slack on this shared 2-core VM: a wakeup or the drives
                     # process can be late (6.9 ms measured once, against 0.5 ms usually)
MAX_MISSED_TPDO = 25  # deploy/config/*-can.yaml


class System:
    """Both nodes, their drives processes and (optionally) the analyzer of one scenario, with
    their configs, logs and statistics in the test's work dir."""

    def __init__(self, options, exe, work, processes, name, domain, drives_args=None,
                 slave_drives_args=None):
        self.exe = exe
        self.cfg = os.path.join(options.source, "deploy", "config")
        self.dir = work
        print("domain", domain, "prefix", "itest_can_%s_%d_" % (name, os.getpid()))
        self.domain = domain
        self.prefix = "itest_can_%s_%d_" % (name, os.getpid())
        base = 22000 + (os.getpid() % 500) * 8 + (domain % 8) * 4000 % 20000
        self.ports = {"m": (base, base + 1), "s": (base + 2, base + 3)}
        self.procs = processes()
        self.drives_args = {"m": drives_args or [], "s": slave_drives_args or []}

    def node_config(self, side):
        node_port, drive_port = self.ports[side]
        path = os.path.join(self.dir, "%s-can.yaml" % side)
        base = os.path.join(self.cfg, ("master" if side == "m" else "slave") + "-can.yaml")
        with open(path, "w") as f:
            f.write("base: %s\n" % base)
            f.write("drive:\n  can:\n    buses:\n")
            f.write("      - {transport: 'cannelloni:127.0.0.1:%d:%d', bitrate_bps: 1000000, "
                    "fd: true, data_bitrate_bps: 5000000, nodes: [1, 2, 3, 4, 5]}\n"
                    % (drive_port, node_port))
        return path

    def start_drives(self, side):
        node_port, drive_port = self.ports[side]
        cfg = os.path.join(self.cfg, "drives-%s.yaml" % ("master" if side == "m" else "slave"))
        self.procs.start("drives-" + side, [
            self.exe["drives"], "-c", cfg, "--transport",
            "cannelloni:127.0.0.1:%d:%d" % (node_port, drive_port)] + self.drives_args[side])

    def start_node(self, side, extra):
        exe = self.exe["master" if side == "m" else "slave"]
        self.procs.start(side, [
            exe, "-c", self.node_config(side), "--domain", str(self.domain), "--topic-prefix",
            self.prefix, "--stats-file", os.path.join(self.dir, "%s.json" % side), "-q"] + extra)

    def start_analyzer(self):
        self.procs.start("analyzer", [
            self.exe["analyzer"], "live", "-c", os.path.join(self.cfg, "analyzer.yaml"),
            "--domain", str(self.domain), "--topic-prefix", self.prefix, "--recording",
            os.path.join(self.dir, "rec.csv"), "--output", os.path.join(self.dir, "modes.csv"),
            "-q"])

    def stop(self, key):
        return self.procs.stop(key)

    def stop_all(self):
        self.procs.close(term_s=15)

    def log(self, name):
        return itest.read_text(self.procs.log(name))

    def stats(self, side):
        with open(os.path.join(self.dir, "%s.json" % side)) as f:
            return json.load(f)


@pytest.fixture
def system(options, exe, work, processes):
    """system(name, domain, drives_args=None, slave_drives_args=None): a System in the test's
    work dir, its processes stopped at the end of the test."""
    return lambda *a, **kw: System(options, exe, work, processes, *a, **kw)


def monotonic_of(log, marker):
    for line in log.splitlines():
        if marker in line and "monotonic" in line:
            return int(line.split("monotonic")[1].split()[0])
    return None


def run_system(sys_, master_extra, slave_extra, analyzer=False):
    sys_.start_drives("m")
    sys_.start_drives("s")
    time.sleep(0.3)
    if analyzer:
        sys_.start_analyzer()
    sys_.start_node("s", slave_extra)
    time.sleep(0.3)
    sys_.start_node("m", master_extra)


def wait_nodes(sys_):
    """Waits for both nodes to end their --duration."""
    sys_.procs["m"].wait(40)
    sys_.procs["s"].wait(40)


def check_safe_delay(check, label, since_ns, st, bound_s, claim, lower_s=None):
    """Prints and checks the time from @p since_ns (CLOCK_MONOTONIC) to the slave's first safe
    entry; -1 when either is unknown."""
    first = st["first_safe_monotonic_ns"]
    delay = (first - since_ns) * 1e-9 if since_ns and first else -1
    print("  measured: %s to safe state %.2f ms (bound %.1f ms)" % (label, delay * 1e3,
                                                                    bound_s * 1e3))
    check((lower_s is None or lower_s <= delay) and delay <= bound_s, claim)


def test_scenario(system, check, stall_probe):
    """The paper scenario over CAN + DDS (12 s, with the analyzer): clean exits, CAN
    drives without fault on both sides, the master never safe; from the recording, host stalls
    left out (at most 30% of the rows), steady contact |x_m - x_s| < 1 um and |f_m + f_s| <
    0.05 N, free motion |x_m - x_s| < 0.2 mm."""
    print("== scenario over CAN + DDS", flush=True)
    s = system("scenario", 141)
    try:
        run_system(s, ["--duration", "12"], [], analyzer=True)
        rc = s.procs["m"].wait(60)
        check(rc == 0, "master exits 0 after its 12 s (got %s)" % rc)
        time.sleep(0.3)
        check(s.stop("s") == 0, "slave stops cleanly on SIGTERM")
        check(s.stop("analyzer") == 0, "analyzer stops cleanly on SIGTERM")
        for side in ("m", "s"):
            st = s.stats(side)
            d = st["drive"]
            print("  %s: cycles %d overruns %d lost %d safe %d; CAN io p50 %d us p99 %d us "
                  "(%.1f us per axis); missed TPDOs %d; bus load %.0f%%" % (
                      side, st["cycles"], st["overruns"], st["lost"], st["safe_entries"],
                      d["io_us_p50"], d["io_us_p99"], d["io_us_p50"] / d["axes"],
                      d["missed_tpdos"], 100 * d["buses"][0]["load_at_rate"]), flush=True)
            check(d["backend"] == "can", "%s runs on CAN drives" % side)
            check(st["cycles"] > 10000, "%s ran > 10000 cycles" % side)
            check(d["fault"] == "", "%s: no drive fault (%s)" % (side, d["fault"]))
        check(s.stats("m")["safe_entries"] == 0, "the master never went safe while coupled")
        _, header, rows = itest.read_recording(os.path.join(s.dir, "rec.csv"))
        col = {n: i for i, n in enumerate(header)}
        grasp_dx = grasp_fs = free_dx = 0.0
        # A host stall (a stolen vCPU freezes one node and its plant for 10-20 ms) is a timing
        # fault, counted in overruns and the wakeup-latency maximum, not a control fault. Rows
        # within 0.3 s after a stall are left out of the steady-state checks and counted.
        stalls = []
        prev_t, prev_sseq, same = None, None, 0
        for r in rows:
            t, sseq = float(r[col["t"]]), float(r[col["s_seq"]])
            same = same + 1 if sseq == prev_sseq else 0
            if (prev_t is not None and t - prev_t > 0.005) or same == 5:
                stalls.append(t)
            prev_t, prev_sseq = t, sseq
        # The nodes on CAN drives carry no scenario (nothing of the simulation is in the hardware
        # path), so the rows have no phase labels. Contact is told from the slave's force
        # instead: in paper.yaml the ball pushes back with 4-5 N in total while grasped, 0.1-0.2 N
        # in free motion. Steady contact: more than CONTACT_STEADY_S into a run of rows above
        # CONTACT_N with the master's fingers still (under STILL_M_PER_S over the last 50 rows:
        # the end of a grasp, 0.07 mm/s at most there in the DDS loopback demo, against 1.7 mm/s
        # while the grasp closes); free motion: more than 1 s into a run below FREE_N.
        CONTACT_N, FREE_N, CONTACT_STEADY_S, STILL_M_PER_S = 1.0, 0.5, 1.0, 1e-4
        run_kind, run_start = None, None
        excluded = steady_n = free_n = 0
        recent = []
        for r in rows:
            t = float(r[col["t"]])
            mx = [float(r[col["m_x%d" % n]]) for n in range(1, 6)]
            recent = (recent + [(t, mx)])[-51:]
            t0, x0 = recent[0]
            speed = (max(abs(a - b) for a, b in zip(mx, x0)) / (t - t0)) if t > t0 else 0.0
            fsum_s = sum(abs(float(r[col["s_f%d" % n]])) for n in range(1, 6))
            kind = "contact" if fsum_s > CONTACT_N else "free" if fsum_s < FREE_N else None
            if kind != run_kind:
                run_kind, run_start = kind, t
            if any(0 <= t - st <= 0.3 for st in stalls):
                excluded += 1
                continue
            dx = max(abs(float(r[col["m_x%d" % n]]) - float(r[col["s_x%d" % n]])) for n in range(1, 6))
            fs = max(abs(float(r[col["m_f%d" % n]]) + float(r[col["s_f%d" % n]])) for n in range(1, 6))
            if kind == "contact" and t - run_start > CONTACT_STEADY_S and speed < STILL_M_PER_S:
                grasp_dx, grasp_fs = max(grasp_dx, dx), max(grasp_fs, fs)
                steady_n += 1
            if kind == "free" and t - run_start > 1.0:
                free_dx = max(free_dx, dx)
                free_n += 1
        print("  host stalls seen: %d; %d of %d rows left out of the steady-state checks; steady "
              "contact rows %d, free rows %d" % (len(stalls), excluded, len(rows), steady_n, free_n),
              flush=True)
        # A fixed budget: at most 30% of the rows may sit within 0.3 s of a stall (measured: 4-20%).
        check(excluded <= 0.3 * len(rows), "at most 30%% of the rows within 0.3 s of a host stall "
              "(%.1f%%)" % (100.0 * excluded / max(1, len(rows))))
        check(steady_n >= 500, "at least 0.5 s of steady contact recorded (%d rows)" % steady_n)
        check(free_n >= 1000, "at least 1 s of free motion recorded (%d rows)" % free_n)
        print("  measured: steady contact max|dx| %.3f um, max|f_m+f_s| %.4f N; free max|dx| %.1f um"
              % (grasp_dx * 1e6, grasp_fs, free_dx * 1e6), flush=True)
        check(len(rows) > 10000, "the analyzer recorded > 10000 paired rows (%d)" % len(rows))
        # Stated for the CAN path at 1 kHz (a cycle of CAN I/O more than the DDS loopback):
        # measured over 4 runs 0.08-0.62 um and 0.013-0.034 N; the bounds are 1.6x and 1.5x
        # the worst.
        check(grasp_dx < 1.0e-6, "steady contact |x_m - x_s| < 1 um")
        check(grasp_fs < 0.05, "steady contact |f_m + f_s| < 0.05 N")
        check(free_dx < 0.2e-3, "free motion |x_m - x_s| < 0.2 mm")
    finally:
        s.stop_all()


def test_fault(system, check, stall_probe):
    """A virtual drive of the slave faults (axis 2): the slave goes safe because of a
    drive fault, naming the axis, within two cycles (+ slack)."""
    print("== a virtual drive faults (slave side, axis 2)", flush=True)
    s = system("fault", 142, slave_drives_args=["--fault-at", "4.0", "--fault-axis", "2"])
    try:
        run_system(s, ["--duration", "7"], ["--duration", "7"])
        wait_nodes(s)
        st = s.stats("s")
        injected = monotonic_of(s.log("drives-s"), "injected fault")
        check(injected is not None, "the drives report the injected fault")
        check(st["first_safe_reason"] == "drive fault", "slave safe because of a drive fault (%s)"
              % st["first_safe_reason"])
        check("axis 2" in st["drive"]["fault"], "the report names axis 2: %s" % st["drive"]["fault"])
        check("axis 2" in s.log("s") and "SAFE STATE (drive fault)" in s.log("s"),
              "the slave's log says why")
        # The fault shows in the TPDO answering the next SYNC, read at the next cycle start.
        check_safe_delay(check, "fault", injected, st, 2 * PERIOD_S + TOLERANCE_S,
                         "safe within two cycles of the fault (+ slack)", lower_s=0)
    finally:
        s.stop_all()


def test_heartbeat(system, check, stall_probe):
    """The slave's drives stop their heartbeats: detected, safe within the heartbeat
    timeout + one cycle (+ slack)."""
    print("== the drives stop their heartbeats", flush=True)
    s = system("heartbeat", 143, slave_drives_args=["--heartbeat-stop-at", "3.0"])
    try:
        run_system(s, ["--duration", "6"], ["--duration", "6"])
        wait_nodes(s)
        st = s.stats("s")
        stopped = monotonic_of(s.log("drives-s"), "heartbeats stopped")
        check("heartbeat lost" in st["drive"]["fault"], "heartbeat loss detected: %s" % st["drive"]["fault"])
        check(stopped is not None, "the drives report that their heartbeats stopped")
        check_safe_delay(check, "heartbeat stop", stopped, st, 0.050 + PERIOD_S + TOLERANCE_S,
                         "safe within the heartbeat timeout + one cycle (+ slack)", lower_s=0)
    finally:
        s.stop_all()


def test_killed(system, check, stall_probe):
    """The slave's drives process is killed: detected, safe within max_missed_tpdo + 1
    cycles (+ slack)."""
    print("== the drives process is killed", flush=True)
    s = system("killed", 144)
    try:
        run_system(s, ["--duration", "6"], ["--duration", "6"])
        ok = itest.wait_for(lambda: "coupled" in s.log("s"), 20)
        check(ok, "slave coupled before the kill")
        time.sleep(1.0)
        killed_at = time.monotonic_ns()
        s.procs["drives-s"].send_signal(signal.SIGKILL)
        wait_nodes(s)
        st = s.stats("s")
        text = st["drive"]["fault"]
        check("no TPDO" in text or "heartbeat lost" in text, "loss of the drives detected: %s" % text)
        check_safe_delay(check, "kill", killed_at, st,
                         (MAX_MISSED_TPDO + 1) * PERIOD_S + TOLERANCE_S,
                         "safe within max_missed_tpdo + 1 cycles (+ slack)", lower_s=0)
    finally:
        s.stop_all()


def test_drops(system, check, stall_probe):
    """3% of the slave's TPDOs dropped: counted (1.5-6%) and tolerated (no fault)."""
    print("== 3% of the TPDOs are dropped", flush=True)
    s = system("drops", 145, slave_drives_args=["--tpdo-drop-rate", "0.03"])
    try:
        run_system(s, ["--duration", "6"], ["--duration", "6"])
        wait_nodes(s)
        st = s.stats("s")
        d = st["drive"]
        frac = d["missed_tpdos"] / max(1, d["cycles"] * d["axes"])
        print("  measured: %d of %d TPDOs missing (%.2f%%), safe entries %d"
              % (d["missed_tpdos"], d["cycles"] * d["axes"], 100 * frac, st["safe_entries"]))
        check(0.015 < frac < 0.06, "the drops are counted (about 3%)")
        check(d["fault"] == "", "isolated drops are tolerated (max_missed_tpdo %d)" % MAX_MISSED_TPDO)
    finally:
        s.stop_all()


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
