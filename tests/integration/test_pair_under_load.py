#!/usr/bin/python3
"""Integration test: the loopback master/slave pair (shipped configs, simulated drives) while
every core is kept busy by normal-priority C++ compiles (deploy/compile-load.sh, two loops of
compiles per core, as a parallel build), first at 1 kHz for 8 s, then at 10 kHz for 6 s with the
live analyzer recording (at normal priority, like the compiles). Checks on both sides of both
runs: no safe entry and loss <= 1%; at 10 kHz the recording holds every master cycle
(itest.check_lossless: the telemetry path lost and dropped nothing). The nodes' real-time scheduling (SCHED_FIFO, from their config) is what should keep
them unaffected, so without the privilege to set it the test is skipped (exit status 77: CTest
reports it as skipped).

Run: /usr/bin/python3 -m pytest -s test_pair_under_load.py [--build BUILD] [--source SOURCE]
[--keep]
"""

import os
import re
import signal
import subprocess
import sys
import time

import pytest

import itest

DOMAIN = 161                      # this test's own DDS domain
PREFIX = "itest_pairload_%d_" % os.getpid()
RUNS = (("1k", 1000, 8.0), ("10k", 10000, 6.0))   # tag, rate [Hz], master --duration [s]
PRIORITY = 80                     # realtime.priority of deploy/config/{master,slave}.yaml
WARM_UP_S = 3.0                   # the compiles are past their start-up before the first run
# The load did keep the cores busy: measured 85-100% busy during the runs under load, against 4%
# (1 kHz) and 48% (10 kHz) for the pair alone. Below 100% because a compile preempted by the
# nodes' real-time threads is not always moved at once to the other core.
MIN_BUSY_PCT = 75.0
LOOPS_PER_CORE = 2                # compile loops per core: a parallel build (make -j2N)
ANALYZER_RUN = "10k"              # the run with the live analyzer and its recording
MAX_LOSS_PCT = 1.0
DEADLINE_S = 100.0                # whole test, below the CTest TIMEOUT of 150 s


def sched_fifo_refused(priority):
    """None when a child process may switch itself to SCHED_FIFO at priority, as the nodes do;
    otherwise why not."""
    r = subprocess.run([sys.executable, "-c", "import os; os.sched_setscheduler(0, "
                        "os.SCHED_FIFO, os.sched_param(%d))" % priority],
                       capture_output=True, text=True, timeout=30)
    return None if r.returncode == 0 else (r.stderr.strip().splitlines() or ["?"])[-1]


