#!/usr/bin/python3
"""Integration test: analyzer (live), slave and master as three processes over Cyclone DDS on
loopback, for 12 s of the paper scenario at the shipped configs' rate (the paper's 10 kHz); then
checks tracking, the analyzer's output,
the loss/overrun/round-trip statistics of both nodes, and the offline analyzer on the recording.

Run: /usr/bin/python3 -m pytest -s test_loopback.py [--build BUILD] [--source SOURCE] [--keep]
"""

import math
import os
import subprocess
import sys
import time

import itest

DOMAIN = 117                      # this test's own DDS domain (the watchdog test uses another)
PREFIX = "itest_loopback_%d_" % os.getpid()   # unique topic prefix
DURATION_S = 12.0                 # master --duration
RATE_HZ = 10000                   # the shipped loopback configs' rate_hz (checked below)
DEADLINE_S = 100.0                # whole test, below the CTest TIMEOUT of 120 s

# Bounds. Steady grasp: the paper scenario's stated bounds at 10 kHz (itest.GRASP_BOUNDS, from
# docs/control.md; 20 um and 0.1 N). Free motion: a fixed budget of 1 mm for |m_x-s_x|: the
# tracking itself (9-150 um measured) plus a host stall of up to 20 ms (one node frozen while the
# other follows the hand at its top speed, about 40 mm/s). A longer stall fails the test: it is a
# timing fault, and the timing tests retry.
GRASP_STEADY_AFTER_S = 2.0        # steady part of a grasp segment: > 2 s after it started
GRASP_MAX_DX_M, GRASP_MAX_FSUM_N = itest.GRASP_BOUNDS[RATE_HZ]
FREE_MAX_DX_M = 1.0e-3            # max |m_x - s_x| in free motion, stalls included
MAX_LOSS_PCT = 1.0                # lost / (accepted + lost) of the peer's samples, each side
MAX_OVERRUN_PCT = 5.0             # overruns / cycles (goal 2%; 0.3-1.7% measured on this VM)
MIN_ROWS = int(0.9 * DURATION_S * RATE_HZ)
MIN_CYCLES = int(0.9 * DURATION_S * RATE_HZ)
MIN_RTT_COUNT = int(0.5 * DURATION_S * RATE_HZ)
AXES = 5
MODES = ["a0", "a1", "b1", "a2", "b2"]


