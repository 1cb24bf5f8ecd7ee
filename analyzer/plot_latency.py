#!/usr/bin/python3
"""Plots latency recordings (nodes' --latency-record CSVs): the round-trip histogram and the
round trip over time, one colour per side. Usage:
plot_latency.py --input master.csv [--input slave.csv] --output latency.png"""
import argparse
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read(path):
    side = path
    with open(path) as f:
        lines = f.read().splitlines()
    rows = []
    for line in lines:
        if line.startswith("# side:"):
            side = line.split(":", 1)[1].strip()
        if not line or line[0] in "#p":
            continue
        rows.append([int(x) for x in line.split(",")])
    if not rows:
        return side, np.zeros(0), np.zeros(0)
    a = np.array(rows, dtype=np.int64)
    ok = a[:, 6] > 0
    return side, (a[ok, 5] - a[0, 5]) * 1e-9, a[ok, 6] * 1e-3


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--input", action="append", required=True)
    ap.add_argument("--output", required=True)
    args = ap.parse_args()
    fig, (h, t) = plt.subplots(1, 2, figsize=(14, 4.5), dpi=150)
    for path in args.input:
        try:
            side, time_s, rtt_us = read(path)
        except (OSError, ValueError) as e:
            print("plot_latency.py: error: %s: %s" % (path, e), file=sys.stderr)
            return 2
        if rtt_us.size == 0:
            continue
        hi = np.percentile(rtt_us, 99.9)
        h.hist(np.clip(rtt_us, 0, hi), bins=100, alpha=0.6,
               label="%s (p50 %.0f us, p99 %.0f us)" % (side, np.median(rtt_us),
                                                        np.percentile(rtt_us, 99)))
        t.plot(time_s, rtt_us, ".", markersize=1, label=side)
    h.set_xlabel("round trip [us] (clipped at p99.9)")
    h.set_ylabel("samples")
    h.set_yscale("log")
    h.legend()
    h.grid(alpha=0.3)
    t.set_xlabel("time [s]")
    t.set_ylabel("round trip [us]")
    t.set_yscale("log")
    t.legend(markerscale=8)
    t.grid(alpha=0.3)
    fig.suptitle("Round trip between master and slave (echo timestamps, no clock sync needed)")
    fig.tight_layout()
    fig.savefig(args.output)
    print(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
