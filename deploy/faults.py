#!/usr/bin/python3
"""Faults below hapnet: loss and delay injected by Cyclone DDS and by the kernel, not by hapnet's
own link emulator. For each case master, slave and the live analyzer run the short grasp
scenario (tests/integration/config/*grasp-short*) on loopback, and the table says what the
nodes report (loss, invalid samples, safe entries and their reasons) and how the steady-grasp
tracking compares with the run without a fault.

Cases:
  baseline   the loopback Cyclone XML as shipped
  xmit10     Cyclone's Internal/Test/XmitLossiness 100: each sender drops 10% of its packets
  xmit30     the same at 30%
  rcvbuf     Internal/SocketReceiveBufferSize 2048 B (the kernel's minimum is about that):
             the kernel drops what the receive thread does not take in time (UDP RcvbufErrors)
  veth       a cable pulled and plugged back in between two network namespaces: runs
             tests/integration/test_two_host.py (root only) and quotes its outage figures

Tracking in steady grasp sits at the 10 nm encoder count, where one run differs from the next
by 2-3 times: --repeat N runs each loopback case N times in turn (baseline, xmit10, ...,
baseline, xmit10, ...) and the table gives the median RMS, the range, and the ratio of medians.

Usage: deploy/faults.py [--build build] [--out out/faults] [--rate 1000] [--duration 7.5]
                        [--cases baseline,xmit10,xmit30,rcvbuf,veth] [--repeat 1]
Writes <out>/faults.md (the table) and <out>/faults.json. Needs /usr/bin/python3 only.
"""
import argparse
import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
import itest  # noqa: E402

CASES = {
    "baseline": ("no fault", ""),
    "xmit10": ("Cyclone XmitLossiness 10%", "<Test><XmitLossiness>100</XmitLossiness></Test>"),
    "xmit30": ("Cyclone XmitLossiness 30%", "<Test><XmitLossiness>300</XmitLossiness></Test>"),
    "rcvbuf": ("socket receive buffer 2048 B",
               '<SocketReceiveBufferSize min="2048B" max="2048B"/>'),
}


def reasons(st, end_ns):
    """Safe entries by reason, before end_ns (the master's end; None: all)."""
    seen = {}
    for e in st.get("events", []):
        if e.get("kind") == "safe" and (end_ns is None or e.get("monotonic_ns", 0) < end_ns):
            seen[e.get("reason", "?")] = seen.get(e.get("reason", "?"), 0) + 1
    return ", ".join("%s x%d" % kv for kv in sorted(seen.items())) or "-"


def run_loopback(args, name, n, rep=0):
    label, internal = CASES[name]
    work = os.path.join(args.out, name if rep == 0 else "%s-%d" % (name, rep))
    os.makedirs(work, exist_ok=True)
    r = itest.run_fault_case(args.exe, ROOT, work, name, 170 + n,
                             "faults_%s_%d_%d_" % (name, rep, os.getpid()), args.rate,
                             args.duration, internal)
    row = {"case": name, "fault": label, "rcvbuf_errors": r["rcvbuf_errors"],
           "tracking": r["tracking"], "exit_codes": r["rc"]}
    end = itest.loop_end_ns(r["stats"]["master"], args.duration) if r["stats"]["master"] else None
    for side in ("master", "slave"):
        st = r["stats"][side]
        row[side] = {"loss_pct": itest.loss_percent(st), "invalid": st.get("invalid"),
                     "safe_entries": itest.safe_entries_before(st, end if side == "slave"
                                                               else None) if st else None,
                     "safe_reasons": reasons(st, end if side == "slave" else None)
                     if st else "-",
                     "rtt_p50_us": st.get("round_trip", {}).get("p50_us"),
                     "rtt_p99_us": st.get("round_trip", {}).get("p99_us"),
                     "max_peer_age_ms": st.get("peer_age", {}).get("max_us", 0) / 1e3
                     if isinstance(st.get("peer_age"), dict) else None}
    return row


def run_veth(args):
    """The two-host test (pytest), insecure (quicker), with its outage figures quoted; exit
    status 77: skipped."""
    r = subprocess.run(["/usr/bin/python3", "-m", "pytest", "-q", "-s", "-rfEs", "-p",
                        "no:cacheprovider", os.path.join(ROOT, "tests", "integration",
                                                         "test_two_host.py"),
                        "--build", args.build, "--source", ROOT, "--insecure"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=400)
    with open(os.path.join(args.out, "veth.log"), "w") as f:
        f.write(r.stdout)
    lines = [l.strip() for l in r.stdout.splitlines()
             if re.search(r"safe [0-9.]+ ms after the cut|ramp-in [0-9.]+ s and coupled|"
                          r"steady grasp|max\|m_x", l)]
    return {"case": "veth", "fault": "veth cable pulled 1.5 s, then 12 s (longer than the lease)",
            "exit_code": r.returncode, "skipped": r.returncode == 77, "quoted": lines}


def median(values):
    v = sorted(x for x in values if isinstance(x, (int, float)) and x == x)
    if not v:
        return float("nan")
    return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])


