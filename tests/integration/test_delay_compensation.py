#!/usr/bin/python3
"""Integration test: time-domain passivity over real DDS at 100 ms one-way. Master, slave and
the live analyzer on loopback at 1 kHz; each node's receive-path emulator delays the peer's
samples by 100 ms (+ up to 10 ms jitter) and drops 10%; control.delay_compensation: tdpa on both,
the default watchdog (liveness by the 50 ms gap between arrivals, samples up to max_delay_s 0.3 s
old accepted: nothing to raise for this delay). About 12 s of the paper scenario.

Checks: no safe entry while both ran; the passivity observers never saw the channel release
more energy than entered (min margin >= 0); the controllers acted; the positions stay bounded
(max |x_m - x_s| < 10 mm, the sweep's stability criterion; measured 7.2 mm: the position drift
the passivity method trades for stability, where the uncompensated law diverges:
tests/test_bilateral.cpp); and
both sides report the method in their statistics.

Run: /usr/bin/python3 -m pytest -s test_delay_compensation.py [--build BUILD] [--source SOURCE]
[--keep]"""
import math
import os
import sys
import time

import itest

DOMAIN = 162
PREFIX = "itest_delaycomp_%d_" % os.getpid()
DELAY_S, JITTER_S, LOSS = 0.1, 0.01, 0.1
DURATION_S = 12.0
MAX_DX_M = 10e-3
AXES = 5


def test_delay_compensation(options, exe, work, processes, check):
    """12 s at 1 kHz with 100 ms (+10 ms) one-way and 10% loss emulated, tdpa on both nodes:
    exit codes; both run tdpa, never a negative passivity margin, the delay is there; no safe
    entry while both ran; the controllers dissipated energy; max |x_m - x_s| < 10 mm."""
    cfg = os.path.join(options.source, "deploy", "config")
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    configs = {}
    for side in ("master", "slave"):
        configs[side] = f("%s.yaml" % side)
        with open(configs[side], "w") as out:
            out.write("base: %s\nrate_hz: 1000\ncontrol: {delay_compensation: tdpa}\n"
                      "link_emulator: {delay_s: %g, jitter_s: %g, loss_rate: %g, seed: %d}\n"
                      % (os.path.join(cfg, side + ".yaml"), DELAY_S, JITTER_S, LOSS,
                         1 if side == "master" else 2))
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX, "-q"]
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    procs = processes(env, deadline=time.monotonic() + 100)
    rc = {}
    try:
        procs.start("analyzer", [exe["analyzer"], "live", "-c",
                                 os.path.join(cfg, "analyzer.yaml"), "--recording", f("rec.csv"),
                                 "--output", f("modes.csv")] + common)
        procs.start("slave", [exe["slave"], "-c", configs["slave"], "--stats-file",
                              f("slave.json")] + common)
        time.sleep(0.5)
        master = procs.start("master", [exe["master"], "-c", configs["master"],
                                        "--stats-file", f("master.json"), "--duration",
                                        str(DURATION_S)] + common)
        rc["master"] = master.wait(timeout=procs.remaining(DURATION_S + 30))
        rc.update(procs.stop_many(("slave", "analyzer")))
    finally:
        procs.close()
    for name in ("master", "slave", "analyzer"):
        check(rc.get(name) == 0, "%s exit code 0 (got %s)" % (name, rc.get(name)))
    stats = {}
    for side in ("master", "slave"):
        st = itest.load_json(f(side + ".json"), side + " stats")
        if not st:
            continue
        stats[side] = st
        dc = st.get("delay_compensation", {})
        print("  %s: cycles %d, safe entries %d, lost %d, round trip p50 %.1f ms; tdpa "
              "dissipated %.4g J, min margin %.3g J"
              % (side, st["cycles"], st["safe_entries"], st["lost"],
                 st["round_trip"]["p50_us"] / 1e3, dc.get("dissipated_J", float("nan")),
                 dc.get("min_margin_J", float("nan"))))
        check(dc.get("method") == "tdpa", "%s runs the passivity method" % side)
        check(dc.get("min_margin_J", -1) >= -1e-9,
              "%s: the channel never released more energy than entered (min margin %g J)"
              % (side, dc.get("min_margin_J", float("nan"))))
        check(st["round_trip"]["p50_us"] > 2e5, "%s: the emulated delay is there (round trip "
              "p50 %.0f ms > 200 ms)" % (side, st["round_trip"]["p50_us"] / 1e3))
    if "master" in stats and "slave" in stats:
        check(stats["master"]["safe_entries"] == 0, "the master never went safe")
        end = itest.loop_end_ns(stats["master"], DURATION_S)
        check(itest.safe_entries_before(stats["slave"], end) == 0,
              "the slave never went safe while the master ran")
        acted = sum(s.get("delay_compensation", {}).get("dissipated_J", 0) for s in stats.values())
        check(acted > 0, "the passivity controllers acted (%.4g J dissipated)" % acted)
    meta, col, rows = itest.read_pair_recording(f("rec.csv"), AXES)
    check(len(rows) > 5000, "the analyzer recorded > 5000 rows (%d)" % len(rows))
    worst = 0.0
    for r in rows:
        dx = max(abs(float(r[col["m_x%d" % k]]) - float(r[col["s_x%d" % k]]))
                 for k in range(1, AXES + 1))
        if not math.isfinite(dx):
            worst = float("inf")
            break
        worst = max(worst, dx)
    print("  measured: max |x_m - x_s| %.3f mm (bound %.1f mm)" % (worst * 1e3, MAX_DX_M * 1e3))
    check(worst < MAX_DX_M, "positions stay bounded: max |x_m - x_s| %.3f mm < %.1f mm"
          % (worst * 1e3, MAX_DX_M * 1e3))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
