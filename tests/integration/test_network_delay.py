#!/usr/bin/python3
"""Network delay below hapnet: the kernel holds the packets, not hapnet's link emulator.

Master, slave and analyzer run the short grasp scenario at 1 kHz in the namespaced hosts of
deploy/two-host/netns.sh (insecure, the two-host Cyclone XMLs). On the slave host an iptables
rule hands every UDP packet in and out of eth0 to NFQUEUE, and hapnet-test-netdelay
(tests/tools/netdelay.cpp) accepts each one DELAY after it came: every packet between master
and slave hosts is delayed DELAY each way, discovery included. Netem does the same where the
kernel has it; this one has not. Two runs:

  5 ms      coupled, no safe entry, the nodes' round trip p50 is 10 ms (2 x 5 ms) plus at
            most 2 ms (the namespaced hosts' own round trip is 0.1-0.3 ms), and the
            steady-grasp bounds of the loopback tests hold;
  60 ms     with watchdog.max_delay_s 0.055 (an overlay config; the default, 0.3 s, would
            couple: liveness goes by the gap between arrivals): every peer sample is older
            than the largest acceptable delay on arrival, so neither node couples, and each
            says once why ("peer samples too old"). Until the first round trip is known a
            sample's age looks small, so a node may start its ramp-in; it must be safe
            (samples too old, or peer timeout) within 2 x 60 ms + the timeout + 30 ms of that.
            Both measure a round trip of 120 ms (the last one, within -1/+10 ms: the histogram
            resolves up to 20 ms) and end safe or waiting.

The delayer's own release lateness (p50 below 0.2 ms) and packet counts are checked too.
Needs root, network namespaces, iptables and hapnet-test-netdelay (libnetfilter-queue);
skipped (77) without them.
Run: /usr/bin/python3 -m pytest -s test_network_delay.py [--build BUILD] [--source SOURCE]
"""
import json
import os
import shutil
import subprocess
import sys
import time

import pytest

import itest

DOMAIN = 176
PREFIX = "itest_netdelay_%d_" % os.getpid()
NAME = "nd%d" % os.getpid()
QUEUE = 3
RATE_HZ = 1000
COUPLE_TIMEOUT_S = 15.0
DELAY_TOLERANCE_MS = (0.0, 2.0)       # measured round trip against 2 x delay
LONG_RTT_TOLERANCE_MS = (-1.0, 10.0)
# The 60 ms run's watchdog: samples older than 55 ms are too old (the default, 0.3 s, couples).
LONG_WATCHDOG = "{max_delay_s: 0.055}"
DELAYER_LATE_P50_US = 200.0
MASTER_HOST = "192.0.2.1"             # the master's address in deploy/two-host/netns.sh


def iptables():
    """The iptables command (nft-based first, then legacy), or None."""
    for name in ("iptables", "iptables-legacy"):
        path = shutil.which(name) or (os.path.exists("/usr/sbin/" + name) and "/usr/sbin/" + name)
        if path:
            return path
    return None


