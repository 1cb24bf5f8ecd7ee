#!/usr/bin/python3
"""CPU time per process and per thread over a window, from /proc/PID/task/TID/stat (user plus
system time, as top and ps count it). Used by deploy/measure-timing.sh beside its runs.

Usage: cpu-threads.py --out FILE.json [--wait S] [--window S] LABEL=PID|LABEL=@NAME ...
  LABEL=PID    a process id;  LABEL=@NAME  the newest process whose name (comm) is NAME, looked
               up once --wait has passed (for processes a script starts under timeout).
Writes {label: {"pid", "cpu_pct" (of one CPU), "threads": [{"tid", "name", "cpu_pct"}...]}}
and prints one line per process with its busiest threads.
"""

import argparse
import json
import os
import sys
import time

HZ = os.sysconf("SC_CLK_TCK")


def pid_of(name):
    best = None
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open("/proc/%s/comm" % d) as f:
                if f.read().strip() == name:
                    best = max(best or 0, int(d))
        except OSError:
            continue
    return best


def threads(pid):
    """{tid: (name, utime + stime in ticks)} of a process; {} when it is gone."""
    out = {}
    try:
        tids = os.listdir("/proc/%d/task" % pid)
    except OSError:
        return out
    for tid in tids:
        try:
            with open("/proc/%d/task/%s/stat" % (pid, tid)) as f:
                s = f.read()
        except OSError:
            continue
        name = s[s.index("(") + 1:s.rindex(")")]
        fields = s[s.rindex(")") + 2:].split()
        out[int(tid)] = (name, int(fields[11]) + int(fields[12]))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--wait", type=float, default=0.0, help="seconds before the window")
    ap.add_argument("--window", type=float, default=4.0, help="seconds measured")
    ap.add_argument("procs", nargs="+")
    a = ap.parse_args()
    time.sleep(a.wait)
    pids = {}
    for p in a.procs:
        label, _, what = p.partition("=")
        pid = pid_of(what[1:]) if what.startswith("@") else int(what)
        if pid:
            pids[label] = pid
    t0 = time.monotonic()
    before = {label: threads(pid) for label, pid in pids.items()}
    time.sleep(a.window)
    after = {label: threads(pid) for label, pid in pids.items()}
    elapsed = time.monotonic() - t0
    result = {}
    for label, pid in pids.items():
        rows = []
        for tid, (name, ticks) in after[label].items():
            if tid in before[label]:
                rows.append({"tid": tid, "name": name,
                             "cpu_pct": 100.0 * (ticks - before[label][tid][1]) / HZ / elapsed})
        rows.sort(key=lambda r: -r["cpu_pct"])
        total = sum(r["cpu_pct"] for r in rows)
        result[label] = {"pid": pid, "cpu_pct": total, "window_s": elapsed, "threads": rows}
        print("  cpu %-18s %5.1f%% of a CPU: %s" % (label, total, ", ".join(
            "%s %.1f%%" % (r["name"], r["cpu_pct"]) for r in rows[:4] if r["cpu_pct"] >= 0.05)))
    with open(a.out, "w") as f:
        json.dump(result, f, indent=1)
    return 0 if pids else 1


if __name__ == "__main__":
    sys.exit(main())
