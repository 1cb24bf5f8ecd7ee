#!/usr/bin/python3
"""The deadband sweep (link.deadband), in the lockstep simulation: the paper scenario
(deploy/scenarios/paper.yaml) at Weber fractions k = 0, 2.5, 5, 10, 15 and 20% (velocity and
force; the position is judged on its floor), in the axes' and the modal space, with hold and
predict, at 0 ms and at 50 ms one-way delay (model mediation on at 50 ms), beside no deadband
and beside keep-alives alone. Writes OUT/sweep.csv, OUT/table.md (docs/deadband.md's table)
and OUT/deadband-sweep.png.

Usage: deploy/sweep-deadband.py [--build build] [--out out/deadband-sweep] [--jobs 2]
Needs Debian's python3-matplotlib for the figure (run with /usr/bin/python3). About 2 min."""
import argparse
import concurrent.futures
import os
import sys
import tempfile

import sweeplib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FRACTIONS = (0.0, 0.025, 0.05, 0.10, 0.15, 0.20)
SPACES = ("axes", "modes")
RECONSTRUCTIONS = ("hold", "predict")
DELAYS = ((0, "none"), (50, "mmt"))  # one-way delay [ms], control.delay_compensation


def point(sim, tmp, delay_ms, method, scheme, k):
    """One run; scheme is 'off', 'keepalive' or (space, reconstruction)."""
    name = "%d-%s-%s" % (delay_ms, scheme if isinstance(scheme, str) else "-".join(scheme), k)
    if scheme == "off":
        deadband = "{enabled: false}"
    elif scheme == "keepalive":  # keep-alives only: no change ever triggers a send
        deadband = ("{enabled: true, reconstruction: hold, fraction: {velocity: 0, force: 0}, "
                    "floor: {position_m: 0.01, velocity_m_per_s: 1, force_N: 100}}")
    else:
        deadband = ("{enabled: true, space: %s, reconstruction: %s, "
                    "fraction: {velocity: %g, force: %g}}" % (scheme[0], scheme[1], k, k))
    row = sweeplib.run_sim(sim, tmp, name,
                           "control: {delay_compensation: %s}\nlink: {deadband: %s}\n"
                           % (method, deadband), (delay_ms,))[0]
    row["method"] = method
    row["scheme"] = scheme if isinstance(scheme, str) else "%s %s" % scheme
    row["k"] = k
    return row


num = sweeplib.num


def table(rows):
    lines = ["| T [ms] | scheme | k | sent m->s [1/s] | sent s->m [1/s] | fewer than off | "
             "RMS x_m-x_s [um] | RMS f_m+f_s [N] | RMS x_m(t-T)-x_s(t) [um] | "
             "RMS f_m(t)+f_s(t-T) [N] | Section 5.2 | safe entries |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for d, _ in DELAYS:
        pts = [r for r in rows if int(num(r, "delay_ms")) == d]
        off = next(r for r in pts if r["scheme"] == "off")
        base = num(off, "sent_per_s_m2s")
        for r in pts:
            fewer = 1.0 - max(num(r, "sent_per_s_m2s"), num(r, "sent_per_s_s2m")) / base
            k = "-" if r["scheme"] in ("off", "keepalive") else "%g%%" % (100 * float(r["k"]))
            lines.append("| %d | %s | %s | %.0f | %.0f | %.1f%% | %.2f | %.3f | %.2f | %.3f | %s | %s |"
                         % (d, r["scheme"], k, num(r, "sent_per_s_m2s"), num(r, "sent_per_s_s2m"),
                            100 * fewer, num(r, "rms_position_error_um"),
                            num(r, "rms_force_sum_N"), num(r, "rms_delayed_tracking_um"),
                            num(r, "rms_delayed_force_N"),
                            "hold" if int(r["findings_hold"]) else "FAIL",
                            r["safe_entries"]))
    return "\n".join(lines) + "\n"


def figure(rows, path):
    plt = sweeplib.pyplot("sweep-deadband")
    if plt is None:
        return False
    fig, grid = plt.subplots(2, 3, figsize=(14, 7.6))
    styles = {"axes hold": ("tab:orange", "o", "--"), "axes predict": ("tab:orange", "o", "-"),
              "modes hold": ("tab:blue", "s", "--"), "modes predict": ("tab:blue", "s", "-")}
    for row_ax, (d, method) in zip(grid, DELAYS):
        pts = [r for r in rows if int(num(r, "delay_ms")) == d]
        off = next(r for r in pts if r["scheme"] == "off")
        keep = next(r for r in pts if r["scheme"] == "keepalive")
        panels = ((row_ax[0], lambda r: max(num(r, "sent_per_s_m2s"), num(r, "sent_per_s_s2m")),
                   "samples sent a second (worse direction)"),
                  (row_ax[1], lambda r: num(r, "rms_delayed_tracking_um"),
                   "RMS x_m(t-T) - x_s(t) [um]"),
                  (row_ax[2], lambda r: num(r, "rms_delayed_force_N"),
                   "RMS f_m(t) + f_s(t-T) [N]"))
        for scheme, (color, marker, ls) in styles.items():
            s = sorted((r for r in pts if r["scheme"] == scheme), key=lambda r: float(r["k"]))
            ks = [100 * float(r["k"]) for r in s]
            for ax, value, _ in panels:
                ax.plot(ks, [value(r) for r in s], ls, color=color, marker=marker, label=scheme)
        for ax, value, ylabel in panels:
            ax.axhline(value(off), color="k", lw=1.0, label="no deadband")
            ax.axhline(value(keep), color="tab:red", lw=1.0, ls=":", label="keep-alives only")
            ax.set_xlabel("Weber fraction k [%%] (T = %d ms, %s)" % (d, method))
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
        row_ax[0].set_yscale("log")
    grid[0][0].legend(fontsize=7)
    fig.suptitle("deadband coding, paper scenario, lockstep simulation at 10 kHz "
                 "(keep-alives at 200 Hz)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "deadband-sweep"))
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    sim = os.path.join(a.build, "bin", "hapnet-sim")
    if not os.access(sim, os.X_OK):
        print("sweep-deadband: %s not built (deploy/build.sh)" % sim)
        return 2
    os.makedirs(a.out, exist_ok=True)
    jobs = []
    for d, method in DELAYS:
        jobs += [(d, method, "off", 0.0), (d, method, "keepalive", 0.0)]
        jobs += [(d, method, (s, r), k) for s in SPACES for r in RECONSTRUCTIONS for k in FRACTIONS]
    print("sweep-deadband: %d runs" % len(jobs), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
            rows = list(pool.map(lambda j: point(sim, tmp, *j), jobs))
    sweeplib.write_outputs(a.out, rows, ["method", "scheme", "k"], table(rows), figure,
                           "deadband-sweep.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
