#!/usr/bin/python3
"""Two-host test on one machine: master, slave and analyzer each on its own network stack.

deploy/two-host/netns.sh makes a "master host" (192.0.2.1), a "slave host" (.2) and an
"analyzer host" (.3), network namespaces cabled by veth pairs to a bridge. The three programs run
there with the two-host configs of deploy/two-host/ as shipped: the per-host Cyclone XML
(interface eth0 by name, unicast peers by address), real-time settings, and DDS Security with
credentials made by deploy/security/make-credentials.sh for this run's topic prefix. Then:

  1. the paper scenario starts once the pair is coupled;
  2. at scenario time CUT_AT_S the slave host's cable is pulled (its switch port down): both
     nodes must enter their safe state within peer timeout + one cycle of the cut;
  3. after CUT_S the cable is plugged back in: both must ramp in again (soft re-coupling) and
     couple, once, without a further safe entry. The analyzer host was cut off from the slave
     too: the slave's reliable telemetry (3 s of history) must catch up;
  4. the scenario runs to its end; then the link between the master and the slave host fails
     for LONG_CUT_S, longer than the DDS lease (their switch ports isolated from each other,
     `netns.sh partition`; both still reach the analyzer host), so that master and slave forget
     each other and have to rediscover (and, secured, re-authenticate) each other: the same
     checks once more;
  5. tracking (steady grasp), the analyzer's recording and modes (THD in grasp against free
     motion) and the node statistics are checked. The recording must be lossless: lost 0,
     dropped 0, invalid 0, unpaired 0 in the analyzer's closing line, each node's telemetry
     written as offered (dropped 0), and one row per master cycle, the outages included (both
     nodes run on in their safe state; the analyzer pairs them by their sample times).

Needs root (network namespaces); skipped (exit status 77: CTest reports it as skipped) where
namespaces cannot be made. The namespaces are removed on every exit.
Run: /usr/bin/python3 -m pytest -s test_two_host.py [--build BUILD] [--source SOURCE] [--keep]
[--insecure]
"""

import math
import os
import re
import signal
import subprocess
import sys
import time

import pytest

import itest

DOMAIN = 151                      # this test's own DDS domain
PREFIX = "itest_twohost_%d_" % os.getpid()
NAME = "hn%d" % os.getpid()     # namespace names: <NAME>-master, ... (see remove_leftovers)
COUPLE_TIMEOUT_S = 40.0           # discovery, authentication handshakes and the 1 s ramp-in
CUT_AT_S = 6.2                    # scenario time of the cut: free motion after the first grasp
CUT_S = 1.5                       # longer than the 50 ms peer timeout, shorter than the lease
LONG_CUT_S = 12.0                 # longer than the 10 s DDS lease of the two-host XML
RECOUPLE_TIMEOUT_S = 15.0         # SPDP every 1 s, re-authentication, 20 samples, 1 s ramp
SCENARIO_S = 23.0                 # deploy/scenarios/paper.yaml
# Detection: the loop sees the timeout at its first cycle after it expired, so the safe entry
# (taken at that cycle's start, less its wakeup latency) lies within peer timeout + one period
# of the last sample, hence of the cut; 0.2 ms for the 1 us resolution of the stored clock
# readings and the time `ip link set` takes to return.
DETECTION_TOLERANCE_MS = 0.2
MAX_RAMP_STEP_N = 0.5             # as in the watchdog test: no rougher than coupled operation
# Steady grasp tracking, as on loopback (measured there 0.02-0.12 um, 0.006-0.007 N).
GRASP_STEADY_AFTER_S = 2.0
GRASP_END_MARGIN_S = 0.25
GRASP_MAX_DX_M = 0.5e-6
GRASP_MAX_FSUM_N = 0.025
THD_GRASP_OVER_FREE = 2.0
# The main thread logs the loop's events every 20 ms; nothing it does may hold them back longer
# (the clock steps of a wall-clock stamp across midnight aside: the test runs for a minute).
MAX_LOG_DELAY_S = 0.25
MAX_PAIR_SKEW_S = 0.15            # the analyzer's max_pair_skew_s (0.1 s) + slack
AXES = 5


def safe_count(path):
    return itest.read_text(path).count("SAFE STATE (peer timeout)")


def netns(script, *args):
    return itest.netns(script, NAME, *args)


def remove_leftovers(script):
    itest.remove_leftover_namespaces(script, "hn")


