#!/usr/bin/python3
"""Integration test of the telemetry path (issue 25): the pair at 10 kHz with the shipped
loopback configs, and an analyzer that starts late (0.3 s after the master) and is stopped for
1 s mid-run (SIGSTOP, then SIGCONT). The recording must still hold every master cycle, paired
(lost 0, dropped 0, unpaired 0; m_seq steps by 1), the analyzer's memory stays bounded, and the
nodes' loops do not notice: no safe entry while the peer runs, overruns within the loopback
test's bound.

Run: /usr/bin/python3 -m pytest -s test_telemetry.py [--build BUILD] [--source SOURCE] [--keep]
"""

import os
import signal
import subprocess
import sys
import time

import itest

DOMAIN = 163
PREFIX = "itest_telemetry_%d_" % os.getpid()
DURATION_S = 8.0         # master --duration
LATE_S = 0.3             # the analyzer starts this long after the master
STOP_AT_S = 3.0          # ... and is stopped this long after the master started
STOP_S = 1.0             # for this long
MAX_ANALYZER_HWM_MB = 200.0   # peak resident memory of the analyzer (measured about 25 MB)
MAX_OVERRUN_PCT = 5.0
DEADLINE_S = 100.0


def vm_kb(pid, key):
    """VmHWM / VmRSS of a running process in kB, or None."""
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def test_late_and_stopped_analyzer_loses_nothing(options, exe, work, processes, check,
                                                 stall_probe):
    t_begin = time.monotonic()
    cfg = os.path.join(options.source, "deploy", "config")
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX]
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    procs = processes(env, deadline=t_begin + DEADLINE_S)
    rc, hwm = {}, {}
    try:
        procs.start("slave", [exe["slave"], "-c", os.path.join(cfg, "slave.yaml")] + common +
                    ["--stats-file", f("slave-stats.json"), "-q"])
        time.sleep(0.5)
        master = procs.start("master", [exe["master"], "-c", os.path.join(cfg, "master.yaml")] +
                             common + ["--stats-file", f("master-stats.json"),
                                       "--duration", str(DURATION_S), "-q"])
        t_master = time.monotonic()
        time.sleep(LATE_S)
        analyzer = procs.start("analyzer", [exe["analyzer"], "live", "-c",
                                            os.path.join(cfg, "analyzer.yaml")] + common +
                               ["--recording", f("rec.csv"), "--output", f("modes.csv"), "-q"])
        time.sleep(max(0.0, t_master + STOP_AT_S - time.monotonic()))
        print("== SIGSTOP to the analyzer for %g s" % STOP_S, flush=True)
        analyzer.send_signal(signal.SIGSTOP)
        time.sleep(STOP_S)
        analyzer.send_signal(signal.SIGCONT)
        print("== SIGCONT", flush=True)
        try:
            rc["master"] = master.wait(timeout=procs.remaining(DURATION_S + 30.0))
        except subprocess.TimeoutExpired:
            check(False, "master exits by itself after --duration %g" % DURATION_S)
            master.kill()
            rc["master"] = master.wait()
        time.sleep(0.5)  # the master's last batches, flushed at its exit, reach the analyzer
        for name in ("analyzer", "slave"):
            hwm[name] = vm_kb(procs[name].pid, "VmHWM")
        rc.update(procs.stop_many(("slave", "analyzer")))
    finally:
        procs.close()

    print("== exit codes:", rc)
    for name in ("master", "slave", "analyzer"):
        check(rc.get(name) == 0, "%s exit code 0 (got %s)" % (name, rc.get(name)))
    stats = {side: itest.load_json(f(side + "-stats.json"), side + " stats JSON")
             for side in ("master", "slave")}
    print("== the nodes did not notice the analyzer")
    for side, st in stats.items():
        cycles, overruns = st.get("cycles") or 0, st.get("overruns") or 0
        pct = 100.0 * overruns / cycles if cycles else 100.0
        check(pct <= MAX_OVERRUN_PCT, "%s: overruns %.2f%% <= %g%%" % (side, pct,
                                                                        MAX_OVERRUN_PCT))
        tel = st.get("telemetry") or {}
        print("  %s: telemetry writes held up %s times, queue high water %s of %s"
              % (side, tel.get("blocked"), tel.get("queue_high_water"),
                 tel.get("queue_capacity")))
    check((stats["master"].get("safe_entries") or 0) == 0,
          "master: no safe entry (%s)" % stats["master"].get("safe_entries"))
    end_ns = itest.loop_end_ns(stats["master"], DURATION_S)
    if end_ns is not None:
        n = itest.safe_entries_before(stats["slave"], end_ns)
        check(n == 0, "slave: no safe entry while the master ran (%d)" % n)
    print("== the recording holds every master cycle")
    _, col, rows = itest.read_pair_recording(f("rec.csv"), 5)
    itest.check_lossless(rows, col, procs.log("analyzer"), stats, "late start, 1 s SIGSTOP")
    if rows and "m_seq" in col:
        check(int(float(rows[0][col["m_seq"]])) == 1,
              "the late analyzer's recording starts at the master's first cycle (m_seq %s)"
              % rows[0][col["m_seq"]])
    print("== memory: analyzer VmHWM %s kB, slave %s kB" % (hwm.get("analyzer"), hwm.get("slave")))
    check(hwm.get("analyzer") is not None and hwm["analyzer"] / 1024.0 <= MAX_ANALYZER_HWM_MB,
          "analyzer peak memory %s kB <= %g MB" % (hwm.get("analyzer"), MAX_ANALYZER_HWM_MB))
    print("== total %.1f s" % (time.monotonic() - t_begin))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
