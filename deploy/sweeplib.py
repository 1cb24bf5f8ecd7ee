"""What the lockstep sweep scripts (sweep-delay.py, sweep-deadband.py, sweep-modal.py) share: a
run of hapnet-sim's sweep on a variant of the paper scenario, writing the rows, the table and the
figure, and reading the analyzer summary's per-mode table (also for the integration tests). Not
a script of its own."""
import csv
import os
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = os.path.join(ROOT, "deploy", "scenarios", "paper.yaml")


def run_sim(sim, tmp, name, overlay, delays_ms, jitters_ms=(0,), losses=(0,), duration_s=None):
    """hapnet-sim --sweep on deploy/scenarios/paper.yaml with the YAML @overlay on top (written
    to tmp/name.yaml); returns the sweep CSV's rows as dicts."""
    scenario = os.path.join(tmp, name + ".yaml")
    with open(scenario, "w") as f:
        f.write("base: %s\n%s" % (PAPER, overlay))
    out = os.path.join(tmp, name + ".csv")
    cmd = [sim, "-s", scenario, "-q", "--sweep-output", out,
           "--sweep-delays-ms", ",".join(str(d) for d in delays_ms),
           "--sweep-jitters-ms", ",".join(str(j) for j in jitters_ms),
           "--sweep-losses", ",".join(str(l) for l in losses)]
    if duration_s:
        cmd += ["--duration", str(duration_s)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def write_outputs(out_dir, rows, lead_keys, table_text, figure, png_name):
    """OUT/sweep.csv (the @lead_keys first), OUT/table.md, and the figure by @figure(rows, path)
    (which returns False without matplotlib); prints the table."""
    keys = list(lead_keys) + [k for k in rows[0] if k not in lead_keys]
    with open(os.path.join(out_dir, "sweep.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(out_dir, "table.md"), "w") as f:
        f.write(table_text)
    print(table_text)
    png = os.path.join(out_dir, png_name)
    if figure(rows, png):
        print("figure: %s" % png)


def num(row, key):
    """A CSV cell as a float."""
    return float(row[key])


def pyplot(script):
    """matplotlib's pyplot with the Agg backend, or None (saying so) without Debian's
    python3-matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        return plt
    except ImportError:
        print("%s: matplotlib missing (apt install python3-matplotlib): no figure" % script)
        return None


def per_mode_tracking(summary_path):
    """The summary's per-mode tracking table (hapnet-analyzer offline --summary): per label,
    per mode, (RMS X_m - X_s [um], RMS F_m + F_s [N]). {} if the summary has none."""
    out, modes = {}, None
    with open(summary_path) as md:
        for line in md:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if modes is None and len(cells) > 1 and cells[0] == "phase" and cells[1] == "a0":
                modes = cells[1:]
            elif modes is not None and line.startswith("|") and len(cells) == len(modes) + 1:
                if cells[0].startswith("---"):
                    continue
                out[cells[0]] = {m: tuple(float(v) for v in c.split(" / "))
                                 for m, c in zip(modes, cells[1:])}
            elif modes is not None and out:
                break
    return out


def loop_end_ns(st, duration_s):
    """When the loop of a node ended, in CLOCK_MONOTONIC ns (one clock for all processes on this
    host): its statistics' last_cycle_end_monotonic_ns (the loop stops at its --duration, at
    its scenario's end or on a signal, whichever comes first). For statistics without it, the
    loop's origin, from any listed event (the cycle's monotonic_ns less its wakeup latency and
    its node time t_s), plus duration_s. None without either (a node that never saw its
    peer)."""
    if st.get("last_cycle_end_monotonic_ns"):
        return st["last_cycle_end_monotonic_ns"]
    for e in st.get("events", []):
        try:
            return (e["monotonic_ns"] - e["wake_latency_ms"] * 1e6 - e["t_s"] * 1e9 +
                    duration_s * 1e9)
        except (KeyError, TypeError):
            continue
    return None


def safe_entries_before(st, end_ns):
    """safe_entries, less the listed ones at or after end_ns: once the peer's loop has ended,
    the node goes safe peer_timeout_s later, and that entry is the end of the run, not a fault.
    All of them without end_ns; entries not listed (events_not_listed) always count."""
    n = st.get("safe_entries", 0)
    if end_ns is None:
        return n
    return n - sum(1 for e in st.get("events", [])
                   if e.get("kind") == "safe" and e.get("monotonic_ns", 0) >= end_ns)
