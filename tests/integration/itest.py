"""Shared pieces of the multi-process integration tests (pytest, see conftest.py) and of
deploy/faults.py and deploy/soak-report.py: soft checks, child processes with logs, polling, the
CSV/JSON outputs of the nodes and the analyzer, and the master/slave pair runs. Stdlib only."""

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy"))
import sweeplib  # noqa: E402


class Checks:
    """Soft checks: each call prints one ok/FAIL line and remembers a failure, so that all checks
    of a test are evaluated and printed; the test then fails listing the failed ones
    (tests/integration/conftest.py installs a fresh Checks per test)."""

    def __init__(self):
        self.failed = []

    def __call__(self, ok, what):
        print(("  ok    " if ok else "  FAIL  ") + what, flush=True)
        if not ok:
            self.failed.append(what)
        return ok

    def summary(self):
        """The closing lines: the failed checks, or that all passed."""
        if not self.failed:
            return "== all checks passed"
        return "\n".join(["== %d check(s) failed:" % len(self.failed)] +
                         ["   - " + f for f in self.failed])


_checks = Checks()


def use_checks(checks):
    """Makes @p checks the one that check() (and so the helpers below) reports to; returns the
    one it replaces."""
    global _checks
    previous, _checks = _checks, checks
    return previous


def check(ok, what):
    """One soft check, on the current Checks (use_checks); returns ok."""
    return _checks(ok, what)


def exit_code():
    """For a script run without pytest (tests/socketcan/test_socketcan_qemu.py): prints the
    summary of the current Checks; 1 when one of them failed, else 0."""
    print(_checks.summary())
    return 1 if _checks.failed else 0


def run_with_pytest(path):
    """The test module at @p path run by pytest as CTest runs it, with this script's arguments
    (--build, --source, --keep, ...): `python3 tests/integration/test_x.py ARGS` keeps working.
    Returns pytest's exit status (77: every test skipped)."""
    import pytest
    return pytest.main([path, "-q", "-s", "-rfEs", "-p", "no:cacheprovider"] + sys.argv[1:])


def executables(build_dir, names, prefix="hapnet-"):
    """{name: path} of <build_dir>/bin/<prefix><name>; None, after a set-up error line, when
    one of them is not built."""
    bindir = os.path.join(os.path.abspath(build_dir), "bin")
    exe = {}
    for n in names:
        exe[n] = os.path.join(bindir, prefix + n)
        if not os.access(exe[n], os.X_OK):
            print("setup error: %s not built (%s)" % (n, exe[n]))
            return None
    return exe


def read_text(path):
    try:
        with open(path, errors="replace") as f:
            return f.read()
    except OSError:
        return ""


def tail(path, n=25):
    """The last n lines of a text file, or why it cannot be read."""
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-n:])
    except OSError as e:
        return "(%s)" % e