def cpu_times():
    """(busy, total) jiffies of all cores from /proc/stat (iowait counts as idle)."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    idle = v[3] + v[4]
    return sum(v[:8]) - idle, sum(v[:8])


class CompileLoad:
    """deploy/compile-load.sh in its own session; stop() ends its whole process group."""

    def __init__(self, source, log):
        self.log = open(log, "wb")
        # --while-pid: the load ends with this test even if the test is SIGKILLed.
        self.proc = subprocess.Popen(["bash", os.path.join(source, "deploy", "compile-load.sh"),
                                      "--while-pid", str(os.getpid()),
                                      str(LOOPS_PER_CORE * (os.cpu_count() or 1))],
                                     stdout=self.log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    def running(self):
        return self.proc.poll() is None

    def stop(self):
        try:
            os.killpg(self.proc.pid, signal.SIGTERM)
            self.proc.wait(timeout=15)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # whatever is left of the group
        except ProcessLookupError:
            pass
        self.proc.wait()
        self.log.close()


@pytest.fixture
def sigterm_exits():
    """A SIGTERM (or a ^C) ends the test through its finally blocks, which stop the load and
    the nodes; the previous handler is restored afterwards."""
    previous = signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    yield
    signal.signal(signal.SIGTERM, previous)


def test_pair_under_load(options, exe, work, processes, check, stall_probe, sigterm_exits):
    """The pair at 1 kHz for 8 s and at 10 kHz for 6 s while compiles keep every core busy:
    the load ran (cores >= 75% busy), exit codes, on both sides of both runs coupled, loss
    <= 1% and no safe entry while the peer ran, SCHED_FIFO granted. Skipped without
    SCHED_FIFO."""
    t_begin = time.monotonic()
    refused = sched_fifo_refused(PRIORITY)
    if refused:
        pytest.skip("SCHED_FIFO %d refused here (%s); the nodes need it to hold their rate "
                    "under load" % (PRIORITY, refused))
    cfg = os.path.join(options.source, "deploy", "config")
    configs = {side: os.path.join(cfg, side + ".yaml") for side in ("master", "slave")}
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)  # the configs name their Cyclone XML themselves

    results, busy, rc = {}, {}, {}
    load = CompileLoad(options.source, f("compile-load.log"))
    try:
        print("== compile load on %d cores (normal priority), %g s warm-up"
              % (os.cpu_count(), WARM_UP_S), flush=True)
        time.sleep(WARM_UP_S)
        for tag, rate, duration in RUNS:
            procs = processes(env, deadline=t_begin + DEADLINE_S)
            b0 = cpu_times()
            dds_args = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX + tag + "_"]
            also = ()
            try:
                if tag == ANALYZER_RUN:
                    procs.start("analyzer", [exe["analyzer"], "live", "-c",
                                             os.path.join(cfg, "analyzer.yaml")] + dds_args +
                                ["--recording", f("rec.csv"), "--output", f("modes.csv"), "-q"])
                    also = ("analyzer",)
                rc.update(itest.run_pair(
                    procs, exe, configs, tag, dds_args + ["--rate", str(rate), "-q"], duration,
                    lambda side, t=tag: f("%s-%s.json" % (side, t)), also_stop=also))
            finally:
                procs.close()
            b1 = cpu_times()
            busy[tag] = 100.0 * (b1[0] - b0[0]) / max(1, b1[1] - b0[1])
            check(load.running(), "compile load still running after the %s run" % tag)
    finally:
        load.stop()
    print("== compile load: %s" % itest.tail(f("compile-load.log"), 1).strip())

    print("== exit codes:", rc)
    for name, code in sorted(rc.items()):
        check(code == 0, "%s exit code 0 (got %s)" % (name, code))
    for tag, rate, duration in RUNS:
        print("== %s: %d Hz, master --duration %g s, cores %.1f%% busy"
              % (tag, rate, duration, busy[tag]))
        check(busy[tag] >= MIN_BUSY_PCT, "%s: cores kept busy by the load (%.1f%% >= %g%%)"
              % (tag, busy[tag], MIN_BUSY_PCT))
        stats = {side: itest.load_json(f("%s-%s.json" % (side, tag)), "%s %s stats JSON"
                                       % (side, tag)) for side in ("master", "slave")}
        results[tag] = itest.check_pair(stats, tag, duration, MAX_LOSS_PCT)
        for side in ("master", "slave"):
            log = itest.read_text(f("%s-%s.log" % (side, tag)))
            check(not re.search(r"SCHED_FIFO.*refused", log), "%s (%s): SCHED_FIFO granted "
                  "(no refusal in its log)" % (side, tag))
    print("== %s: the recording under load holds every master cycle" % ANALYZER_RUN)
    _, col, rows = itest.read_pair_recording(f("rec.csv"), 5)
    itest.check_lossless(rows, col, f("analyzer.log"),
                         {side: itest.load_json(f("%s-%s.json" % (side, ANALYZER_RUN)))
                          for side in ("master", "slave")}, "under load")
    print("== summary: " + "; ".join(
        "%s %s loss %.2f%% safe %d" % (tag, side, r["loss_pct"] or 0.0, r["safe_entries"])
        for tag, res in results.items() for side, r in res.items()))
    print("== total %.1f s" % (time.monotonic() - t_begin))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
