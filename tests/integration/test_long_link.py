#!/usr/bin/python3
"""A long but steady link over DDS: 50 ms each way, made by the kernel, through the paper scenario.

Master, slave and analyzer run deploy/scenarios/paper.yaml (23 s) in the namespaced hosts of
deploy/two-host/netns.sh, with control.delay_compensation: mmt (model mediation, docs/control.md)
and the default watchdog (liveness by the gap between arrivals, 50 ms; samples up to 0.3 s old
accepted). Every UDP packet in and out of the slave host is held 50 ms by hapnet-test-netdelay
(NFQUEUE), as in test_network_delay.py; the analyzer's packets are not (they are half the
delayer's work at 10 kHz, and the analyzer pairs by time). Two runs, at 1 kHz and at 10 kHz.
Each must:

  - couple once on each side and stay coupled to the end, with no safe entry, at its rate (a
    full socket send buffer behind the held packets would block the loop: the two-host XMLs
    raise it);
  - measure a round trip of 100 ms (within -1/+10 ms) and mediate (the master's model weight 1);
  - hold the Section 5.2 findings of Shimono, Hatta and Motoi (2013) on the analyzer's live
    recording, by the project's analyzer (itest.paper_findings).

On this 2-core VM the 10 kHz run saturates the machine (three 10 kHz processes and the delayer):
a run that fails while cyclictest beside it, or the delayer itself, was held 40 ms or more is
reported skipped (conftest.py), and CI retries it like the other timing tests.
Needs root, network namespaces, iptables and hapnet-test-netdelay; skipped (77) without them.
Run: /usr/bin/python3 -m pytest -s test_long_link.py [--build BUILD] [--source SOURCE]
"""
import os

import pytest

import itest
from test_network_delay import iptables, kinds, last_rtt_ms, rtt_ms, run_case

DELAY_MS = 50.0
DURATION_S = 28.0  # discovery, the first round trip, 1 s of ramp-in, then 23 s of scenario
RTT_TOLERANCE_MS = (-1.0, 10.0)
# The delayer releases what is due together, at most 0.5 ms late (1% of the delay): a tenth of
# the wake-ups and verdicts at 10 kHz, on a machine the run saturates.
BATCH_US = 500
SCENARIO_S = 24.0  # the master's run: 1 s of ramp-in and the 23 s scenario, then it stops


def test_long_steady_link(options, exe, work, processes, check, stall_probe):
    """50 ms each way at 1 kHz and 10 kHz with model mediation: coupled through the paper
    scenario with no safe entry, and the paper's findings on the live recording."""
    exe.require("master", "slave", "analyzer", "test-netdelay")
    if os.geteuid() != 0:
        pytest.skip("network namespaces and iptables need root")
    if iptables() is None:
        pytest.skip("iptables is not installed (deploy/setup-deps.sh installs it)")
    src = options.source
    itest.remove_leftover_namespaces(os.path.join(src, "deploy", "two-host", "netns.sh"), "nd")
    configs = {k: os.path.join(src, "deploy", "config", "%s.yaml" % k)
               for k in ("master", "slave", "analyzer")}
    overlay = "control: {delay_compensation: mmt}\n"
    for rate_hz in (1000, 10000):
        tag = "mmt%dhz" % rate_hz
        print("== %s: %.0f ms each way, %d Hz" % (tag, DELAY_MS, rate_hz), flush=True)
        r = run_case(options, exe, work, tag, DELAY_MS, DURATION_S, processes, check,
                     configs=configs, overlay=overlay, rate_hz=rate_hz, peer_only=True,
                     batch_us=BATCH_US)
        late_us = (r["delayer"] or {}).get("late_max_us", 0.0)
        print("  delayer: %s packets, released late by at most %.1f ms" % (
            (r["delayer"] or {}).get("packets"), late_us / 1e3))
        if stall_probe is not None:
            stall_probe.note(late_us)
        end = itest.loop_end_ns(r["stats"]["master"], DURATION_S) if r["stats"]["master"] \
            else None
        for side in ("master", "slave"):
            st = r["stats"][side] or {}
            dc = st.get("delay_compensation", {})
            print("  %s: round trip p50 %.2f ms last %.2f ms, coupled %d, safe entries %s, "
                  "final %s, mediation %s, overruns %s" % (
                      side, rtt_ms(st), last_rtt_ms(st), len(kinds(st, "coupled")),
                      st.get("safe_entries"), st.get("final_state"), dc.get("mediation"),
                      st.get("overruns")))
            check(len(kinds(st, "coupled")) == 1, "%s: %s coupled once (%d)"
                  % (tag, side, len(kinds(st, "coupled"))))
            entries = itest.safe_entries_before(st, end if side == "slave" else None)
            check(entries == 0, "%s: %s no safe entry while the peer ran (%s)"
                  % (tag, side, entries))
            lo, hi = 2 * DELAY_MS + RTT_TOLERANCE_MS[0], 2 * DELAY_MS + RTT_TOLERANCE_MS[1]
            check(lo <= last_rtt_ms(st) <= hi, "%s: %s round trip %.1f ms (%.0f-%.0f)"
                  % (tag, side, last_rtt_ms(st), lo, hi))
            # The loop kept its rate: a write that blocked (a full send buffer behind the
            # delayed packets) would stretch the cycles.
            expect = 0.9 * rate_hz * SCENARIO_S
            check(st.get("cycles", 0) >= expect, "%s: %s ran %s cycles (at least %.0f)"
                  % (tag, side, st.get("cycles"), expect))
            check(dc.get("method") == "mmt" and dc.get("mediation") == 1.0,
                  "%s: %s mediated (method %s, weight %s)"
                  % (tag, side, dc.get("method"), dc.get("mediation")))
        found = itest.paper_findings(exe["analyzer"], r["recording"], work(tag + "-summary.md"))
        print("  findings: %s" % found)
        check(found["hold"], "%s: the Section 5.2 findings hold on the live recording (THD x "
              "grasp %.4f vs free %.4f; second modes %s)"
              % (tag, found["thd_grasp"], found["thd_free"], found["second"]))
