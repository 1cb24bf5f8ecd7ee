#!/usr/bin/python3
"""Integration test of deadband coding over DDS (link.deadband, issue 26): the pair at 10 kHz
with deploy/config/{master,slave}-deadband.yaml through the whole paper scenario, and a live
analyzer recording from the telemetry. Each receiving node counts at most 5% of the cycles'
samples (and at least the keep-alives), the sending side's count matches, nothing is lost, no
safe entry; the recording holds every cycle, its m_sent / s_sent marks agree with the nodes'
counts, and the Section 5.2 findings hold on it.

Run: /usr/bin/python3 -m pytest -s test_deadband.py [--build BUILD] [--source SOURCE] [--keep]
"""

import os
import subprocess
import sys
import time

import itest

DOMAIN = 167
PREFIX = "itest_deadband_%d_" % os.getpid()
RATE_HZ = 10000
KEEPALIVE_HZ = 200.0          # the configs' keepalive_hz
MAX_FRACTION = 0.05           # received samples / cycles (the goal: 95% fewer)
MAX_OVERRUN_PCT = 5.0
DEADLINE_S = 110.0


def test_deadband_over_dds(options, exe, work, processes, check, stall_probe):
    t_begin = time.monotonic()
    cfg = os.path.join(options.source, "deploy", "config")
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX]
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    procs = processes(env, deadline=t_begin + DEADLINE_S)
    try:
        rc = itest.run_paper_pair(procs, exe, cfg, "master-deadband.yaml",
                                  "slave-deadband.yaml", common, f)
    finally:
        procs.close()
    print("== exit codes:", rc)
    for name in ("master", "slave", "analyzer"):
        check(rc.get(name) == 0, "%s exit code 0 (got %s)" % (name, rc.get(name)))
    stats = {side: itest.load_json(f(side + "-stats.json"), side + " stats JSON")
             for side in ("master", "slave")}
    end_ns = itest.loop_end_ns(stats["master"], (stats["master"].get("cycles") or 0) / RATE_HZ)
    for side, peer in (("master", "slave"), ("slave", "master")):
        st, ps = stats[side], stats[peer]
        cycles = st.get("cycles") or 0
        pct = 100.0 * (st.get("overruns") or 0) / cycles if cycles else 100.0
        recv, sent = st.get("samples_received_per_s", 0.0), ps.get("samples_sent_per_s", 0.0)
        print("  %s: received %.1f samples a second (the %s sent %.1f), accepted %s, lost %s, "
              "overruns %.2f%%, deadband %s" % (side, recv, peer, sent, st.get("accepted"),
                                                st.get("lost"), pct, st.get("deadband")))
        check(st.get("deadband") == "axes, predict", "%s: deadband on (%s)"
              % (side, st.get("deadband")))
        check(recv <= MAX_FRACTION * RATE_HZ, "%s: received %.1f samples a second <= %.0f (95%% "
              "fewer than the %d cycles)" % (side, recv, MAX_FRACTION * RATE_HZ, RATE_HZ))
        check(recv >= 0.9 * KEEPALIVE_HZ, "%s: received %.1f samples a second >= the keep-alives"
              % (side, recv))
        # The slave runs on after the master: it sends more than the master accepts.
        check(st.get("lost") == 0 and 0 < st.get("accepted", 0) <= ps.get("sent", 0),
              "%s: accepted %s of the %s the %s sent, lost %s" % (
                  side, st.get("accepted"), ps.get("sent"), peer, st.get("lost")))
        check(pct <= MAX_OVERRUN_PCT, "%s: overruns %.2f%% <= %g%%" % (side, pct,
                                                                        MAX_OVERRUN_PCT))
        n = itest.safe_entries_before(st, end_ns if side == "slave" else None)
        check(n == 0, "%s: no safe entry while the peer ran (%d)" % (side, n))
    print("== the recording holds every cycle, marked where its sample was sent")
    _, col, rows = itest.read_pair_recording(f("rec.csv"), 5)
    itest.check_lossless(rows, col, procs.log("analyzer"), stats, "deadband")
    if rows and "m_sent" in col:
        marked = sum(1 for r in rows if float(r[col["m_sent"]]) == 1.0)
        sent = stats["master"].get("sent", 0)
        print("  rows %d, m_sent marked %d, master sent %s" % (len(rows), marked, sent))
        check(abs(marked - sent) <= 2, "m_sent marks %d rows, the master sent %s" % (marked, sent))
    else:
        check(False, "the recording has an m_sent column")
    found = itest.paper_findings(exe["analyzer"], f("rec.csv"), f("summary.md"))
    print("  findings: %s" % found)
    check(found["hold"], "the Section 5.2 findings hold on the recording (THD x grasp %.4f vs "
          "free %.4f; second modes %s)" % (found["thd_grasp"], found["thd_free"],
                                           found["second"]))
    print("== total %.1f s" % (time.monotonic() - t_begin))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
