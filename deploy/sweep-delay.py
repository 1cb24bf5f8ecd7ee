#!/usr/bin/python3
"""The delay sweep of the time-delay compensation methods, in the lockstep simulation: the
paper scenario (deploy/scenarios/paper.yaml) at one-way delays 0..200 ms, each with 0 and 10 ms
uniform jitter and 0 and 20% loss, for every control.delay_compensation method. Writes
OUT/sweep.csv (every point), OUT/table.md (the README's table) and OUT/delay-sweep.png.

Usage: deploy/sweep-delay.py [--build build] [--out out/delay-sweep] [--quick]
  --quick: 13 s of the scenario instead of all 23 s (the Section 5.2 findings need all of it).
Needs Debian's python3-matplotlib for the figure (run with /usr/bin/python3). About 1 min."""
import argparse
import os
import sys
import tempfile

import sweeplib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
METHODS = ("none", "tdpa", "mmt")
DELAYS_MS = (0, 5, 10, 20, 50, 100, 200)
JITTERS_MS = (0, 10)
LOSSES = (0, 0.2)


def sweep(sim, method, tmp, quick):
    rows = sweeplib.run_sim(sim, tmp, "paper-%s" % method,
                            "control: {delay_compensation: %s}\n" % method, DELAYS_MS,
                            JITTERS_MS, LOSSES, 13 if quick else None)
    for r in rows:
        r["method"] = method
    return rows


num = sweeplib.num


def table(rows):
    """One line per delay and method: the clean link, and the worst of jitter and loss."""
    lines = ["| one-way delay T [ms] | method | stable (all 4 link cases) | RMS x_m-x_s [um] | "
             "RMS x_m(t-T)-x_s(t) [um] | RMS f_m+f_s [N] | RMS f_m(t)+f_s(t-T) [N] | "
             "slave THD x in grasp | Section 5.2 findings (all 4) | energy dissipated [J] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for d in DELAYS_MS:
        for m in METHODS:
            pts = [r for r in rows if r["method"] == m and num(r, "delay_ms") == d]
            clean = next(r for r in pts if num(r, "jitter_ms") == 0 and num(r, "loss_rate") == 0)
            stable = sum(int(r["stable"]) for r in pts)
            findings = sum(int(r["findings_hold"]) for r in pts)
            worst_x = max(num(r, "rms_position_error_um") for r in pts)
            worst_f = max(num(r, "rms_force_sum_N") for r in pts)
            worst_dx = max(num(r, "rms_delayed_tracking_um") for r in pts)
            worst_df = max(num(r, "rms_delayed_force_N") for r in pts)
            fmt_x = "%.1f (worst %.1f)" % (num(clean, "rms_position_error_um"), worst_x)
            fmt_f = "%.2f (worst %.2f)" % (num(clean, "rms_force_sum_N"), worst_f)
            fmt_dx = "%.1f (worst %.1f)" % (num(clean, "rms_delayed_tracking_um"), worst_dx)
            fmt_df = "%.2f (worst %.2f)" % (num(clean, "rms_delayed_force_N"), worst_df)
            if stable < len(pts):
                unstable = "unstable" if not int(clean["stable"]) else None
                fmt_x = unstable or fmt_x + " *"
                fmt_f = unstable or fmt_f + " *"
                fmt_dx = unstable or fmt_dx + " *"
                fmt_df = unstable or fmt_df + " *"
            thd = clean["mean_thd_x_slave"]
            lines.append("| %d | %s | %d/4 | %s | %s | %s | %s | %s | %d/4 | %.3g |" % (
                d, m, stable, fmt_x, fmt_dx, fmt_f, fmt_df,
                "%.3f" % float(thd) if int(clean["stable"]) and thd != "nan" else "-",
                findings, num(clean, "tdpa_dissipated_J") + num(clean, "mmt_dissipated_J")))
    return "\n".join(lines) + "\n"


def figure(rows, path):
    plt = sweeplib.pyplot("sweep-delay")
    if plt is None:
        return False
    fig, grid = plt.subplots(2, 2, figsize=(11, 7.6))
    styles = {"none": ("tab:red", "o"), "tdpa": ("tab:blue", "s"), "mmt": ("tab:green", "^"),
              "tdpa-pdc": ("tab:purple", "D")}
    panels = ((grid[0][0], "rms_position_error_um", "RMS x_m - x_s [um]"),
              (grid[0][1], "rms_force_sum_N", "RMS f_m + f_s [N]"),
              (grid[1][0], "rms_delayed_tracking_um", "RMS x_m(t - T) - x_s(t) [um]"),
              (grid[1][1], "rms_delayed_force_N", "RMS f_m(t) + f_s(t - T) [N]"))
    for m in METHODS:
        for jit, loss, ls in ((0, 0, "-"), (10, 0.2, "--")):
            pts = sorted((r for r in rows if r["method"] == m and num(r, "jitter_ms") == jit
                          and num(r, "loss_rate") == loss), key=lambda r: num(r, "delay_ms"))
            x = [max(num(r, "delay_ms"), 0.5) for r in pts]
            color, marker = styles.get(m, ("k", "x"))
            label = "%s%s" % (m, "" if jit == 0 else ", 10 ms jitter, 20% loss")
            for ax, key, _ in panels:
                y = [num(r, key) for r in pts]
                ax.plot(x, y, ls, color=color, marker=marker, label=label, alpha=0.9)
                bad = [(xi, yi) for xi, yi, r in zip(x, y, pts) if not int(r["stable"])]
                if bad:
                    ax.scatter(*zip(*bad), s=120, facecolors="none", edgecolors="k", zorder=5)
    for ax, _, ylabel in panels:
        ax.set_ylabel(ylabel)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("one-way delay T [ms] (0 drawn at 0.5)")
        ax.grid(True, which="both", alpha=0.3)
    grid[1][0].axhline(50, color="k", lw=0.8, ls=":")
    grid[1][1].axhline(0.3, color="k", lw=0.8, ls=":")
    grid[0][0].legend(fontsize=7)
    fig.suptitle("paper scenario, lockstep simulation at 10 kHz; circled: unstable "
                 "(|x_m - x_s| > 10 mm or non-finite)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "delay-sweep"))
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    sim = os.path.join(a.build, "bin", "hapnet-sim")
    if not os.access(sim, os.X_OK):
        print("sweep-delay: %s not built (deploy/build.sh)" % sim)
        return 2
    os.makedirs(a.out, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for m in METHODS:
            print("== %s: %d points" % (m, len(DELAYS_MS) * len(JITTERS_MS) * len(LOSSES)),
                  flush=True)
            rows += sweep(sim, m, tmp, a.quick)
    sweeplib.write_outputs(a.out, rows, ["method"], table(rows), figure, "delay-sweep.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
