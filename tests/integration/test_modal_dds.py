#!/usr/bin/python3
"""Integration test of control in the modal space over DDS (control.modal_space, issue 27): the
pair at 10 kHz with deploy/config/{master,slave}-grasp-soft.yaml through the whole paper
scenario, and a live analyzer recording from the telemetry. Both nodes report the modal law,
nothing is lost, no safe entry, the recording holds every cycle, the Section 5.2 findings hold
on it, and its per-mode tracking shows the soft grasp: a0's F_m + F_s in the grasp at most 0.6
times, and its X_m - X_s at least 2 times, those of the per-axis law (paper.yaml in the lockstep
simulation, run here as the reference).

Run: /usr/bin/python3 -m pytest -s test_modal_dds.py [--build BUILD] [--source SOURCE] [--keep]
"""

import os
import subprocess
import sys
import time

import itest

DOMAIN = 168
PREFIX = "itest_modal_%d_" % os.getpid()
RATE_HZ = 10000
MAX_OVERRUN_PCT = 5.0
DEADLINE_S = 110.0


def test_modal_control_over_dds(options, exe, work, processes, check, stall_probe):
    t_begin = time.monotonic()
    cfg = os.path.join(options.source, "deploy", "config")
    f = work
    print("== the per-axis reference: paper.yaml in the lockstep simulation")
    subprocess.run([exe["sim"], "-s", os.path.join(options.source, "deploy", "scenarios",
                                                    "paper.yaml"),
                    "-o", f("ref.csv"), "--record-rate", "1000", "-q"], check=True)
    itest.paper_findings(exe["analyzer"], f("ref.csv"), f("ref-summary.md"))
    ref = itest.per_mode_tracking(f("ref-summary.md"))
    print("  reference grasp:", ref.get("grasp"))
    print("domain", DOMAIN, "prefix", PREFIX)
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX]
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    procs = processes(env, deadline=t_begin + DEADLINE_S)
    try:
        rc = itest.run_paper_pair(procs, exe, cfg, "master-grasp-soft.yaml",
                                  "slave-grasp-soft.yaml", common, f)
    finally:
        procs.close()
    print("== exit codes:", rc)
    for name in ("master", "slave", "analyzer"):
        check(rc.get(name) == 0, "%s exit code 0 (got %s)" % (name, rc.get(name)))
    stats = {side: itest.load_json(f(side + "-stats.json"), side + " stats JSON")
             for side in ("master", "slave")}
    end_ns = itest.loop_end_ns(stats["master"], (stats["master"].get("cycles") or 0) / RATE_HZ)
    for side in ("master", "slave"):
        st = stats[side]
        cycles = st.get("cycles") or 0
        pct = 100.0 * (st.get("overruns") or 0) / cycles if cycles else 100.0
        law = st.get("control_law", "")
        print("  %s: control law %r, lost %s, overruns %.2f%%" % (side, law, st.get("lost"), pct))
        check(law.startswith("modal space: a0 bilateral kp 2500 kv 100 kf 2"),
              "%s: runs the modal law of the config (%s)" % (side, law))
        check(st.get("lost") == 0, "%s: lost %s" % (side, st.get("lost")))
        check(pct <= MAX_OVERRUN_PCT, "%s: overruns %.2f%% <= %g%%" % (side, pct,
                                                                        MAX_OVERRUN_PCT))
        n = itest.safe_entries_before(st, end_ns if side == "slave" else None)
        check(n == 0, "%s: no safe entry while the peer ran (%d)" % (side, n))
    _, col, rows = itest.read_pair_recording(f("rec.csv"), 5)
    itest.check_lossless(rows, col, procs.log("analyzer"), stats, "modal")
    found = itest.paper_findings(exe["analyzer"], f("rec.csv"), f("summary.md"))
    print("  findings: %s" % found)
    check(found["hold"], "the Section 5.2 findings hold on the recording (THD x grasp %.4f vs "
          "free %.4f; second modes %s)" % (found["thd_grasp"], found["thd_free"],
                                           found["second"]))
    live = itest.per_mode_tracking(f("summary.md"))
    print("  live grasp:", live.get("grasp"))
    if "grasp" in live and "grasp" in ref:
        (x, fs), (rx, rf) = live["grasp"]["a0"], ref["grasp"]["a0"]
        check(fs <= 0.6 * rf, "a0's RMS F_m + F_s in the grasp %.3f N <= 0.6 x the per-axis "
              "law's %.3f N" % (fs, rf))
        check(x >= 2.0 * rx, "a0's RMS X_m - X_s in the grasp %.2f um >= 2 x the per-axis "
              "law's %.2f um (the soft grasp gives way)" % (x, rx))
    else:
        check(False, "both summaries have the per-mode table with a grasp row")
    print("== total %.1f s" % (time.monotonic() - t_begin))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
