#!/usr/bin/python3
"""Plots a delay/loss sweep from `hapnet-sim --sweep-*`: transparency against delay, one curve
per loss rate. Usage: plot_sweep.py --input SWEEP.csv --output SWEEP.png"""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--input", required=True)
    ap.add_argument("--output", required=True)
    args = ap.parse_args()
    try:
        with open(args.input) as f:
            rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    except OSError as e:
        print("plot_sweep.py: error: %s: %s" % (args.input, e.strerror), file=sys.stderr)
        return 2
    need = ["delay_ms", "loss_rate", "rms_position_error_um", "rms_force_sum_N",
            "mean_thd_x_slave", "stable"]
    for c in need:
        if not rows or c not in rows[0]:
            print("plot_sweep.py: error: %s: missing column '%s'" % (args.input, c), file=sys.stderr)
            return 2
    losses = sorted({float(r["loss_rate"]) for r in rows})
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), dpi=150)
    panels = [("rms_position_error_um", "RMS of x_m - x_s [um]", True),
              ("rms_force_sum_N", "RMS of f_m + f_s [N]", True),
              ("mean_thd_x_slave", "mean slave position THD (grasp) [-]", False)]
    for ax, (col, label, log) in zip(axes, panels):
        for loss in losses:
            pts = [r for r in rows if float(r["loss_rate"]) == loss]
            xs = [float(r["delay_ms"]) for r in pts]
            ys = [float(r[col]) if r[col] != "nan" else float("nan") for r in pts]
            ax.plot(xs, ys, marker="o", label="loss %.0f%%" % (100 * loss))
            for r, x, y in zip(pts, xs, ys):
                if r["stable"] == "0":
                    ax.plot([x], [y], marker="x", color="red", markersize=12, mew=2)
        ax.set_xlabel("one-way delay [ms]")
        ax.set_ylabel(label)
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(title="red x: unstable")
    fig.suptitle("Transparency against link delay and loss (lockstep simulation)")
    fig.tight_layout()
    fig.savefig(args.output)
    print(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