def test_loopback_three_processes(options, exe, work, processes, check, stall_probe):
    """12 s of the paper scenario at 10 kHz with the live analyzer: all three exit 0; each
    node's rate, loss <= 1%, overruns <= 5%, cycle and round-trip counts; steady-grasp and
    free-motion tracking from the recording; the modes CSV's columns and rows; the offline
    analyzer reads the recording; the recording is lossless (itest.check_lossless)."""
    t_begin = time.monotonic()
    cfg = os.path.join(options.source, "deploy", "config")
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX]
    env = dict(os.environ)
    # The configs name the loopback XML themselves; make sure no outer setting overrides it.
    env.pop("CYCLONEDDS_URI", None)

    procs = processes(env, deadline=t_begin + DEADLINE_S)
    rc = {}
    try:
        procs.start("analyzer", [exe["analyzer"], "live", "-c",
                                 os.path.join(cfg, "analyzer.yaml")] + common +
                    ["--recording", f("rec.csv"), "--output", f("modes.csv"), "-q"])
        procs.start("slave", [exe["slave"], "-c", os.path.join(cfg, "slave.yaml")] + common +
                    ["--stats-file", f("slave-stats.json"), "-q"])
        time.sleep(0.5)  # let both discover before the master starts its clock
        master = procs.start("master", [exe["master"], "-c", os.path.join(cfg, "master.yaml")] +
                             common + ["--stats-file", f("master-stats.json"),
                                       "--duration", str(DURATION_S), "-q"])
        try:
            rc["master"] = master.wait(timeout=procs.remaining(DURATION_S + 30.0))
        except subprocess.TimeoutExpired:
            check(False, "master exits by itself after --duration %g" % DURATION_S)
            master.kill()
            rc["master"] = master.wait()
        rc.update(procs.stop_many(("slave", "analyzer")))
    finally:
        procs.close()

    print("== exit codes:", rc)
    for name in ("master", "slave", "analyzer"):
        check(rc.get(name) == 0, "%s exit code 0 (got %s)" % (name, rc.get(name)))

    # --- loss, overruns, round trip -----------------------------------------------------------
    print("== node statistics")
    max_wakeup_s = 0.0
    for side in ("master", "slave"):
        st = itest.load_json(f(side + "-stats.json"), side + " stats JSON")
        if not st:
            continue
        rtt = st.get("round_trip", {})
        if isinstance(st.get("wakeup_latency", {}).get("max_us"), (int, float)):
            max_wakeup_s = max(max_wakeup_s, st["wakeup_latency"]["max_us"] * 1e-6)
        wl = st.get("wakeup_latency", {})
        print("  %-6s cycles %s overruns %s lost %s received %s duplicates %s out_of_order %s "
              "| rtt n=%s p50 %s p99 %s max %s us | wakeup p50 %s p99 %s max %s us | final %s"
              % (side, st.get("cycles"), st.get("overruns"), st.get("lost"), st.get("received"),
                 st.get("duplicates"), st.get("out_of_order"), rtt.get("count"),
                 rtt.get("p50_us"), rtt.get("p99_us"), rtt.get("max_us"), wl.get("p50_us"),
                 wl.get("p99_us"), wl.get("max_us"), st.get("final_state")))
        check(st.get("rate_hz") == RATE_HZ, "%s: rate_hz %s is the shipped %d Hz"
              % (side, st.get("rate_hz"), RATE_HZ))
        for key in ("lost", "overruns", "cycles"):
            v = st.get(key)
            check(isinstance(v, int) and not isinstance(v, bool) and v >= 0,
                  "%s: '%s' is a non-negative integer (%r)" % (side, key, v))
        loss = itest.loss_percent(st)
        check(loss is not None and loss <= MAX_LOSS_PCT,
              "%s: loss %s%% <= %g%%" % (side, None if loss is None else "%.3f" % loss,
                                         MAX_LOSS_PCT))
        if isinstance(st.get("cycles"), int) and st["cycles"] > 0:
            over = 100.0 * st.get("overruns", 0) / st["cycles"]
            check(over <= MAX_OVERRUN_PCT, "%s: overruns %.2f%% of cycles <= %g%%"
                  % (side, over, MAX_OVERRUN_PCT))
        check(isinstance(st.get("cycles"), int) and st["cycles"] >= MIN_CYCLES,
              "%s: cycles %s >= %d" % (side, st.get("cycles"), MIN_CYCLES))
        check(isinstance(rtt.get("count"), int) and rtt["count"] > MIN_RTT_COUNT,
              "%s: round_trip count %s > %d" % (side, rtt.get("count"), MIN_RTT_COUNT))
        check(isinstance(rtt.get("p50_us"), (int, float)) and rtt["p50_us"] > 0,
              "%s: round_trip p50_us %s > 0" % (side, rtt.get("p50_us")))

    # --- tracking, from the live recording --------------------------------------------------
    print("== tracking (recording %s)" % f("rec.csv"))
    meta, col, rows = itest.read_pair_recording(f("rec.csv"), AXES)
    print("  metadata:", meta)
    print("  rows: %d (need >= %d)" % (len(rows), MIN_ROWS))
    check(len(rows) >= MIN_ROWS, "recording rows %d >= %d" % (len(rows), MIN_ROWS))
    print("== the telemetry path lost nothing")
    itest.check_lossless(rows, col, procs.log("analyzer"),
                         {side: itest.load_json(f(side + "-stats.json")) for side in
                          ("master", "slave")})
    if rows:
        num = lambda r, c: float(r[col[c]])
        times = [num(r, "t") for r in rows]
        phases = [r[col["phase"]] for r in rows]
        nan_pos = sum(1 for r in rows for s in "ms" for k in range(1, AXES + 1)
                      if not math.isfinite(num(r, "%s_x%d" % (s, k))))
        check(nan_pos == 0, "no NaN/inf in position columns (%d found)" % nan_pos)

        def dx(r):
            return max(abs(num(r, "m_x%d" % k) - num(r, "s_x%d" % k)) for k in range(1, AXES + 1))

        def fsum(r):
            return max(abs(num(r, "m_f%d" % k) + num(r, "s_f%d" % k)) for k in range(1, AXES + 1))

        starts = itest.segments(phases, times, "grasp")
        steady = [i for i, (t, s0) in enumerate(zip(times, starts))
                  if s0 is not None and t - s0 > GRASP_STEADY_AFTER_S]
        free = [i for i, p in enumerate(phases) if p == "free"]
        counts = {}
        for p in phases:
            counts[p] = counts.get(p, 0) + 1
        print("  rows per phase:", counts, " steady grasp rows:", len(steady))
        check(len(steady) >= 500, "at least 500 steady grasp rows (%d)" % len(steady))
        check(len(free) >= 1000, "at least 1000 free rows (%d)" % len(free))

        def worst(idx, fn):
            return max(((fn(rows[i]), times[i]) for i in idx), default=(float("nan"), 0.0))

        if steady:
            g_dx, g_dx_t = worst(steady, dx)
            g_f, g_f_t = worst(steady, fsum)
            print("  measured: steady grasp max|m_x-s_x| = %.3f um (t %.3f s), "
                  "max|m_f+s_f| = %.4f N (t %.3f s)" % (g_dx * 1e6, g_dx_t, g_f, g_f_t))
            check(g_dx < GRASP_MAX_DX_M, "steady grasp max|m_x-s_x| %.3f um < %.2f um"
                  % (g_dx * 1e6, GRASP_MAX_DX_M * 1e6))
            check(g_f < GRASP_MAX_FSUM_N, "steady grasp max|m_f+s_f| %.4f N < %.3f N"
                  % (g_f, GRASP_MAX_FSUM_N))
        if free:
            f_dx, f_t = worst(free, dx)
            print("  measured: free max|m_x-s_x| = %.3f um (t %.3f s); longest wakeup latency "
                  "%.1f ms" % (f_dx * 1e6, f_t, max_wakeup_s * 1e3))
            check(f_dx < FREE_MAX_DX_M, "free max|m_x-s_x| %.3f um < %.0f um"
                  % (f_dx * 1e6, FREE_MAX_DX_M * 1e6))

    # --- the live modes CSV -----------------------------------------------------------------
    print("== modes CSV (%s)" % f("modes.csv"))
    try:
        _, mheader, mrows = itest.read_recording(f("modes.csv"))
    except (OSError, StopIteration) as e:
        check(False, "modes CSV readable: %s" % e)
        mheader, mrows = [], []
    expected = ["t", "phase"]
    for side in "ms":
        expected += ["%s_X_%s" % (side, m) for m in MODES]
        expected += ["%s_F_%s" % (side, m) for m in MODES]
        expected += ["%s_thd_x" % side, "%s_thd_f" % side]
        expected += ["%s_cr_x_%s" % (side, m) for m in MODES]
        expected += ["%s_cr_f_%s" % (side, m) for m in MODES]
    missing = [c for c in expected if c not in mheader]
    check(not missing, "modes CSV has all %d expected columns (missing %s)" % (len(expected), missing))
    check(len(mrows) == len(rows), "modes rows %d == recording rows %d" % (len(mrows), len(rows)))

    # --- offline analyzer on the live recording ------------------------------------------------
    print("== offline analyzer")
    if os.path.exists(f("rec.csv")):
        try:
            off = subprocess.run([exe["analyzer"], "offline", "-i", f("rec.csv"), "-o",
                                  f("modes-offline.csv"), "--summary"], cwd=work,
                                 capture_output=True, text=True, timeout=procs.remaining(30.0))
            print(off.stdout[-3000:])
            if off.returncode != 0:
                print(off.stderr[-2000:])
            check(off.returncode == 0, "offline analyzer exit code 0 (got %d)" % off.returncode)
        except subprocess.TimeoutExpired:
            check(False, "offline analyzer finishes within its time")
    else:
        check(False, "recording exists for the offline analyzer")

    print("== total %.1f s" % (time.monotonic() - t_begin))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
