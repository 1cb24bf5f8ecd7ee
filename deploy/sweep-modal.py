#!/usr/bin/python3
"""Control in the modal space (control.modal_space), compared on the paper scenario: the
per-axis law (paper.yaml), the same gains in the modal space (paper-modal-per-axis.yaml), a soft
grasp (paper-grasp-soft.yaml), stiff manipulation (paper-manipulation-stiff.yaml) and, as a
variant, stiff a1 and b1 alone. In the lockstep simulation, each is recorded at 1 kHz and
summarised by hapnet-analyzer (per mode, per label: RMS X_m - X_s and F_m + F_s, and the
master's own mode forces), with hapnet-sim's stability and Section 5.2 verdict. With --dds, the
three shipped node configs (master.yaml, *-grasp-soft.yaml, *-manipulation-stiff.yaml) run over
DDS at 10 kHz by deploy/loopback.sh, and their live recordings are summarised the same way.
Writes OUT/table.md (docs/control.md's tables), OUT/modal.csv and OUT/modal-comparison.png.

Usage: deploy/sweep-modal.py [--build build] [--out out/modal-sweep] [--dds [--reuse-dds]]
Needs Debian's python3-matplotlib for the figure (run with /usr/bin/python3). About 15 s
(2 min with --dds)."""
import argparse
import csv
import json
import math
import os
import subprocess
import sys

import sweeplib

ROOT = sweeplib.ROOT
SCENARIOS = os.path.join(ROOT, "deploy", "scenarios")
MODES = ("a0", "a1", "b1", "a2", "b2")
LABELS = ("grasp", "horizontal", "vertical")
# (name, scenario file or overlay on paper-manipulation-stiff.yaml, node config suffix for --dds)
SETTINGS = (
    ("per axis", "paper.yaml", ""),
    ("per axis, in the modal space", "paper-modal-per-axis.yaml", None),
    ("grasp soft", "paper-grasp-soft.yaml", "-grasp-soft"),
    ("manipulation stiff", "paper-manipulation-stiff.yaml", "-manipulation-stiff"),
    ("a1 and b1 stiff alone", "control:\n  modal_space:\n"
     "    a1: {kp_per_s2: 4.0e4, kv_per_s: 400.0}\n    b1: {kp_per_s2: 4.0e4, kv_per_s: 400.0}\n",
     None),
)


def run(cmd, **kw):
    """Runs @cmd quietly; its output is printed only if it fails."""
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)
    if r.returncode != 0:
        print(r.stdout[-3000:])
        raise SystemExit("%s exited with %d" % (" ".join(cmd), r.returncode))


def summarise(analyzer, recording, prefix):
    """The analyzer's summary of @recording: per label and mode (X [um], F [N]), the findings
    line, and per label and mode the master's RMS mode force [N]."""
    summary = prefix + "-summary.md"
    modes_csv = prefix + "-modes.csv"
    run([analyzer, "offline", "-i", recording, "-o", modes_csv, "--summary", "--summary-file",
         summary])
    tracking = sweeplib.per_mode_tracking(summary)
    findings, thd = "", ["nan", "nan"]
    with open(summary) as f:
        for line in f:
            if line.startswith("Section 5.2 findings"):
                findings = line.split(":", 1)[1].strip()
            if line.startswith("- slave position THD in the grasp"):
                thd = line.split("(", 1)[1].split(")", 1)[0].split(" against ")
    sums, rows = {}, {}
    with open(modes_csv) as f:
        for r in csv.DictReader(f):
            label = r["phase"]
            rows[label] = rows.get(label, 0) + 1
            acc = sums.setdefault(label, [0.0] * len(MODES))
            for j, m in enumerate(MODES):
                acc[j] += float(r["m_F_" + m]) ** 2
    master_force = {label: [math.sqrt(v / rows[label]) for v in acc]
                    for label, acc in sums.items()}
    return tracking, "%s (THD x_s %s / %s)" % (findings, thd[0], thd[1]), master_force