def load_json(path, what=None):
    """The parsed JSON file; {} when it cannot be read or parsed, then with a failed check
    naming @p what (none when what is None)."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        if what is not None:
            check(False, "%s readable: %s" % (what, e))
        return {}


def coupled_count(path, side):
    """How often the node log at path says "<side>: t=... s: coupled"."""
    pat = re.compile(r"%s: t=[0-9.]+ s: coupled\s*$" % side)
    return sum(1 for line in read_text(path).splitlines() if pat.search(line))


def read_recording(path):
    """Returns (metadata dict, header list, rows as lists of strings) of a hapnet CSV."""
    meta = {}
    with open(path, newline="") as f:
        lines = f.read().splitlines()
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        key, _, value = lines[i][1:].partition(":")
        meta[key.strip()] = value.strip()
        i += 1
    reader = csv.reader(lines[i:])
    header = next(reader)
    return meta, header, [r for r in reader if r]


def read_pair_recording(path, axes):
    """Reads a live recording and checks it has t, phase and m/s_x1..N, m/s_f1..N.
    Returns (metadata, column index by name, rows); no rows if it is unreadable or incomplete."""
    try:
        meta, header, rows = read_recording(path)
    except (OSError, StopIteration) as e:
        check(False, "recording readable: %s" % e)
        meta, header, rows = {}, [], []
    col = {c: i for i, c in enumerate(header)}
    need = ["t", "phase"] + ["%s_%s%d" % (s, q, k) for s in "ms" for q in "xf"
                             for k in range(1, axes + 1)]
    missing = [c for c in need if c not in col]
    check(not missing, "recording has columns t, phase, m/s_x1..%d, m/s_f1..%d (missing %s)"
          % (axes, axes, missing))
    return meta, col, rows if not missing else []


_ANALYZER_END = re.compile(
    r"live run [0-9.e+-]+ s: (?P<rows>\d+) paired rows; master samples (?P<m>\d+) \(lost "
    r"(?P<m_lost>\d+)\), slave samples (?P<s>\d+) \(lost (?P<s_lost>\d+)\), telemetry batches "
    r"(?P<m_batches>\d+) / (?P<s_batches>\d+), dropped by the nodes (?P<m_dropped>\d+) / "
    r"(?P<s_dropped>\d+), invalid (?P<invalid>\d+), unpaired (?P<unpaired>\d+)")


def analyzer_counts(log_path):
    """The counters of the live analyzer's closing line (rows, m, m_lost, s, s_lost, m_batches,
    s_batches, m_dropped, s_dropped, invalid, unpaired) as ints, or None without one."""
    m = None
    for m in _ANALYZER_END.finditer(read_text(log_path)):
        pass
    return {k: int(v) for k, v in m.groupdict().items()} if m else None


def check_lossless(rows, col, analyzer_log, stats, what=""):
    """The telemetry path lost nothing: the analyzer's closing line says lost 0, dropped 0,
    invalid 0 and unpaired 0 for both sides; each node's statistics (stats: {side: JSON}) say
    its telemetry queue dropped 0 and wrote every record offered; the recording has one row per
    master cycle (rows == the master's records offered) and its m_seq column steps by 1.
    Returns the analyzer's counters."""
    tag = (" (%s)" % what) if what else ""
    c = analyzer_counts(analyzer_log)
    if not check(c is not None, "analyzer's closing line with its telemetry counters" + tag):
        return None
    print("  analyzer%s: rows %d, master %d (lost %d, dropped %d, %d batches), slave %d (lost %d,"
          " dropped %d, %d batches), invalid %d, unpaired %d"
          % (tag, c["rows"], c["m"], c["m_lost"], c["m_dropped"], c["m_batches"], c["s"],
             c["s_lost"], c["s_dropped"], c["s_batches"], c["invalid"], c["unpaired"]))
    for k in ("m_lost", "s_lost", "m_dropped", "s_dropped", "invalid", "unpaired"):
        check(c[k] == 0, "analyzer%s: %s %d == 0" % (tag, k, c[k]))
    for side, st in stats.items():
        t = (st or {}).get("telemetry") or {}
        print("  %s telemetry%s: %s" % (side, tag, t))
        check(t.get("enabled") is True, "%s%s: telemetry published" % (side, tag))
        check(t.get("dropped") == 0, "%s%s: telemetry dropped %s == 0" % (side, tag,
                                                                        t.get("dropped")))
        check(t.get("errors") == 0, "%s%s: telemetry write errors %s == 0"
              % (side, tag, t.get("errors")))
        check(t.get("written") == t.get("offered"), "%s%s: telemetry written %s == offered %s"
              % (side, tag, t.get("written"), t.get("offered")))
    offered = ((stats.get("master") or {}).get("telemetry") or {}).get("offered")
    check(len(rows) == offered, "recording%s: one row per master cycle (%d rows, %s cycles)"
          % (tag, len(rows), offered))
    if rows and "m_seq" in col:
        seq = [int(float(r[col["m_seq"]])) for r in rows]
        steps = sum(1 for a, b in zip(seq, seq[1:]) if b != a + 1)
        check(steps == 0, "recording%s: m_seq steps by 1 from %d to %d (%d other steps)"
              % (tag, seq[0], seq[-1], steps))
    return c


# Steady-grasp bounds of the paper scenario by loop rate [Hz]: (max |m_x - s_x| [m], max
# |m_f + s_f| [N]), more than 2 s into a grasp. 10 kHz: the stated bounds of docs/control.md
# (tests/test_bilateral.cpp). 1 kHz: 3.5-4x the worst of 18 loopback runs (0.12 um, 0.007 N).
GRASP_BOUNDS = {10000: (20e-6, 0.1), 1000: (0.5e-6, 0.025)}


def segments(phases, times, name):
    """Start time of the contiguous segment each row belongs to (None for other phases)."""
    starts, start, prev = [], None, None
    for p, t in zip(phases, times):
        if p == name:
            if prev != name:
                start = t
            starts.append(start)
        else:
            starts.append(None)
        prev = p
    return starts


def wait_for(pred, timeout_s, procs=()):
    """Polls pred() every 20 ms; False on timeout or once one of procs has exited."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        if any(p.poll() is not None for p in procs):
            return pred()
        time.sleep(0.02)
    return pred()


class Processes:
    """Child processes, each logging to <work>/<name>.log; all killed by close(). With a
    deadline (a time.monotonic() value), waits are cut to what is left of it, at least 1 s."""

    def __init__(self, work, env=None, deadline=None):
        self.work = os.fspath(work)
        self.env = env
        self.deadline = deadline
        self.procs = {}
        self._logs = []

    def __getitem__(self, name):
        return self.procs[name]

    def log(self, name):
        return os.path.join(self.work, name + ".log")

    def remaining(self, timeout_s=float("inf")):
        """timeout_s, cut to what is left of the deadline (at least 1 s)."""
        if self.deadline is None:
            return timeout_s
        return min(timeout_s, max(1.0, self.deadline - time.monotonic()))

    def start(self, name, cmd):
        log = open(self.log(name), "wb")
        self._logs.append(log)
        p = subprocess.Popen(cmd, cwd=self.work, env=self.env, stdout=log,
                             stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self.procs[name] = p
        return p

    def stop(self, name, timeout_s=15.0):
        """SIGTERM, then the exit code; SIGKILL (and a failed check) after timeout_s."""
        return self.stop_many([name], timeout_s)[name]

    def stop_many(self, names, timeout_s=15.0):
        """SIGTERM to all of names at once, then their exit codes by name; SIGKILL (and a
        failed check) for each one still running timeout_s after."""
        for name in names:
            if self.procs[name].poll() is None:
                self.procs[name].send_signal(signal.SIGTERM)
        rc = {}
        for name in names:
            p = self.procs[name]
            try:
                rc[name] = p.wait(timeout=self.remaining(timeout_s))
            except subprocess.TimeoutExpired:
                check(False, "%s stops within %g s of SIGTERM" % (name, timeout_s))
                p.kill()
                rc[name] = p.wait()
        return rc

    def close(self, term_s=0.0):
        """Kills the processes still running (given term_s, after a SIGTERM and up to term_s
        seconds each to exit by itself) and closes the logs."""
        for p in self.procs.values():
            if term_s and p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=term_s)
                except subprocess.TimeoutExpired:
                    pass
            if p.poll() is None:
                p.kill()
                p.wait()
        for log in self._logs:
            log.close()
        self._logs = []


# --- a master/slave pair stopped by the master's --duration -----------------------------------

def run_pair(procs, exe, configs, tag, node_args, duration_s, stats, also_stop=()):
    """Starts the slave, then (0.5 s later, once it is discovering) the master, with
    configs[side] and node_args; the master runs duration_s (--duration), the slave until the
    master has exited and then gets SIGTERM, together with the processes named in also_stop. So
    the master never sees its peer go away. Statistics go to stats(side) and the output to the
    log <side>-<tag>. Returns {name: exit code}."""
    for side in ("slave", "master"):
        cmd = [exe[side], "-c", configs[side]] + list(node_args) + ["--stats-file", stats(side)]
        if side == "master":
            time.sleep(0.5)
            cmd += ["--duration", str(duration_s)]
        procs.start("%s-%s" % (side, tag), cmd)
    master = procs["master-" + tag]
    rc = {}
    try:
        rc["master-" + tag] = master.wait(timeout=procs.remaining(duration_s + 30.0))
    except subprocess.TimeoutExpired:
        check(False, "master (%s) exits by itself after --duration %g" % (tag, duration_s))
        master.kill()
        rc["master-" + tag] = master.wait()
    rc.update(procs.stop_many(["slave-" + tag] + list(also_stop)))
    return rc


def run_paper_pair(procs, exe, cfg_dir, master_yaml, slave_yaml, common, f, master_s=60.0):
    """The live analyzer recording to f("rec.csv"), the slave, then (0.5 s later) the master with
    cfg_dir/master_yaml and cfg_dir/slave_yaml and the options common, through the scenario
    once (the master stops at its end, within master_s); then the slave and the analyzer get
    SIGTERM. Statistics go to f("<side>-stats.json"). Returns {name: exit code}."""
    rc = {}
    procs.start("analyzer", [exe["analyzer"], "live", "-c",
                             os.path.join(cfg_dir, "analyzer.yaml")] + common +
                ["--recording", f("rec.csv"), "-q"])
    procs.start("slave", [exe["slave"], "-c", os.path.join(cfg_dir, slave_yaml)] + common +
                ["--stats-file", f("slave-stats.json"), "-q"])
    time.sleep(0.5)
    master = procs.start("master", [exe["master"], "-c", os.path.join(cfg_dir, master_yaml)] +
                         common + ["--stats-file", f("master-stats.json"), "-q"])
    try:
        rc["master"] = master.wait(timeout=procs.remaining(master_s))
    except subprocess.TimeoutExpired:
        check(False, "master exits at the scenario's end")
        master.kill()
        rc["master"] = master.wait()
    time.sleep(0.5)
    rc.update(procs.stop_many(("slave", "analyzer")))
    return rc


def loss_percent(st):
    """Peer samples lost, in % of those the peer sent: lost / (accepted + lost); None without
    counters."""
    lost, accepted = st.get("lost"), st.get("accepted")
    if not isinstance(lost, int) or not isinstance(accepted, int):
        return None
    return 100.0 * lost / (lost + accepted) if lost + accepted else 0.0


# When a node's loop ended, and its safe entries before that: deploy/sweeplib.py's, shared with
# the sweep scripts that run node pairs.
loop_end_ns = sweeplib.loop_end_ns
safe_entries_before = sweeplib.safe_entries_before


def check_pair(stats, tag, duration_s, max_loss_pct):
    """Prints both nodes' counters from run_pair's statistics ({side: parsed JSON}) and checks
    them: coupled, loss <= max_loss_pct on both sides, no safe entry while the peer ran.
    Returns {side: {"loss_pct", "safe_entries", "overrun_pct"}} for the caller's summary."""
    out = {}
    master_end = loop_end_ns(stats["master"], duration_s) if stats["master"] else None
    for side in ("master", "slave"):
        st = stats[side]
        if not st:
            check(False, "%s (%s): statistics written" % (side, tag))
            continue
        # The slave outlives the master (run_pair), so only the slave can see its peer stop.
        safe = safe_entries_before(st, master_end if side == "slave" else None)
        loss = loss_percent(st)
        cycles = st.get("cycles") or 0
        ovr = 100.0 * st.get("overruns", 0) / cycles if cycles else None
        rtt, wl, ct = (st.get(k, {}) for k in ("round_trip", "wakeup_latency", "compute_time"))
        print("  %-6s %s: cycles %s overruns %s (%s%%) | received %s accepted %s lost %s -> loss "
              "%s%% | safe entries %s (%s while the peer ran) final %s | rtt p50 %s p99 %s us | "
              "wakeup p99 %s max %s us | compute p50 %s us"
              % (side, tag, cycles, st.get("overruns"), "%.2f" % ovr if ovr is not None else "-",
                 st.get("received"), st.get("accepted"), st.get("lost"),
                 "%.2f" % loss if loss is not None else "-", st.get("safe_entries"), safe,
                 st.get("final_state"), rtt.get("p50_us"), rtt.get("p99_us"), wl.get("p99_us"),
                 wl.get("max_us"), ct.get("p50_us")), flush=True)
        for e in st.get("events", []):
            if e.get("kind") == "safe":
                print("         safe entry at t %.3f s (%s, peer sample %.1f ms old)%s"
                      % (e.get("t_s", 0), e.get("reason"), e.get("peer_age_ms", 0),
                         "" if side == "master" or master_end is None or
                         e.get("monotonic_ns", 0) < master_end else
                         ": after the master stopped, not counted"))
        coupled = sum(1 for e in st.get("events", []) if e.get("kind") == "coupled")
        check(coupled >= 1, "%s (%s): coupled (%d times, %s ramp-ins)"
              % (side, tag, coupled, st.get("ramp_ins")))
        check(loss is not None and loss <= max_loss_pct, "%s (%s): loss %s%% <= %g%%"
              % (side, tag, "%.2f" % loss if loss is not None else "?", max_loss_pct))
        check(safe == 0, "%s (%s): no safe entry while the peer ran (%d)" % (side, tag, safe))
        out[side] = {"loss_pct": loss, "safe_entries": safe, "overrun_pct": ovr}
    return out


# --- faults below hapnet: Cyclone XML variants and steady-grasp tracking -----------------------

def cyclone_xml_with(source, out_path, internal, spdp_interval="1s"):
    """Writes deploy/dds/cyclonedds-loopback.xml with @p internal (XML put inside an <Internal>
    element, for example Cyclone's <Test><XmitLossiness>100</XmitLossiness></Test>) and the
    participant announcements every spdp_interval (Cyclone's default, 30 s, leaves a lossy
    link undiscovered for that long) to out_path; returns out_path."""
    with open(os.path.join(source, "deploy", "dds", "cyclonedds-loopback.xml")) as f:
        xml = f.read()
    if spdp_interval:
        xml = xml.replace("</Peers>", "</Peers>\n      <SPDPInterval>%s</SPDPInterval>"
                          % spdp_interval, 1)
    if internal:
        # An element of the shipped <Internal> that @p internal sets again is replaced (Cyclone
        # refuses a second instance).
        for tag in set(re.findall(r"<(\w+)", internal)):
            xml = re.sub(r"\s*<%s\b[^>]*/>" % tag, "", xml)
        xml = xml.replace("  </Domain>", "    <Internal>%s</Internal>\n  </Domain>" % internal, 1)
    with open(out_path, "w") as f:
        f.write(xml)
    return out_path


def netns(script, name, *args):
    """Runs deploy/two-host/netns.sh (@p script) with @p args for the namespaces <name>-*;
    returns the CompletedProcess (stdout and stderr together)."""
    return subprocess.run(["bash", script] + list(args) + ["--name", name],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def remove_leftover_namespaces(script, prefix):
    """Namespaces of an earlier run of a test that was killed before it could clean up (a CTest
    timeout sends SIGKILL): <prefix><pid>-* whose process is gone. Nothing else is touched."""
    names = subprocess.run(["ip", "netns", "list"], stdout=subprocess.PIPE, text=True).stdout
    pattern = r"^%s(\d+)-(?:master|slave|analyzer|switch)\b" % re.escape(prefix)
    for pid in sorted({m.group(1) for m in re.finditer(pattern, names, re.M)}):
        if not os.path.exists("/proc/" + pid):
            r = netns(script, prefix + pid, "down")
            print("removed the namespaces %s%s-* of an earlier, killed run (%d)"
                  % (prefix, pid, r.returncode))


def udp_receive_buffer_errors():
    """The kernel's count of UDP datagrams dropped for a full socket receive buffer
    (/proc/net/snmp Udp RcvbufErrors, this network namespace); None where unreadable."""
    try:
        with open("/proc/net/snmp") as f:
            rows = [line.split() for line in f if line.startswith("Udp:")]
        return int(rows[1][rows[0].index("RcvbufErrors")])
    except (OSError, ValueError, IndexError):
        return None


def grasp_tracking(path, axes, steady_after_s=2.0):
    """Steady-grasp tracking of a live recording: rows more than steady_after_s into a "grasp"
    phase. Returns {"rows", "rms_dx_m", "max_dx_m", "rms_fsum_N", "max_fsum_N"} over all axes
    (RMS of x_m - x_s and of f_m + f_s); "rows": 0 when there are none."""
    meta, col, rows = read_pair_recording(path, axes)
    out = {"rows": 0, "rms_dx_m": float("nan"), "max_dx_m": float("nan"),
           "rms_fsum_N": float("nan"), "max_fsum_N": float("nan")}
    if not rows:
        return out
    times = [float(r[col["t"]]) for r in rows]
    starts = segments([r[col["phase"]] for r in rows], times, "grasp")
    sx = sf = 0.0
    mx = mf = 0.0
    n = 0
    for r, t, s0 in zip(rows, times, starts):
        if s0 is None or t - s0 <= steady_after_s:
            continue
        for k in range(1, axes + 1):
            dx = float(r[col["m_x%d" % k]]) - float(r[col["s_x%d" % k]])
            fs = float(r[col["m_f%d" % k]]) + float(r[col["s_f%d" % k]])
            sx += dx * dx
            sf += fs * fs
            mx, mf = max(mx, abs(dx)), max(mf, abs(fs))
        n += 1
    if n:
        out.update(rows=n, rms_dx_m=(sx / (n * axes)) ** 0.5, max_dx_m=mx,
                   rms_fsum_N=(sf / (n * axes)) ** 0.5, max_fsum_N=mf)
    return out


def paper_findings(analyzer, recording, summary_path):
    """The Section 5.2 findings of Shimono, Hatta and Motoi (2013) on a recording of the paper
    scenario, by the project's analyzer (hapnet-analyzer offline --summary): the slave's
    position THD in the grasp more than twice that in free motion, a0 first in the grasp, a1
    second in horizontal and b1 second in vertical manipulation (position content rates, master
    and slave). Means over phases of one label are weighted by their durations.
    Returns {"grasp_thd_over_free", "a0_leads_grasp", "a1_in_horizontal", "b1_in_vertical",
    "hold", "thd_grasp", "thd_free", "second": {label: (master, slave)}}."""
    modes = summary_path + ".modes.csv"
    r = subprocess.run([analyzer, "offline", "-i", recording, "-o", modes, "--summary",
                        "--summary-file", summary_path], stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True)
    out = {"grasp_thd_over_free": False, "a0_leads_grasp": False, "a1_in_horizontal": False,
           "b1_in_vertical": False, "hold": False, "thd_grasp": float("nan"),
           "thd_free": float("nan"), "second": {}, "analyzer_rc": r.returncode}
    if r.returncode != 0:
        print(r.stdout[-2000:])
        return out
    header, rows = None, []
    with open(summary_path) as md:
        for line in md:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if header is None and "THD x s" in cells:
                header = cells
            elif header is not None and len(cells) == len(header) and cells[0].isdigit():
                rows.append(dict(zip(header, cells)))
            elif header is not None and rows and not line.startswith("|"):
                break
    thd = {}
    top = {}
    for row in rows:
        t0, t1 = (float(v) for v in row["t [s]"].split("-"))
        label = row["phase"]
        acc = thd.setdefault(label, [0.0, 0.0])
        acc[0] += float(row["THD x s"]) * (t1 - t0)
        acc[1] += t1 - t0
        names = lambda cell: [part.split()[0] for part in cell.split(",")]
        top.setdefault(label, []).append((names(row["top CR x m"]), names(row["top CR x s"])))
    mean = lambda label: thd[label][0] / thd[label][1] if label in thd else float("nan")
    out["thd_grasp"], out["thd_free"] = mean("grasp"), mean("free")
    out["grasp_thd_over_free"] = out["thd_grasp"] > 2.0 * out["thd_free"]
    every = lambda label, rank, mode: bool(top.get(label)) and all(
        m[rank] == mode and s[rank] == mode for m, s in top[label])
    out["a0_leads_grasp"] = every("grasp", 0, "a0")
    out["a1_in_horizontal"] = every("horizontal", 1, "a1")
    out["b1_in_vertical"] = every("vertical", 1, "b1")
    out["second"] = {label: [(m[1], s[1]) for m, s in top.get(label, [])]
                     for label in ("horizontal", "vertical")}
    out["hold"] = all(out[k] for k in ("grasp_thd_over_free", "a0_leads_grasp",
                                       "a1_in_horizontal", "b1_in_vertical"))
    return out


def per_mode_tracking(summary_path):
    """The summary's per-mode tracking table: deploy/sweeplib.py's per_mode_tracking."""
    return sweeplib.per_mode_tracking(summary_path)


def run_fault_case(exe, source, work, tag, domain, prefix, rate_hz, duration_s, internal=""):
    """Master, slave and the live analyzer (grasp-short scenario, tests/integration/config) at
    rate_hz for duration_s, both nodes on a Cyclone XML with @p internal (cyclone_xml_with).
    Returns {"rc", "stats": {side: JSON}, "tracking": grasp_tracking, "rcvbuf_errors", "work"}."""
    f = lambda name: os.path.join(work, "%s-%s" % (tag, name))
    cfg = os.path.join(source, "tests", "integration", "config")
    xml = cyclone_xml_with(source, f("cyclonedds.xml"), internal)
    configs = {side: os.path.join(cfg, "%s-grasp-short.yaml" % side) for side in ("master", "slave")}
    common = ["--domain", str(domain), "--topic-prefix", prefix]
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    procs = Processes(work, env, deadline=time.monotonic() + duration_s + 60)
    before = udp_receive_buffer_errors()
    try:
        procs.start("analyzer-" + tag, ["nice", "-n", "10", exe["analyzer"], "live", "-c",
                                        os.path.join(cfg, "analyzer-grasp-short.yaml")] + common +
                    ["--recording", f("rec.csv"), "--output", f("modes.csv"), "-q"])
        time.sleep(0.3)
        rc = run_pair(procs, exe, configs, tag,
                      common + ["--rate", str(rate_hz), "--dds-config", xml, "-q"], duration_s,
                      lambda side: f(side + "-stats.json"), also_stop=("analyzer-" + tag,))
    finally:
        procs.close()
    after = udp_receive_buffer_errors()
    stats = {side: load_json(f(side + "-stats.json"), "%s stats (%s)" % (side, tag))
             for side in ("master", "slave")}
    return {"rc": rc, "stats": stats, "tracking": grasp_tracking(f("rec.csv"), 5),
            "rcvbuf_errors": after - before if before is not None and after is not None
            else None, "work": work}