def events_after(stats, t_ns, kind):
    return [e for e in stats.get("events", []) if e.get("kind") == kind and
            e.get("monotonic_ns", 0) >= t_ns]


@pytest.fixture
def sigterm_interrupts():
    """A SIGTERM interrupts the test (KeyboardInterrupt, caught by it), so that its finally
    block still removes the namespaces; the previous handler is restored afterwards."""
    def on_signal(signum, _frame):
        raise KeyboardInterrupt("signal %d" % signum)

    previous = signal.signal(signal.SIGTERM, on_signal)
    yield
    signal.signal(signal.SIGTERM, previous)


def test_two_host_netns(options, exe, work, processes, check, sigterm_interrupts,
                        stall_probe):
    """Master, slave and analyzer in three network namespaces with the two-host configs (and
    DDS Security unless --insecure): coupled across hosts; two cable pulls (1.5 s, and 12 s,
    longer than the lease), each with both nodes safe within timeout + one cycle and one soft
    re-coupling after the restore; event lines logged promptly; steady-grasp tracking, the
    analyzer's pairing across the outages and THD in grasp against free motion; exit codes and
    no namespace left. Skipped without root or namespaces."""
    t_begin = time.monotonic()
    exe.require("master", "slave", "analyzer")
    src = options.source
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    script = os.path.join(src, "deploy", "two-host", "netns.sh")
    cfg = os.path.join(src, "deploy", "two-host")
    f = work
    print("domain", DOMAIN, "prefix", PREFIX, "namespaces", NAME + "-*")

    remove_leftovers(script)
    up = netns(script, "up")
    print(up.stdout.strip())
    if up.returncode == 77:
        pytest.skip("network namespaces cannot be made here")
    if up.returncode != 0:
        pytest.fail("setup error: netns.sh up failed (%d)" % up.returncode, pytrace=False)
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    procs = processes(env)
    rc = {}
    outages = []
    stopping = None

    try:
        # The master's switch port is isolated for the whole run, which alone changes nothing
        # (an isolated port still forwards to the ports that are not); isolating the slave's
        # port too cuts the two off from each other, as `netns.sh partition` does.
        def isolate(port, on):
            return subprocess.run(["bridge", "-n", NAME + "-switch", "link", "set", "dev", port,
                                   "isolated", "on" if on else "off"]).returncode

        if not check(isolate("p-master", True) == 0, "master host's switch port isolated"):
            raise RuntimeError("no bridge port isolation")

        common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX, "-q"]
        if options.insecure:
            common.append("--no-security")
        else:
            cred = subprocess.run(
                ["bash", os.path.join(src, "deploy", "security", "make-credentials.sh"),
                 "--out", f("security"), "--prefix", PREFIX, "--domains", str(DOMAIN)],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if cred.returncode != 0:
                print(cred.stdout)
                raise RuntimeError("make-credentials.sh failed (%d)" % cred.returncode)
            common += ["--security-dir", f("security")]
        host = lambda h: ["ip", "netns", "exec", "%s-%s" % (NAME, h)]
        procs.start("analyzer", host("analyzer") + [exe["analyzer"], "live", "-c",
                    os.path.join(cfg, "analyzer.yaml")] + common +
                    ["--recording", f("rec.csv"), "--output", f("modes.csv")])
        slave = procs.start("slave", host("slave") + [exe["slave"], "-c",
                            os.path.join(cfg, "slave.yaml"), "--stats-file",
                            f("slave-stats.json")] + common)
        time.sleep(0.5)
        master = procs.start("master", host("master") + [exe["master"], "-c",
                             os.path.join(cfg, "master.yaml"), "--stats-file",
                             f("master-stats.json")] + common)
        mlog, slog = procs.log("master"), procs.log("slave")
        ok = itest.wait_for(lambda: itest.coupled_count(mlog, "master") >= 1 and
                            itest.coupled_count(slog, "slave") >= 1, COUPLE_TIMEOUT_S,
                            (master, slave))
        t_coupled = time.monotonic()
        check(ok, "master and slave coupled across hosts (%.1f s after start)"
              % (t_coupled - t_begin))
        if not ok:
            raise RuntimeError("no coupling")

        def outage(n, seconds, cable):
            """Pulls the slave host's cable (@p cable) or cuts the master and the slave host
            off from each other (both still reach the analyzer host) for this long; returns
            (cut, restore) as (before, after) pairs of the command, CLOCK_MONOTONIC [ns]."""
            # What `netns.sh cut slave` / `partition` do, without the shell in between: the
            # cut's time is then known to within the `ip` or `bridge` command's own run time.
            pull = lambda: subprocess.run(["ip", "-n", NAME + "-switch", "link", "set",
                                           "p-slave", "down"]).returncode
            what = "slave host's cable pulled" if cable else "master and slave host cut off"
            c0 = time.monotonic_ns()
            r = pull() if cable else isolate("p-slave", True)
            c1 = time.monotonic_ns()
            check(r == 0, "outage %d: %s" % (n, what))
            time.sleep(seconds)
            check(safe_count(mlog) >= n and safe_count(slog) >= n,
                  "outage %d: both logs show 'SAFE STATE (peer timeout)'" % n)
            r0 = time.monotonic_ns()
            r = netns(script, *(("restore", "slave") if cable else ("heal",))).returncode
            r1 = time.monotonic_ns()
            check(r == 0, "outage %d: %s" % (n, "cable plugged back in" if cable else
                                             "link between them back"))
            ok = itest.wait_for(lambda: itest.coupled_count(mlog, "master") >= n + 1 and
                                itest.coupled_count(slog, "slave") >= n + 1, RECOUPLE_TIMEOUT_S,
                                (master, slave))
            check(ok, "outage %d: both coupled again %.1f s after the restore"
                  % (n, (time.monotonic_ns() - r0) * 1e-9))
            outages.append(((c0, c1), (r0, r1)))

        time.sleep(max(0.0, CUT_AT_S - (time.monotonic() - t_coupled)))
        outage(1, CUT_S, cable=True)
        time.sleep(max(0.0, SCENARIO_S + 0.5 - (time.monotonic() - t_coupled)))
        check(master.poll() is None and slave.poll() is None, "both nodes ran the whole scenario")
        # After the scenario: an outage longer than the DDS lease, so that master and slave
        # forget each other and must rediscover (and, secured, re-authenticate) each other. Not
        # a cable pull: the slave's telemetry queue and history hold 2-3 s, and the analyzer
        # host keeps reaching both nodes, so that its recording stays complete.
        outage(2, LONG_CUT_S, cable=False)
        time.sleep(1.0)
        stopping = time.monotonic_ns()
        rc["master"] = procs.stop("master")
        rc["slave"] = procs.stop("slave")
        time.sleep(0.3)
        rc["analyzer"] = procs.stop("analyzer")
    except (RuntimeError, KeyboardInterrupt) as e:
        print("  aborted:", e)
        check(False, "test ran to the end (%s)" % e)
    finally:
        procs.close()
        down = netns(script, "down")
        check(down.returncode == 0, "namespaces removed")
    left = subprocess.run(["ip", "netns", "list"], stdout=subprocess.PIPE, text=True).stdout
    check(NAME + "-" not in left, "no namespace of this run is left")

    print("== exit codes:", rc)
    for n in ("master", "slave", "analyzer"):
        check(rc.get(n) == 0, "%s exit code 0 after SIGTERM (%s)" % (n, rc.get(n)))
        if rc.get(n) != 0:
            print(itest.tail(procs.log(n)))
    if not outages:
        return

    print("== outages (monotonic clock, both nodes)")
    for side in ("master", "slave"):
        st = itest.load_json(f(side + "-stats.json"), side + " stats JSON")
        if not st:
            continue
        check(st.get("security") is (not options.insecure),
              "%s: DDS Security %s" % (side, "on" if st.get("security") else "off"))
        before = [e for e in st.get("events", []) if e.get("kind") == "safe" and
                  e.get("monotonic_ns", 0) < outages[0][0][0]]
        check(not before, "%s: no safe entry before the first cut (%d)" % (side, len(before)))
        for n, (cut, restore) in enumerate(outages, 1):
            check_outage(check, st, side, n, cut, restore,
                         outages[n][0][0] if n < len(outages) else stopping)
        check_log_latency(check, procs.log(side), side)
        print("  %s: cycles %s overruns %s lost %s received %s safe_entries %s ramp_ins %s, "
              "round trip p50 %s us p99 %s us" % (
                  side, st.get("cycles"), st.get("overruns"), st.get("lost"), st.get("received"),
                  st.get("safe_entries"), st.get("ramp_ins"),
                  st.get("round_trip", {}).get("p50_us"), st.get("round_trip", {}).get("p99_us")))

    check_recording(check, f, procs.log("analyzer"))


EVENT_LINE = re.compile(r"^\[(\d\d):(\d\d):(\d\d\.\d{3})\] \[\w+\] \w+: t=([0-9.]+) s: ")


def check_log_latency(check, path, side):
    """Every event line (peer seen, coupled, SAFE STATE) is logged soon after the event: its
    wall-clock stamp minus its node time is the same for all of them, within the bound."""
    offsets = []
    for line in itest.read_text(path).splitlines():
        m = EVENT_LINE.match(line)
        if m:
            wall = int(m.group(1)) * 3600 + int(m.group(2)) * 60 + float(m.group(3))
            offsets.append(wall - float(m.group(4)))
    if not check(len(offsets) >= 6, "%s: event lines in the log (%d)" % (side, len(offsets))):
        return
    spread = max(offsets) - min(offsets)
    check(spread < MAX_LOG_DELAY_S, "%s: events logged within %.2f s of each other's delay "
          "(spread %.3f s over %d lines)" % (side, MAX_LOG_DELAY_S, spread, len(offsets)))


def check_outage(check, st, side, n, cut, restore, until_ns):
    """Safe within timeout + one cycle of the cut; then, after the restore, one soft ramp-in
    and coupling, and no further safe entry until @p until_ns (the next cut or the stop)."""
    tag = "%s, outage %d" % (side, n)
    timeout_ms, period_ms = st.get("peer_timeout_ms", 0), st.get("period_ms", 0)
    safe = [e for e in events_after(st, cut[0], "safe") if e["monotonic_ns"] < restore[1]]
    if not check(len(safe) >= 1, "%s: entered the safe state" % tag):
        return
    e = safe[0]
    check(e.get("reason") == "peer timeout", "%s: reason %s" % (tag, e.get("reason")))
    detected_ms = (e["monotonic_ns"] - cut[1]) * 1e-6 - e.get("wake_latency_ms", 0)
    limit = timeout_ms + period_ms + DETECTION_TOLERANCE_MS
    print("  %s: safe %.2f ms after the cut command returned (%.2f ms after it started; that "
          "cycle woke %.3f ms late); peer sample %.1f ms old"
          % (tag, (e["monotonic_ns"] - cut[1]) * 1e-6, (e["monotonic_ns"] - cut[0]) * 1e-6,
             e.get("wake_latency_ms", 0), e.get("peer_age_ms", 0)))
    check(detected_ms <= limit, "%s: safe within timeout %g + one cycle %g ms of the cut "
          "(%.2f ms, bound %.2f)" % (tag, timeout_ms, period_ms, detected_ms, limit))
    late = [x for x in events_after(st, restore[0], "safe")
            if until_ns is None or x["monotonic_ns"] < until_ns]
    check(not late, "%s: no safe entry after the restore (%s): samples that queued up during "
          "the cut count as stale on arrival" % (tag, ["%.1f ms old" % x.get("peer_age_ms", 0)
                                                      for x in late]))
    ramps = [x for x in events_after(st, restore[0], "ramp_in")
             if until_ns is None or x["monotonic_ns"] < until_ns]
    coupled = [x for x in events_after(st, restore[0], "coupled")
               if until_ns is None or x["monotonic_ns"] < until_ns]
    if check(len(ramps) == 1 and len(coupled) == 1,
             "%s: one ramp-in and one coupling after the restore (%d, %d)"
             % (tag, len(ramps), len(coupled))):
        rt = (ramps[0]["monotonic_ns"] - restore[0]) * 1e-9
        ct = (coupled[0]["monotonic_ns"] - restore[0]) * 1e-9
        step = coupled[0].get("ramp_force_step_N", 1e9)
        print("  %s: ramp-in %.2f s and coupled %.2f s after the restore; largest force step of "
              "that ramp %.4f N per cycle" % (tag, rt, ct, step))
        # No rougher than coupled operation in the same run (whose steps follow the operator's
        # motion and host stalls), and never above MAX_RAMP_STEP_N if that is smoother.
        bound = max(MAX_RAMP_STEP_N, st.get("max_coupled_force_step_N", 0.0))
        check(step <= bound, "%s: soft re-coupling, step %.4f N <= %.2f N (max of %.2f N and the "
              "largest coupled step %.4f N)" % (tag, step, bound, MAX_RAMP_STEP_N,
                                                st.get("max_coupled_force_step_N", 0.0)))


def check_recording(check, f, analyzer_log):
    print("== tracking and analyzer output (analyzer host)")
    try:
        _, header, rows = itest.read_recording(f("rec.csv"))
        _, mheader, mrows = itest.read_recording(f("modes.csv"))
    except (OSError, StopIteration) as e:
        check(False, "analyzer recording and modes readable: %s" % e)
        return
    col = {c: i for i, c in enumerate(header)}
    mcol = {c: i for i, c in enumerate(mheader)}
    need = ["t", "phase"] + ["%s_%s%d" % (s, q, k) for s in "ms" for q in "xf"
                             for k in range(1, AXES + 1)]
    missing = [c for c in need if c not in col] + [c for c in ("s_thd_x", "phase")
                                                   if c not in mcol]
    if not check(not missing, "recording and modes have their columns (missing %s)" % missing):
        return
    check(len(rows) > 15000, "recording rows %d > 15000" % len(rows))
    if "pair_skew_s" in col:
        # One clock here: the skew is how far apart the paired cycles ran, never an outage.
        worst = max(abs(float(r[col["pair_skew_s"]])) for r in rows)
        check(worst <= MAX_PAIR_SKEW_S, "no pair across an outage: max |pair skew| %.3f s <= "
              "%.2f s" % (worst, MAX_PAIR_SKEW_S))
    # Lossless: every master cycle, the outages included (both nodes run on in their safe
    # state), is in the recording, paired; the slave's cycles from the cable pull came late,
    # by the reliable telemetry's retransmissions once the cable was back.
    stats = {side: itest.load_json(f(side + "-stats.json"), side + " stats JSON")
             for side in ("master", "slave")}
    itest.check_lossless(rows, col, analyzer_log, stats, "two hosts, two outages")
    check(len(mrows) == len(rows), "modes rows %d == recording rows %d" % (len(mrows), len(rows)))
    num = lambda r, c: float(r[col[c]])
    times = [num(r, "t") for r in rows]
    phases = [r[col["phase"]] for r in rows]
    starts = itest.segments(phases, times, "grasp")
    ends = list(reversed(itest.segments(list(reversed(phases)), list(reversed(times)), "grasp")))
    # Steady: the grasp has settled, and the manipulation that follows has not begun (a row's
    # phase label is the master's, its slave sample up to a few cycles older).
    steady = [i for i, (t, s0, e0) in enumerate(zip(times, starts, ends))
              if s0 is not None and t - s0 > GRASP_STEADY_AFTER_S and e0 - t > GRASP_END_MARGIN_S]
    check(len(steady) >= 1000, "steady grasp rows %d >= 1000 (both grasps)" % len(steady))
    if steady:
        dx = max(max(abs(num(rows[i], "m_x%d" % k) - num(rows[i], "s_x%d" % k))
                     for k in range(1, AXES + 1)) for i in steady)
        fs = max(max(abs(num(rows[i], "m_f%d" % k) + num(rows[i], "s_f%d" % k))
                     for k in range(1, AXES + 1)) for i in steady)
        check(dx < GRASP_MAX_DX_M, "steady grasp max|m_x-s_x| %.3f um < %.2f um"
              % (dx * 1e6, GRASP_MAX_DX_M * 1e6))
        check(fs < GRASP_MAX_FSUM_N, "steady grasp max|m_f+s_f| %.4f N < %.3f N"
              % (fs, GRASP_MAX_FSUM_N))

    def median_thd(idx):
        v = sorted(x for x in (float(mrows[i][mcol["s_thd_x"]]) for i in idx) if math.isfinite(x))
        return v[len(v) // 2] if v else float("nan")

    # Free motion before the cut (the second free phase holds the cut and the re-coupling).
    fstarts = itest.segments(phases, times, "free")
    first = next((s0 for s0 in fstarts if s0 is not None), None)
    free = [i for i, s0 in enumerate(fstarts) if s0 is not None and s0 == first]
    g, fr = median_thd(steady), median_thd(free)
    print("  slave position THD, median: steady grasp %.4f, first free motion %.4f" % (g, fr))
    check(g > THD_GRASP_OVER_FREE * fr, "THD in grasp %.4f > %.1f x THD in free motion %.4f"
          % (g, THD_GRASP_OVER_FREE, fr))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