def lockstep(sim, analyzer, out, name, source):
    """One setting in the lockstep simulation: the recording's summary, and the sweep row at
    0 ms (stability)."""
    tag = name.replace(" ", "-").replace(",", "")
    if source.endswith(".yaml"):
        scenario = os.path.join(SCENARIOS, source)
    else:
        scenario = os.path.join(out, tag + ".yaml")
        with open(scenario, "w") as f:
            f.write("base: %s\n%s" % (os.path.join(SCENARIOS, "paper.yaml"), source))
    recording = os.path.join(out, tag + ".csv")
    run([sim, "-s", scenario, "-o", recording, "--record-rate", "1000", "-q"])
    sweep = os.path.join(out, tag + "-sweep.csv")
    run([sim, "-s", scenario, "-q", "--sweep-output", sweep, "--sweep-delays-ms", "0",
         "--sweep-losses", "0"])
    with open(sweep) as f:
        row = list(csv.DictReader(line for line in f if not line.startswith("#")))[0]
    tracking, findings, master_force = summarise(analyzer, recording, os.path.join(out, tag))
    return {"setting": name, "where": "lockstep", "stable": row["stable"] == "1",
            "findings": findings, "tracking": tracking, "master_force": master_force,
            "safe_entries": int(float(row["safe_entries"]))}


def over_dds(analyzer, out, name, suffix, reuse):
    """One setting over DDS at 10 kHz (deploy/loopback.sh, no dashboard); @reuse: summarise an
    earlier run's recording in OUT again, where there is one."""
    tag = "dds" + (suffix or "-per-axis")
    run_dir = os.path.join(out, tag)
    env = dict(os.environ, HAPNET_HTTP="off", HAPNET_DOMAIN="58",
               HAPNET_PREFIX="sweep_modal_%d_" % os.getpid())
    if suffix:
        env["HAPNET_MODAL"] = suffix[1:]
    if not (reuse and os.path.exists(os.path.join(run_dir, "recording.csv"))):
        run(["bash", os.path.join(ROOT, "deploy", "loopback.sh"), run_dir], env=env)
    tracking, findings, master_force = summarise(
        analyzer, os.path.join(run_dir, "recording.csv"), os.path.join(out, tag))
    master, slave = (json.load(open(os.path.join(run_dir, s + "-stats.json")))
                     for s in ("master", "slave"))
    # The master ends the run, and the slave then goes safe on the peer timeout: that entry is
    # the end of the run (as the integration tests count it).
    end_ns = sweeplib.loop_end_ns(master, master.get("cycles", 0) / master["rate_hz"])
    entries = (sweeplib.safe_entries_before(master, None) +
               sweeplib.safe_entries_before(slave, end_ns))
    return {"setting": name, "where": "DDS, 10 kHz", "stable": entries == 0,
            "findings": findings, "tracking": tracking, "master_force": master_force,
            "safe_entries": entries, "lost": master.get("lost", 0) + slave.get("lost", 0)}


def cell(r, label, mode):
    x, f = r["tracking"][label][mode]
    return "%.2f / %.3f" % (x, f)