def run_case(options, exe, work, tag, delay_ms, duration_s, processes, check, watchdog=None,
             configs=None, overlay="", rate_hz=RATE_HZ, peer_only=False, batch_us=0):
    """One run of duration_s (the master's) with the slave host's packets delayed delay_ms
    each way (0: no delayer); @p watchdog, if given, is a YAML flow mapping over both configs'
    watchdog section, and @p overlay more YAML over both node configs. @p configs maps
    "master", "slave" and "analyzer" to config files (default: the short grasp's). With
    @p peer_only only the packets between the slave and the master host are delayed, not the
    analyzer's (half the delayer's work at 10 kHz); @p batch_us is the delayer's --batch-us.
    Returns {"rc", "stats": {side: JSON or None}, "delayer": JSON or None, "tracking",
    "recording": path}."""
    src = options.source
    script = os.path.join(src, "deploy", "two-host", "netns.sh")
    cfg = os.path.join(src, "tests", "integration", "config")
    configs = configs or {k: os.path.join(cfg, "%s-grasp-short.yaml" % k)
                          for k in ("master", "slave", "analyzer")}
    xml = os.path.join(src, "deploy", "two-host", "cyclonedds-%s-host.xml")
    f = lambda name: work("%s-%s" % (tag, name))
    up = itest.netns(script, NAME, "up")
    if up.returncode == 77:
        pytest.skip("network namespaces cannot be made here")
    if up.returncode != 0:
        print(up.stdout)
        pytest.fail("setup error: netns.sh up failed (%d)" % up.returncode, pytrace=False)
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    procs = processes(env, time.monotonic() + duration_s + 60)
    host = lambda h: ["ip", "netns", "exec", "%s-%s" % (NAME, h)]
    rc = {}
    try:
        if delay_ms > 0:
            procs.start("delayer-" + tag, host("slave") + [
                exe["test-netdelay"], "--queue", str(QUEUE), "--delay-ms", str(delay_ms),
                "--priority", "85", "--stats", f("delayer.json"), "--batch-us", str(batch_us)])
            time.sleep(0.3)
            if procs["delayer-" + tag].poll() is not None:
                print(itest.tail(procs.log("delayer-" + tag)))
                pytest.fail("setup error: hapnet-test-netdelay did not start", pytrace=False)
            for chain, direction, peer in (("OUTPUT", "-o", "-d"), ("INPUT", "-i", "-s")):
                only = [peer, MASTER_HOST] if peer_only else []
                r = subprocess.run(host("slave") + [iptables(), "-A", chain, direction, "eth0",
                                                    "-p", "udp"] + only +
                                   ["-j", "NFQUEUE", "--queue-num", str(QUEUE), "--queue-bypass"],
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                if r.returncode != 0:
                    print(r.stdout)
                    pytest.fail("setup error: iptables %s NFQUEUE rule failed" % chain,
                                pytrace=False)
        common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX + tag + "_", "-q"]
        procs.start("analyzer-" + tag, host("analyzer") + [
            exe["analyzer"], "live", "-c", configs["analyzer"],
            "--dds-config", xml % "analyzer", "--recording", f("rec.csv"), "--output",
            f("modes.csv")] + common)
        for side in ("slave", "master"):
            config = configs[side]
            if watchdog or overlay:
                with open(f("%s.yaml" % side), "w") as out:
                    out.write("base: %s\n" % config)
                    if watchdog:
                        out.write("watchdog: %s\n" % watchdog)
                    out.write(overlay)
                config = f("%s.yaml" % side)
            procs.start("%s-%s" % (side, tag), host(side) + [
                exe[side], "-c", config,
                "--dds-config", xml % side, "--no-security", "--rate", str(rate_hz),
                "--stats-file", f("%s-stats.json" % side)] + common +
                (["--duration", str(duration_s)] if side == "master" else []))
            if side == "slave":
                time.sleep(0.5)
        master = procs["master-" + tag]
        try:
            rc["master"] = master.wait(timeout=duration_s + COUPLE_TIMEOUT_S + 10)
        except subprocess.TimeoutExpired:
            check(False, "%s: the master stops after its --duration" % tag)
        rc.update(procs.stop_many(["slave-" + tag, "analyzer-" + tag]))
        if delay_ms > 0:
            rc["delayer"] = procs.stop("delayer-" + tag)
    finally:
        procs.close()
        down = itest.netns(script, NAME, "down")
        check(down.returncode == 0, "%s: namespaces removed" % tag)
    stats = {side: itest.load_json(f("%s-stats.json" % side), "%s %s stats" % (tag, side))
             for side in ("master", "slave")}
    delayer = itest.load_json(f("delayer.json"), tag + " delayer stats") if delay_ms > 0 else None
    for name, code in sorted(rc.items()):
        check(code == 0, "%s: %s exit code 0 (got %s)" % (tag, name, code))
    return {"rc": rc, "stats": stats, "delayer": delayer,
            "tracking": itest.grasp_tracking(f("rec.csv"), 5), "recording": f("rec.csv")}