def summarise(case_runs):
    """One table row from the runs of a case: the median and range of the steady-grasp RMS,
    loss and invalid counts summed over the runs' percentages (mean), safe entries summed."""
    first = case_runs[0]
    row = {"case": first["case"], "fault": first["fault"], "runs": case_runs}
    rms = [r["tracking"]["rms_dx_m"] if r["tracking"]["rows"] else float("nan")
           for r in case_runs]
    row["rms_dx_median_m"] = median(rms)
    row["rms_dx_min_m"] = min((x for x in rms if x == x), default=float("nan"))
    row["rms_dx_max_m"] = max((x for x in rms if x == x), default=float("nan"))
    row["rms_fsum_median_N"] = median([r["tracking"]["rms_fsum_N"] for r in case_runs])
    drops = [r["rcvbuf_errors"] for r in case_runs if r["rcvbuf_errors"] is not None]
    row["rcvbuf_errors"] = sum(drops) if drops else None
    for side in ("master", "slave"):
        sides = [r[side] for r in case_runs]
        losses = [s["loss_pct"] for s in sides if s["loss_pct"] is not None]
        entries = [s["safe_entries"] for s in sides if s["safe_entries"] is not None]
        row[side] = {"loss_pct": sum(losses) / len(losses) if losses else None,
                     "invalid": sum(s["invalid"] or 0 for s in sides),
                     "safe_entries": sum(entries) if entries else None,
                     "safe_reasons": "; ".join(sorted({s["safe_reasons"] for s in sides}))}
    return row


def fmt(v, spec):
    return spec % v if isinstance(v, (int, float)) and v == v else "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "faults"))
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--duration", type=float, default=7.5)
    ap.add_argument("--cases", default="baseline,xmit10,xmit30,rcvbuf,veth")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs of each loopback case (the table gives medians)")
    args = ap.parse_args()
    args.build = os.path.abspath(args.build)
    args.out = os.path.abspath(args.out)
    args.exe = itest.executables(args.build, ("master", "slave", "analyzer"))
    if args.exe is None:
        return 2
    os.makedirs(args.out, exist_ok=True)
    names = args.cases.split(",")
    unknown = [c for c in names if c not in CASES and c != "veth"]
    if unknown:
        print("faults.py: unknown case(s) %s" % unknown)
        return 2
    if args.repeat < 1:
        print("faults.py: --repeat needs 1 or more")
        return 2
    runs = {name: [] for name in names if name != "veth"}
    rows = []
    for rep in range(args.repeat):
        for n, name in enumerate(names):
            if name == "veth":
                continue
            print("== %s (run %d of %d)" % (name, rep + 1, args.repeat), flush=True)
            runs[name].append(run_loopback(args, name, n, rep))
            print(json.dumps(runs[name][-1], indent=1, default=str))
    for name in names:
        if name == "veth":
            print("== veth", flush=True)
            rows.append(run_veth(args))
            print(json.dumps(rows[-1], indent=1, default=str))
        else:
            rows.append(summarise(runs[name]))
    base = next((r for r in rows if r["case"] == "baseline"), None)
    md = ["| fault | runs | master loss % | slave loss % | invalid | safe entries (reasons) | "
          "kernel drops | steady grasp RMS x_m-x_s [nm], median (range) | vs no fault (medians) "
          "| RMS f_m+f_s [mN] |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["case"] == "veth":
            continue
        ratio = (r["rms_dx_median_m"] / base["rms_dx_median_m"]
                 if base and base["rms_dx_median_m"] and r["rms_dx_median_m"] else float("nan"))
        safe = "%s / %s (%s; %s)" % (r["master"]["safe_entries"], r["slave"]["safe_entries"],
                                     r["master"]["safe_reasons"], r["slave"]["safe_reasons"])
        md.append("| %s | %d | %s | %s | %s / %s | %s | %s | %s (%s-%s) | %s | %s |" % (
            r["fault"], len(r["runs"]), fmt(r["master"]["loss_pct"], "%.1f"),
            fmt(r["slave"]["loss_pct"], "%.1f"), r["master"]["invalid"], r["slave"]["invalid"],
            safe, r["rcvbuf_errors"], fmt(r["rms_dx_median_m"] * 1e9, "%.2f"),
            fmt(r["rms_dx_min_m"] * 1e9, "%.2f"), fmt(r["rms_dx_max_m"] * 1e9, "%.2f"),
            fmt(ratio, "%.2fx"), fmt(r["rms_fsum_median_N"] * 1e3, "%.2f")))
    for r in rows:
        if r["case"] == "veth":
            md.append("")
            md.append("%s (exit %s%s):" % (r["fault"], r["exit_code"],
                                           ", skipped: no namespaces" if r["skipped"] else ""))
            md.extend("- " + l for l in r["quoted"])
    text = "\n".join(md) + "\n"
    with open(os.path.join(args.out, "faults.md"), "w") as f:
        f.write(text)
    with open(os.path.join(args.out, "faults.json"), "w") as f:
        json.dump(rows, f, indent=1, default=str)
    print(text)
    # A run whose nodes failed (a refused config, a crash) has no figures: say so by the status.
    failed = [(name, rep) for name, case_runs in runs.items() for rep, r in enumerate(case_runs)
              if any(code != 0 for code in r["exit_codes"].values()) or not r["tracking"]["rows"]]
    if failed:
        print("faults.py: %d run(s) without figures (case, run): %s" % (len(failed), failed))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