def tables(results):
    t = ["| setting | run | stable (safe entries) | Section 5.2 | grasp: a0 | horizontal: a1 | "
         "vertical: b1 | a2, b2 force at the master, grasp [N] | b2 F_m + F_s, horizontal [N] |",
         "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        mf = r["master_force"]["grasp"]
        t.append("| %s | %s | %s (%d) | %s | %s | %s | %s | %.3f, %.3f | %.3f |" % (
            r["setting"], r["where"], "yes" if r["stable"] else "NO", r["safe_entries"],
            r["findings"], cell(r, "grasp", "a0"), cell(r, "horizontal", "a1"),
            cell(r, "vertical", "b1"), mf[3], mf[4], r["tracking"]["horizontal"]["b2"][1]))
    t.append("")
    t.append("Cells: RMS X_m - X_s [um] / RMS F_m + F_s [N] of the mode named, over the label's "
             "segments. The master's own force in a2 and b2 is the RMS of F_m = T f_m there.")
    t.append("")
    for r in results:
        t.append("**%s, %s**" % (r["setting"], r["where"]))
        t.append("")
        t.append("| phase | " + " | ".join(MODES) + " |")
        t.append("|---|" + "---|" * len(MODES))
        for label in LABELS:
            t.append("| %s | %s |" % (label, " | ".join(cell(r, label, m) for m in MODES)))
        t.append("")
    return "\n".join(t) + "\n"


def figure(results, path):
    plt = sweeplib.pyplot("sweep-modal.py")
    if plt is None:
        return False
    shown = [r for r in results if r["where"] == "lockstep" and "modal space" not in r["setting"]]
    dds = {r["setting"]: r for r in results if r["where"] != "lockstep"}
    fig, axes = plt.subplots(2, len(LABELS), figsize=(13, 6.5), sharey="row")
    width = 0.8 / len(shown)
    colours = ("#7f7f7f", "#2ca02c", "#1f77b4", "#9467bd")
    for col, label in enumerate(LABELS):
        for row, (k, unit) in enumerate(((0, "RMS X_m - X_s [um]"), (1, "RMS F_m + F_s [N]"))):
            ax = axes[row][col]
            for i, r in enumerate(shown):
                xs = [j + (i - (len(shown) - 1) / 2) * width for j in range(len(MODES))]
                ax.bar(xs, [r["tracking"][label][m][k] for m in MODES], width,
                       color=colours[i % len(colours)], label=r["setting"] + " (lockstep)")
                if r["setting"] in dds:
                    ax.plot(xs, [dds[r["setting"]]["tracking"][label][m][k] for m in MODES],
                            "kv", markersize=4,
                            label="over DDS, 10 kHz" if i == 0 else None)
            ax.set_yscale("log")
            ax.set_ylim((0.01, 10.0) if k == 0 else (0.005, 5.0))
            ax.set_xticks(range(len(MODES)))
            ax.set_xticklabels(MODES)
            ax.grid(True, axis="y", alpha=0.3)
            if row == 0:
                ax.set_title(label)
            if col == 0:
                ax.set_ylabel(unit)
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(shown) + 1, fontsize=8)
    fig.suptitle("Per-mode tracking on the paper scenario: the law per axis and in the modal "
                 "space (control.modal_space)")
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    fig.savefig(path, dpi=110)
    return True


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", default=os.path.join(ROOT, "build"))
    p.add_argument("--out", default=os.path.join(ROOT, "out", "modal-sweep"))
    p.add_argument("--dds", action="store_true", help="also run the node configs over DDS")
    p.add_argument("--reuse-dds", action="store_true",
                   help="with --dds: summarise the DDS recordings already in OUT again")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    sim = os.path.join(a.build, "bin", "hapnet-sim")
    analyzer = os.path.join(a.build, "bin", "hapnet-analyzer")
    results = [lockstep(sim, analyzer, a.out, name, source) for name, source, _ in SETTINGS]
    if a.dds:
        results += [over_dds(analyzer, a.out, name, suffix, a.reuse_dds)
                    for name, _, suffix in SETTINGS if suffix is not None]
    with open(os.path.join(a.out, "modal.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["setting", "run", "stable", "safe_entries", "findings", "label", "mode",
                    "rms_x_um", "rms_f_N", "master_rms_f_N"])
        for r in results:
            for label in LABELS:
                for j, m in enumerate(MODES):
                    x, fsum = r["tracking"][label][m]
                    w.writerow([r["setting"], r["where"], int(r["stable"]), r["safe_entries"],
                                r["findings"], label, m, x, fsum, r["master_force"][label][j]])
    text = tables(results)
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write(text)
    print(text)
    png = os.path.join(a.out, "modal-comparison.png")
    if figure(results, png):
        print("figure: %s" % png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