def rtt_ms(st):
    return st.get("round_trip", {}).get("p50_us", float("nan")) / 1e3 if st else float("nan")


def last_rtt_ms(st):
    return st.get("last_round_trip_ms", float("nan")) if st else float("nan")


def kinds(st, kind):
    return [e for e in (st or {}).get("events", []) if e.get("kind") == kind]


def test_network_delay(options, exe, work, processes, check):
    """5 ms and 60 ms each way on the slave host (NFQUEUE): coupling, round trips against the
    delay, safe entries, steady-grasp bounds; at 60 ms, above max_delay_s, never coupled."""
    exe.require("master", "slave", "analyzer", "test-netdelay")
    if os.geteuid() != 0:
        pytest.skip("network namespaces and iptables need root")
    if iptables() is None:
        pytest.skip("iptables is not installed (deploy/setup-deps.sh installs it)")
    itest.remove_leftover_namespaces(os.path.join(options.source, "deploy", "two-host",
                                                  "netns.sh"), "nd")
    print("domain", DOMAIN, "prefix", PREFIX, "namespaces", NAME + "-*")
    runs = {}
    # 7.5 s: 2 s of steady grasp after the coupling (tests/integration/config/grasp-short.yaml).
    for tag, delay_ms, duration_s, watchdog in (("delay5", 5.0, 7.5, None),
                                                ("delay60", 60.0, 4.0, LONG_WATCHDOG)):
        print("== %s: %.0f ms each way" % (tag, delay_ms), flush=True)
        r = runs[tag] = run_case(options, exe, work, tag, delay_ms, duration_s, processes,
                                 check, watchdog)
        tr = r["tracking"]
        for side in ("master", "slave"):
            st = r["stats"][side] or {}
            print("  %s: round trip p50 %.2f ms p99 %.2f ms last %.2f ms, coupled %d, safe "
                  "entries %s (%s), final %s (%s), lost %s" % (
                      side, rtt_ms(st), st.get("round_trip", {}).get("p99_us", 0) / 1e3,
                      last_rtt_ms(st),
                      len(kinds(st, "coupled")), st.get("safe_entries"),
                      ", ".join(sorted({e.get("reason", "?") for e in kinds(st, "safe")})) or "-",
                      st.get("final_state"), st.get("final_reason"), st.get("lost")))
        if tr["rows"]:
            print("  steady grasp: %d rows, RMS x_m-x_s %.2f nm (max %.1f nm), RMS f_m+f_s "
                  "%.2f mN" % (tr["rows"], tr["rms_dx_m"] * 1e9, tr["max_dx_m"] * 1e9,
                               tr["rms_fsum_N"] * 1e3))
        if r["delayer"]:
            print("  delayer: %s" % json.dumps(r["delayer"]))

    r = runs["delay5"]
    end = itest.loop_end_ns(r["stats"]["master"], 7.5) if r["stats"]["master"] else None
    for side in ("master", "slave"):
        st = r["stats"][side] or {}
        check(len(kinds(st, "coupled")) == 1, "delay5: %s coupled once (%d)"
              % (side, len(kinds(st, "coupled"))))
        entries = itest.safe_entries_before(st, end if side == "slave" else None)
        check(entries == 0, "delay5: %s no safe entry while the peer ran (%s)" % (side, entries))
        lo, hi = 10.0 + DELAY_TOLERANCE_MS[0], 10.0 + DELAY_TOLERANCE_MS[1]
        check(lo <= rtt_ms(st) <= hi, "delay5: %s round trip p50 %.2f ms, 2 x 5 ms delay "
              "(%.1f-%.1f)" % (side, rtt_ms(st), lo, hi))
    tr = r["tracking"]
    max_dx, max_f = itest.GRASP_BOUNDS[RATE_HZ]
    check(tr["rows"] >= 1000 and tr["max_dx_m"] < max_dx and tr["max_fsum_N"] < max_f,
          "delay5: steady-grasp bounds hold over %d rows (max|dx| %.3f um < %.1f um, "
          "max|f_m+f_s| %.4f N < %.3f N)" % (tr["rows"], tr["max_dx_m"] * 1e6, max_dx * 1e6,
                                             tr["max_fsum_N"], max_f))

    long = runs["delay60"]
    for side in ("master", "slave"):
        st = long["stats"][side] or {}
        check(not kinds(st, "coupled"), "delay60: %s never coupled (%d)"
              % (side, len(kinds(st, "coupled"))))
        lo, hi = 120.0 + LONG_RTT_TOLERANCE_MS[0], 120.0 + LONG_RTT_TOLERANCE_MS[1]
        check(lo <= last_rtt_ms(st) <= hi, "delay60: %s measured a round trip of %.1f ms "
              "(%.0f-%.0f)" % (side, last_rtt_ms(st), lo, hi))
        # The histogram has 1 ms bins above 20 ms: its p50 is the bin's start, 1 ms below.
        check(lo - 1.0 <= rtt_ms(st) <= hi, "delay60: %s round trip p50 %.1f ms in the "
              "histogram (%.0f-%.0f)" % (side, rtt_ms(st), lo - 1.0, hi))
        timeout_ms = st.get("peer_timeout_ms", 50.0)
        max_delay_ms = st.get("max_delay_ms", 0.0)
        check(max_delay_ms == 55.0, "delay60: %s ran with max_delay_ms %s (55)"
              % (side, max_delay_ms))
        for ramp in kinds(st, "ramp_in"):
            after = [e for e in kinds(st, "safe") if e["monotonic_ns"] >= ramp["monotonic_ns"]]
            took_ms = (after[0]["monotonic_ns"] - ramp["monotonic_ns"]) * 1e-6 if after else None
            print("  delay60: %s ramp-in at t=%.3f s, safe (%s) %s ms later" % (
                side, ramp.get("t_s", 0), after[0].get("reason") if after else "never",
                "%.1f" % took_ms if took_ms is not None else "-"))
            check(took_ms is not None and
                  after[0].get("reason") in ("peer samples too old", "peer timeout") and
                  took_ms <= 120.0 + timeout_ms + 30.0,
                  "delay60: %s safe (samples too old) within 2 x 60 + %g + 30 ms of a ramp-in "
                  "on samples of unknown age (%s ms)" % (side, timeout_ms, took_ms))
        waiting = kinds(st, "waiting")
        check(len(waiting) == 1 and waiting[0].get("reason") == "peer samples too old" and
              waiting[0].get("peer_age_ms", 0) > max_delay_ms,
              "delay60: %s said once why it waits (%s)" % (
                  side, ", ".join("%s at %.1f ms" % (e.get("reason"), e.get("peer_age_ms", 0))
                                  for e in waiting) or "no waiting event"))
        if st.get("final_state") == "waiting":
            check(st.get("final_reason") == "peer samples too old",
                  "delay60: %s final reason %s" % (side, st.get("final_reason")))
        check(st.get("final_state") in ("waiting", "safe"),
              "delay60: %s ends %s (%s), not coupled" % (side, st.get("final_state"),
                                                         st.get("final_reason")))
    for tag in ("delay5", "delay60"):
        d = runs[tag]["delayer"] or {}
        check(d.get("packets", 0) > 2000, "%s: the delayer held %s packets" % (tag,
                                                                             d.get("packets")))
        check(d.get("late_p50_us", 1e9) < DELAYER_LATE_P50_US,
              "%s: the delayer released on time (late p50 %.1f us, p99 %.1f us, max %.1f us)"
              % (tag, d.get("late_p50_us", -1), d.get("late_p99_us", -1),
                 d.get("late_max_us", -1)))


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
