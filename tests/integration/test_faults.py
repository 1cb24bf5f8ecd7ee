#!/usr/bin/python3
"""Faults below hapnet, injected by Cyclone DDS itself: master, slave and the live analyzer at
1 kHz on the short grasp scenario, once as shipped and once with Cyclone's
Internal/Test/XmitLossiness at 100 per mille on both nodes (each sender drops 10% of its
packets, discovery included; deploy/faults.py has the other cases).

Checks, with the lossy run: both nodes report the loss (7-13% of the peer's samples), no sample
invalid, no safe entry while the peer ran (10% independent loss never leaves a 50 ms gap), the
steady-grasp bounds of the loopback tests (itest.GRASP_BOUNDS at 1 kHz) hold, and the RMS of
x_m - x_s in steady grasp is at most 1.2 times the run without loss, or 10 nm, whichever is
larger: the simulated encoder resolves 10 nm, and below one count a single run measures
quantization (in 11 repeated runs the fault-free one gave 0.9 to 10 nm, median 1.4 nm, the
lossy one 1.2 to 6.7 nm, median 1.5 nm: deploy/faults.py --repeat). With control.peer_signals: received (the held
samples' velocity and force changes lost) the lossy run gave 14 to 16 nm: this check fails.

Run: /usr/bin/python3 -m pytest -s test_faults.py [--build BUILD] [--source SOURCE] [--keep]"""
import os
import sys

import itest

DOMAIN = 164
PREFIX = "itest_faults_%d_" % os.getpid()
RATE_HZ, DURATION_S = 1000, 7.5
LOSS_PER_MILLE = 100
RATIO, FLOOR_M = 1.2, 10e-9


def test_faults_below_hapnet(options, exe, work, check):
    """The short grasp scenario at 1 kHz, clean and with Cyclone's XmitLossiness 10%: exit codes
    and the pair's checks (itest.check_pair) of both runs, the 1 kHz steady-grasp bounds; at 10%
    loss both nodes report 7-13% loss and no invalid sample, and the steady-grasp RMS of
    x_m - x_s is within max(1.2x the clean run, 10 nm)."""
    print("domain", DOMAIN, "prefix", PREFIX)
    runs = {}
    for tag, internal in (("clean", ""), ("xmit10", "<Test><XmitLossiness>%d</XmitLossiness>"
                                                    "</Test>" % LOSS_PER_MILLE)):
        print("== %s" % tag, flush=True)
        runs[tag] = r = itest.run_fault_case(exe, options.source, work, tag, DOMAIN,
                                             PREFIX + tag + "_", RATE_HZ, DURATION_S, internal)
        for name, code in sorted(r["rc"].items()):
            check(code == 0, "%s exit code 0 (got %s)" % (name, code))
        itest.check_pair(r["stats"], tag, DURATION_S, 100.0 if tag == "xmit10" else 1.0)
        tr = r["tracking"]
        print("  %s: steady grasp %d rows, RMS x_m-x_s %.2f nm (max %.1f nm), RMS f_m+f_s %.2f mN "
              "(max %.1f mN)" % (tag, tr["rows"], tr["rms_dx_m"] * 1e9, tr["max_dx_m"] * 1e9,
                                 tr["rms_fsum_N"] * 1e3, tr["max_fsum_N"] * 1e3))
        check(tr["rows"] >= 1000, "%s: at least 1 s of steady grasp recorded (%d rows)"
              % (tag, tr["rows"]))
        max_dx, max_f = itest.GRASP_BOUNDS[RATE_HZ]
        check(tr["max_dx_m"] < max_dx and tr["max_fsum_N"] < max_f,
              "%s: steady-grasp bounds hold (max|dx| %.3f um < %.1f um, max|f_m+f_s| %.4f N < "
              "%.3f N)" % (tag, tr["max_dx_m"] * 1e6, max_dx * 1e6, tr["max_fsum_N"], max_f))
    lossy = runs["xmit10"]["stats"]
    for side in ("master", "slave"):
        loss = itest.loss_percent(lossy[side])
        check(loss is not None and 7.0 <= loss <= 13.0,
              "%s reports Cyclone's 10%% loss (%s%%)" % (side, loss))
        check(lossy[side].get("invalid") == 0, "%s: no sample invalid (%s)"
              % (side, lossy[side].get("invalid")))
    clean, bad = runs["clean"]["tracking"]["rms_dx_m"], runs["xmit10"]["tracking"]["rms_dx_m"]
    budget = max(RATIO * clean, FLOOR_M)
    print("  steady-grasp RMS x_m-x_s: %.2f nm at 10%% loss against %.2f nm without (%.2fx); "
          "budget %.1f nm" % (bad * 1e9, clean * 1e9, bad / clean if clean else float("inf"),
                              budget * 1e9))
    check(bad <= budget, "at 10%% loss the tracking is within max(1.2x, 10 nm) of the clean run "
          "(%.2f nm <= %.2f nm)" % (bad * 1e9, budget * 1e9))
    if not check.failed:
        return
    for name in ("master-xmit10", "slave-xmit10", "analyzer-xmit10"):
        print("---- %s.log (tail)\n%s" % (name, itest.tail(work(name + ".log"))))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
