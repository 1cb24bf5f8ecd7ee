#!/usr/bin/python3
"""Repeats a few points of the delay/loss sweep over real DDS (the nodes' link emulator delays
and drops on each receive path) and prints them beside the lockstep simulation at the same
rate, so the two can be compared. About 15 s per point.

Usage: deploy/sweep-dds.py [--build build] [--points 0:0,5:0,20:0,5:0.1] [--out out/sweep-dds]
                           [--method none|tdpa]
A point is DELAY_MS:LOSS, one-way and per direction. Both sides run at 1 kHz, with
control.delay_compensation METHOD and the default watchdog (liveness by the gap between
arrivals); watchdog.max_delay_s is raised above the delay only beyond 0.25 s."""
import argparse
import csv
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_dds(bin_dir, tmp, delay_ms, loss, domain, method):
    cfg = os.path.join(ROOT, "deploy", "config")
    prefix = "sweep_dds_%d_" % os.getpid()
    files = {}
    for side in ("master", "slave"):
        path = os.path.join(tmp, "%s-%g-%g.yaml" % (side, delay_ms, loss))
        with open(path, "w") as f:
            f.write("base: %s\nrate_hz: 1000\ncontrol: {delay_compensation: %s}\n"
                    "watchdog: {max_delay_s: %g}\n"
                    "link_emulator: {delay_s: %g, loss_rate: %g}\n"
                    % (os.path.join(cfg, side + ".yaml"), method,
                       max(0.3, delay_ms / 1e3 + 0.05), delay_ms / 1e3, loss))
        files[side] = path
    rec = os.path.join(tmp, "rec-%g-%g.csv" % (delay_ms, loss))
    modes = os.path.join(tmp, "modes-%g-%g.csv" % (delay_ms, loss))
    common = ["--domain", str(domain), "--topic-prefix", prefix]
    an = subprocess.Popen([os.path.join(bin_dir, "hapnet-analyzer"), "live", "-c",
                           os.path.join(cfg, "analyzer.yaml"), "--recording", rec, "--output",
                           modes, "-q"] + common, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sl = subprocess.Popen([os.path.join(bin_dir, "hapnet-slave"), "-c", files["slave"], "-q"] + common,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ma = subprocess.run([os.path.join(bin_dir, "hapnet-master"), "-c", files["master"], "-q",
                         "--duration", "13"] + common, stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL, timeout=60)
    for p in (sl, an):
        p.terminate()
        p.wait(20)
    sq_x = sq_f = 0.0
    n = 0
    max_dx = 0.0
    with open(rec) as f:
        rows = csv.DictReader(line for line in f if not line.startswith("#"))
        for r in rows:
            if r["phase"] == "coupling":
                continue
            for k in range(1, 6):
                dx = float(r["m_x%d" % k]) - float(r["s_x%d" % k])
                df = float(r["m_f%d" % k]) + float(r["s_f%d" % k])
                sq_x += dx * dx
                sq_f += df * df
                max_dx = max(max_dx, abs(dx))
                n += 1
    thd, m = 0.0, 0
    with open(modes) as f:
        for r in csv.DictReader(f):
            if r["phase"] == "grasp" and r["s_thd_x"] != "nan":
                thd += float(r["s_thd_x"])
                m += 1
    return {"rms_x_um": math.sqrt(sq_x / max(1, n)) * 1e6, "rms_f_N": math.sqrt(sq_f / max(1, n)),
            "thd": thd / max(1, m), "stable": max_dx < 0.01 and ma.returncode == 0}


def run_sim(bin_dir, tmp, points, method):
    scen = os.path.join(tmp, "paper-1k.yaml")
    with open(scen, "w") as f:
        f.write("base: %s\nrate_hz: 1000\nsubsteps: 40\ncontrol: {delay_compensation: %s}\n"
                % (os.path.join(ROOT, "deploy", "scenarios", "paper.yaml"), method))
    out = {}
    for d, l in points:
        csv_path = os.path.join(tmp, "sim-%g-%g.csv" % (d, l))
        subprocess.run([os.path.join(bin_dir, "hapnet-sim"), "-s", scen, "--duration", "12",
                        "--sweep-delays-ms", str(d), "--sweep-losses", str(l), "--sweep-output",
                        csv_path], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        with open(csv_path) as f:
            r = next(csv.DictReader(line for line in f if not line.startswith("#")))
        out[(d, l)] = {"rms_x_um": float(r["rms_position_error_um"]),
                       "rms_f_N": float(r["rms_force_sum_N"]),
                       "thd": float(r["mean_thd_x_slave"]), "stable": r["stable"] == "1"}
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--points", default="0:0,5:0,20:0,5:0.1")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "sweep-dds"))
    ap.add_argument("--domain", type=int, default=180)
    ap.add_argument("--method", default="none", choices=("none", "tdpa"))
    a = ap.parse_args()
    bin_dir = os.path.join(a.build, "bin")
    points = [(float(p.split(":")[0]), float(p.split(":")[1])) for p in a.points.split(",")]
    os.makedirs(a.out, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        sim = run_sim(bin_dir, tmp, points, a.method)
        lines = ["| delay [ms] | loss | RMS x_m-x_s [um] sim / DDS | RMS f_m+f_s [N] sim / DDS "
                 "| slave THD (grasp) sim / DDS | stable sim / DDS |", "|---|---|---|---|---|---|"]
        for i, (d, l) in enumerate(points):
            dds = run_dds(bin_dir, tmp, d, l, a.domain + i, a.method)
            s = sim[(d, l)]
            lines.append("| %g | %g | %.2f / %.2f | %.3f / %.3f | %.4f / %.4f | %s / %s |" % (
                d, l, s["rms_x_um"], dds["rms_x_um"], s["rms_f_N"], dds["rms_f_N"], s["thd"],
                dds["thd"], s["stable"], dds["stable"]))
            print(lines[-1], flush=True)
    table = "\n".join(lines) + "\n"
    name = "sweep-dds-%s.md" % a.method
    with open(os.path.join(a.out, name), "w") as f:
        f.write("Lockstep simulation (1 kHz) against the nodes over DDS with the link emulator, "
                "first 12 s of paper.yaml, delay_compensation %s.\n\n" % a.method + table)
    print("\n" + table + "\nwritten to " + os.path.join(a.out, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
