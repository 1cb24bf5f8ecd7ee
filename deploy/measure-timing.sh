#!/usr/bin/env bash
# Measures, in one run on this machine, our loop timing and node-to-node round trip over Cyclone
# DDS on loopback, beside the standard references, and checks them against the goals of issue 10:
#  (a) wakeup latency of our fixed-rate loops (slave + master, simulated drives) at 1 kHz and
#      10 kHz, against cyclictest (rt-tests) at the same periods, SCHED_FIFO 80, mlockall;
#  (b) round trip master <-> slave at both rates, against ddsperf ping/pong at the same rates, best effort,
#      600-byte keyed samples (our StateSample is about 580 bytes);
#  (c) the pair at both rates again while deploy/compile-load.sh keeps every core busy with
#      normal-priority C++ compiles: safe entries and loss.
# Prints one table with our/reference ratios, the goal and pass/fail, and writes it to
# OUT/timing.md, with every number and ratio in OUT/timing.json. Takes 8 runs' time plus about
# 12 s (95 s at the default 10 s per run; 70 s without the load runs). It measures; a failed goal
# does not change its exit code.
# Usage: deploy/measure-timing.sh [out dir]     (default out/timing)
# Environment: BUILD (build), HAPNET_DOMAIN (default 170), HAPNET_TIMING_S (default 10 s per run),
# HAPNET_TIMING_LOAD (default 1; 0 skips the runs under load).
# As root, installs rt-tests with apt-get when cyclictest is missing; otherwise skips cyclictest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/timing}"
bin="${BUILD:-build}/bin"
domain="${HAPNET_DOMAIN:-170}"
prefix="hapnet_timing_$$_"
dur="${HAPNET_TIMING_S:-10}"
with_load="${HAPNET_TIMING_LOAD:-1}"
py=/usr/bin/python3
mkdir -p "$out"
for exe in hapnet-master hapnet-slave; do
  [ -x "$bin/$exe" ] || { echo "measure-timing: $bin/$exe not built (deploy/build.sh)"; exit 2; }
done

# shellcheck source=deploy/node-pair.sh
source deploy/node-pair.sh

# --- (a) our loops at 1 kHz and 10 kHz -------------------------------------------------------
run_nodes() {  # rate tag [what]
  echo "== nodes at $1 Hz for $dur s${3:-}"
  rm -f "$out/master-$2.json" "$out/slave-$2.json"  # no figures of an earlier run
  run_pair "$2" "$dur" --domain "$domain" --topic-prefix "${prefix}${2//-/_}_" --rate "$1" \
    --duration "$dur" -q
}
run_nodes 1000 1k
run_nodes 10000 10k

# --- cyclictest at the same periods ------------------------------------------------------------
cyclic_note=""
if ! command -v cyclictest >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ]; then
    echo "== installing rt-tests (cyclictest)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -qq --no-install-recommends rt-tests >/dev/null 2>&1 ||
      { apt-get update -qq >/dev/null 2>&1 &&
        apt-get install -y -qq --no-install-recommends rt-tests >/dev/null 2>&1; } ||
      cyclic_note="apt-get install rt-tests failed"
  else
    cyclic_note="cyclictest not installed and not root: skipped (sudo apt-get install rt-tests)"
  fi
fi
rm -f "$out/cyclictest-1k.txt" "$out/cyclictest-10k.txt" "$out/cyclictest-10k-2t.txt"
if [ -z "$cyclic_note" ] && command -v cyclictest >/dev/null 2>&1; then
  if [ "$(id -u)" -ne 0 ]; then
    cyclic_note="not root: cyclictest skipped (it needs SCHED_FIFO 80 and mlockall)"
  else
    echo "== cyclictest -i 1000 -l $((dur * 1000))"
    timeout -s INT $((dur + 20)) cyclictest -q -m -p 80 -t1 -i 1000 -l $((dur * 1000)) -h 2000 \
      >"$out/cyclictest-1k.txt" 2>&1 || echo "   cyclictest exited with $?"
    echo "== cyclictest -i 100 -l $((dur * 10000))"
    timeout -s INT $((dur + 20)) cyclictest -q -m -p 80 -t1 -i 100 -l $((dur * 10000)) -h 2000 \
      >"$out/cyclictest-10k.txt" 2>&1 || echo "   cyclictest exited with $?"
    echo "== cyclictest -t2 -d0 -i 100 -l $((dur * 10000)) (two loops, as master and slave)"
    timeout -s INT $((dur + 20)) cyclictest -q -m -p 80 -t2 -d0 -i 100 -l $((dur * 10000)) \
      -h 2000 >"$out/cyclictest-10k-2t.txt" 2>&1 || echo "   cyclictest exited with $?"
  fi
fi

# --- (b) ddsperf ping/pong at 1 kHz ------------------------------------------------------------
ddsperf_note=""
rm -f "$out"/ddsperf-ping-*.txt
if command -v ddsperf >/dev/null 2>&1; then
  export CYCLONEDDS_URI="file://$root/deploy/dds/cyclonedds-loopback.xml"
  # The same PM QoS as our nodes (and cyclictest) hold while they run: CPUs kept out of idle
  # sleep, so that the round-trip ratio compares the transport paths, not the idle states.
  pm_qos_fd=""
  if exec {pm_qos_fd}>/dev/cpu_dma_latency 2>/dev/null; then
    printf '00000000' >&"$pm_qos_fd"
  else
    pm_qos_fd=""
    ddsperf_note="ddsperf ran without the PM QoS request (/dev/cpu_dma_latency not writable)"
  fi
  for r in 1k 10k; do
    d=$((domain + 1))
    echo "== ddsperf -u -T KS ping ${r}Hz size 600 / pong, $dur s, domain $d"
    timeout -s INT $((dur + 20)) ddsperf -i "$d" -u -T KS -D $((dur + 3)) pong \
      >"$out/ddsperf-pong-$r.txt" 2>&1 &
    pong=$!; pids+=("$pong")
    sleep 1
    timeout -s INT $((dur + 20)) ddsperf -i "$d" -u -T KS -D "$dur" ping "${r}Hz" size 600 \
      >"$out/ddsperf-ping-$r.txt" 2>&1 || echo "   ddsperf ping exited with $?"
    kill -INT "$pong" 2>/dev/null || true
    wait "$pong" 2>/dev/null || true
    pids=()
  done
  [ -z "$pm_qos_fd" ] || exec {pm_qos_fd}>&-
  unset CYCLONEDDS_URI
else
  ddsperf_note="ddsperf not installed (package cyclonedds-tools): skipped"
fi

# --- (c) the pair under load -------------------------------------------------------------------
# compile-load.sh leads its own process group: stopping the group stops every compile, also when
# this script ends early (the trap); and it stops by itself if this script is gone (SIGKILL).
load_pid=""
stop_load() {
  [ -n "$load_pid" ] || return 0
  kill -TERM -- "-$load_pid" 2>/dev/null || kill -TERM "$load_pid" 2>/dev/null || true
  wait "$load_pid" 2>/dev/null || true
  kill -KILL -- "-$load_pid" 2>/dev/null || true
  load_pid=""
}
trap 'stop_load; cleanup_children' EXIT
rm -f "$out"/cpu-*-load.txt "$out"/{master,slave}-*-load.json
if [ "$with_load" != 0 ]; then
  echo "== compile load: $(nproc) loops of g++ -O2 (deploy/compile-load.sh), 3 s warm-up"
  bash deploy/compile-load.sh --while-pid $$ >"$out/compile-load.log" 2>&1 &
  load_pid=$!
  sleep 3
  for r in 1000:1k 10000:10k; do
    head -n 1 /proc/stat >"$out/cpu-${r#*:}-load.txt"  # how busy the cores were, for the notes
    run_nodes "${r%%:*}" "${r#*:}-load" " under load"
    head -n 1 /proc/stat >>"$out/cpu-${r#*:}-load.txt"
    kill -0 "$load_pid" 2>/dev/null || echo "   compile load died (see $out/compile-load.log)"
  done
  stop_load
fi

# --- (d) CPU per process and per thread at 10 kHz, beside ddsperf at the same rate -----------
# User plus system time from /proc/PID/task/*/stat over the middle of each run (deploy/cpu-threads.py):
# the pair alone, the pair with the live analyzer writing its recording and modes CSV, and
# ddsperf ping/pong at 10 kHz with 600-byte samples.
rm -f "$out"/cpu-pair.json "$out"/cpu-deadband.json "$out"/cpu-analyzer.json "$out"/cpu-ddsperf.json
cpu_win=$((dur > 6 ? dur - 4 : 2))
echo "== CPU at 10 kHz: the pair alone ($cpu_win s window)"
"$py" deploy/cpu-threads.py --out "$out/cpu-pair.json" --wait 3 --window "$cpu_win" \
  master=@hapnet-master slave=@hapnet-slave &
sampler=$!
run_pair cpu-pair "$dur" --domain "$domain" --topic-prefix "${prefix}cpu_pair_" --rate 10000 \
  --duration "$dur" -q
wait "$sampler" || true
echo "== CPU at 10 kHz: the pair with deadband coding (deploy/config/*-deadband.yaml, docs/deadband.md)"
"$py" deploy/cpu-threads.py --out "$out/cpu-deadband.json" --wait 3 --window "$cpu_win" \
  master=@hapnet-master slave=@hapnet-slave &
sampler=$!
pair_config_suffix=-deadband run_pair cpu-deadband "$dur" --domain "$domain" \
  --topic-prefix "${prefix}cpu_db_" --rate 10000 --duration "$dur" -q
wait "$sampler" || true
echo "== CPU at 10 kHz: the pair and the live analyzer as the demo runs it (recording, dashboard)"
"$bin/hapnet-analyzer" live -c deploy/config/analyzer.yaml --domain "$domain" \
  --topic-prefix "${prefix}cpu_an_" --recording "$out/cpu-rec.csv" --http 127.0.0.1:0 -q \
  >"$out/analyzer-cpu.log" 2>&1 &
analyzer=$!
pids+=("$analyzer")
sleep 0.5
"$py" deploy/cpu-threads.py --out "$out/cpu-analyzer.json" --wait 3 --window "$cpu_win" \
  analyzer="$analyzer" master=@hapnet-master slave=@hapnet-slave &
sampler=$!
run_pair cpu-analyzer "$dur" --domain "$domain" --topic-prefix "${prefix}cpu_an_" --rate 10000 \
  --duration "$dur" -q
wait "$sampler" || true
kill -INT "$analyzer" 2>/dev/null || true
wait "$analyzer" 2>/dev/null || true
pids=()
grep "live run" "$out/analyzer-cpu.log" || true
rm -f "$out/cpu-rec.csv"
if command -v ddsperf >/dev/null 2>&1; then
  echo "== CPU at 10 kHz: ddsperf -u -T KS ping 10000Hz size 600 / pong"
  d=$((domain + 2))
  CYCLONEDDS_URI="file://$root/deploy/dds/cyclonedds-loopback.xml" \
    ddsperf -i "$d" -u -T KS -D $((dur + 2)) pong >"$out/ddsperf-pong-cpu.txt" 2>&1 &
  pong=$!
  sleep 1
  CYCLONEDDS_URI="file://$root/deploy/dds/cyclonedds-loopback.xml" \
    ddsperf -i "$d" -u -T KS -D "$dur" ping 10000Hz size 600 >"$out/ddsperf-ping-cpu.txt" 2>&1 &
  ping=$!
  pids+=("$pong" "$ping")
  "$py" deploy/cpu-threads.py --out "$out/cpu-ddsperf.json" --wait 3 --window "$cpu_win" \
    ping="$ping" pong="$pong" || true
  wait "$ping" 2>/dev/null || true
  kill -INT "$pong" 2>/dev/null || true
  wait "$pong" 2>/dev/null || true
  pids=()
fi

# --- the table ---------------------------------------------------------------------------------
"$py" - "$out" "$dur" "$cyclic_note" "$ddsperf_note" "$with_load" <<'PY'
import json, math, os, re, statistics, sys
out, dur, cyc_note, dp_note = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4]
with_load = sys.argv[5] != "0"
INF = float("inf")

def stats(side, tag):
    try:
        with open(os.path.join(out, "%s-%s.json" % (side, tag))) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

def cyclictest(tag):
    """p50/p99 from the histogram (1 us buckets, overflows above), min/avg/max from the summary;
    with several threads, the worst thread's figures."""
    path = os.path.join(out, "cyclictest-%s.txt" % tag)
    if not os.path.exists(path):
        return None
    hists, r, overflows = {}, {}, []
    for line in open(path, errors="replace"):
        m = re.match(r"^(\d+)((?:\s+\d+)+)\s*$", line)
        if m:
            for i, n in enumerate(m.group(2).split()):
                h = hists.setdefault(i, {})
                h[int(m.group(1))] = h.get(int(m.group(1)), 0) + int(n)
            continue
        m = re.match(r"^# (Min|Avg|Max) Latencies:((?:\s+\d+)+)", line)
        if m:
            r[m.group(1).lower()] = max(float(x) for x in m.group(2).split())
        m = re.match(r"^# Histogram Overflows:((?:\s+\d+)+)", line)
        if m:
            overflows = [int(x) for x in m.group(1).split()]
    def pct(hist, total, p):
        need, acc = p / 100.0 * total, 0
        for us in sorted(hist):
            acc += hist[us]
            if acc >= need:
                return float(us)
        return float("inf")  # in the overflow bucket (> histogram range)
    worst = None
    for i, hist in hists.items():
        total = sum(hist.values()) + (overflows[i] if i < len(overflows) else 0)
        if total == 0:
            continue
        t = dict(p50=pct(hist, total, 50), p99=pct(hist, total, 99), count=total,
                 overflows=overflows[i] if i < len(overflows) else 0)
        if worst is None or t["p99"] > worst["p99"]:
            worst = t
    if worst is None:
        return None
    r.update(worst)
    return r

def ddsperf(tag):
    """Per-second ping windows; ddsperf prints half the round trip, so everything is doubled."""
    path = os.path.join(out, "ddsperf-ping-%s.txt" % tag)
    if not os.path.exists(path):
        return None
    p50, p99, mx, cnt = [], [], [], 0
    for line in open(path, errors="replace"):
        m = re.search(r"size (\d+) mean [\d.]+us min [\d.]+us 50% ([\d.]+)us 90% [\d.]+us "
                      r"99% ([\d.]+)us max ([\d.]+)us cnt (\d+)", line)
        if m:
            p50.append(2 * float(m.group(2)))
            p99.append(2 * float(m.group(3)))
            mx.append(2 * float(m.group(4)))
            cnt += int(m.group(5))
    if not p50:
        return None
    return dict(p50=statistics.median(p50), p99=statistics.median(p99),
                p99_worst=max(p99), max=max(mx), count=cnt, windows=len(p50))

def loss_pct(st):
    """Peer samples lost in % of those the peer sent: lost / (accepted + lost)."""
    n = st["lost"] + st["accepted"]
    return 100.0 * st["lost"] / n if n else 0.0

def overrun_pct(st):
    return 100.0 * st["overruns"] / st["cycles"] if st["cycles"] else None

def loop_end_ns(st):
    """CLOCK_MONOTONIC end of a node's --duration run: its origin (an event's cycle time less its
    wakeup latency and node time) plus the duration. None without events."""
    for e in st.get("events", []):
        return e["monotonic_ns"] - e["wake_latency_ms"] * 1e6 - e["t_s"] * 1e9 + dur * 1e9
    return None

def safe_while_peer_ran(st, peer):
    """Safe entries before the peer's loop ended. Both nodes stop at their own --duration, a few
    ms apart; the one that runs on goes safe peer_timeout_s after the other stopped, and that
    entry is the end of the run, not a fault. Entries not listed in events always count."""
    end = loop_end_ns(peer) if peer else None
    if end is None:
        return st["safe_entries"]
    return st["safe_entries"] - sum(1 for e in st.get("events", [])
                                    if e["kind"] == "safe" and e["monotonic_ns"] >= end)

def cpu_busy(tag):
    """% of the cores' time not idle during a run, from /proc/stat before and after it."""
    try:
        lines = open(os.path.join(out, "cpu-%s.txt" % tag)).read().splitlines()
        a, b = ([int(x) for x in l.split()[1:9]] for l in lines[:2])
    except (OSError, ValueError):
        return None
    total = sum(b) - sum(a)
    idle = (b[3] + b[4]) - (a[3] + a[4])
    return 100.0 * (total - idle) / total if total > 0 else None

def fmt(v, nd=1):
    if v is None:
        return "-"
    if v == INF:
        return "> 2000"
    return ("%." + str(nd) + "f") % v

rows = []
def row(metric, m, s, ref=None, nd=1, goal=None):
    """One table row; ours is the worse (larger) of master and slave. goal: ("ratio", limit) on
    ours/ref or ("value", limit) on ours itself, met when <= limit."""
    vals = [v for v in (m, s) if v is not None]
    ours = max(vals) if vals else None
    ratio = None if ours is None or ref in (None, 0) or ref == INF else ours / ref
    verdict, goal_text = None, ""
    if goal:
        kind, limit = goal
        x = ratio if kind == "ratio" else ours
        verdict = None if x is None else bool(x <= limit)
        goal_text = ("ratio <= %g" % limit if kind == "ratio" else
                     "0" if limit == 0 else "<= %g" % limit)
    rows.append(dict(metric=metric, master=m, slave=s, reference=ref, ratio=ratio, goal=goal_text,
                     goal_kind=goal and goal[0], goal_limit=goal and goal[1], passed=verdict,
                     digits=nd))

def side_vals(tag, fn):
    ms, ss = stats("master", tag), stats("slave", tag)
    return (fn(ms, ss) if ms else None), (fn(ss, ms) if ss else None)

def hist(key, pct):
    """A histogram percentile of a node; None where it has no samples."""
    return lambda st, _peer: st[key][pct] if st[key]["count"] else None

cts, dps, nodes = {}, {}, {}
for tag, rate in (("1k", 1000), ("10k", 10000)):
    ct = cts[tag] = cyclictest(tag)
    g10 = tag == "10k"
    row("%s: wakeup latency p50 [us]" % tag, *side_vals(tag, hist("wakeup_latency", "p50_us")),
        ct and ct["p50"])
    row("%s: wakeup latency p99 [us]" % tag, *side_vals(tag, hist("wakeup_latency", "p99_us")),
        ct and ct["p99"], goal=("ratio", 1.2))
    if g10:
        ct2 = cts["10k-2t"] = cyclictest("10k-2t")
        row("10k: wakeup latency p99 [us], ref. cyclictest -t2 (two loops)",
            *side_vals(tag, hist("wakeup_latency", "p99_us")), ct2 and ct2["p99"])
    row("%s: wakeup latency max [us]" % tag, *side_vals(tag, hist("wakeup_latency", "max_us")),
        ct and ct["max"])
    row("%s: overruns" % tag, *side_vals(tag, lambda st, _: st["overruns"]), nd=0)
    row("%s: overruns [%% of cycles]" % tag, *side_vals(tag, lambda st, _: overrun_pct(st)),
        nd=2, goal=("value", 2.0) if g10 else None)
    row("%s: achieved rate [Hz] (cycles/%g s)" % (tag, dur),
        *side_vals(tag, lambda st, _: st["cycles"] / dur), float(rate))
    row("%s: compute time p50 [us]" % tag, *side_vals(tag, hist("compute_time", "p50_us")),
        goal=("value", 5.0))
    row("%s: compute time p99 [us]" % tag, *side_vals(tag, hist("compute_time", "p99_us")))
    row("%s: publish (DDS write) p50 [us]" % tag, *side_vals(tag, hist("publish_time", "p50_us")))
    row("%s: whole cycle p50 [us]" % tag, *side_vals(tag, hist("cycle_time", "p50_us")))
overflow = False
for tag in ("1k", "10k"):
    for st in (stats("master", tag), stats("slave", tag)):
        if st and st["round_trip"]["count"] and st["round_trip"]["p50_us"] >= 20000:
            overflow = True
    ref = dps[tag] = ddsperf(tag)
    g1, g10 = tag == "1k", tag == "10k"
    row("%s: round trip p50 [us]" % tag, *side_vals(tag, hist("round_trip", "p50_us")),
        ref and ref["p50"], goal=("ratio", 1.5 if g1 else 2.0))
    row("%s: round trip p99 [us]" % tag, *side_vals(tag, hist("round_trip", "p99_us")),
        ref and ref["p99"], goal=("ratio", 2.0) if g1 else None)
    row("%s: round trip max [us]" % tag, *side_vals(tag, hist("round_trip", "max_us")),
        ref and ref["max"])
    row("%s: lost samples" % tag, *side_vals(tag, lambda st, _: st["lost"]), nd=0)
    row("%s: loss [%%] lost/(accepted+lost)" % tag, *side_vals(tag, lambda st, _: loss_pct(st)),
        nd=2, goal=("value", 1.0) if g10 else None)
    row("%s: safe entries" % tag, *side_vals(tag, safe_while_peer_ran), nd=0,
        goal=("value", 0) if g10 else None)
busy = {}
if with_load:
    for tag in ("1k-load", "10k-load"):
        name = tag.replace("-load", " under load")
        busy[tag] = cpu_busy(tag)
        row("%s: safe entries" % name, *side_vals(tag, safe_while_peer_ran), nd=0,
            goal=("value", 0))
        row("%s: loss [%%]" % name, *side_vals(tag, lambda st, _: loss_pct(st)), nd=2,
            goal=("value", 1.0))
        row("%s: overruns [%% of cycles]" % name, *side_vals(tag, lambda st, _: overrun_pct(st)),
            nd=2)
        row("%s: wakeup latency p99 [us]" % name, *side_vals(tag, hist("wakeup_latency", "p99_us")))
        row("%s: wakeup latency max [us]" % name, *side_vals(tag, hist("wakeup_latency", "max_us")))
        row("%s: round trip p99 [us]" % name, *side_vals(tag, hist("round_trip", "p99_us")))
for tag in ("1k", "10k") + (("1k-load", "10k-load") if with_load else ()):
    nodes[tag] = {}
    for side, peer in (("master", "slave"), ("slave", "master")):
        st, pst = stats(side, tag), stats(peer, tag)
        if not st:
            continue
        nodes[tag][side] = dict(
            {k: st[k] for k in ("cycles", "overruns", "received", "accepted", "lost",
                                "safe_entries", "final_state", "wakeup_latency", "compute_time",
                                "publish_time", "cycle_time",
                                "round_trip", "peer_age")},
            overrun_pct=overrun_pct(st), loss_pct=loss_pct(st),
            safe_entries_while_peer_ran=safe_while_peer_ran(st, pst))

verdict = {True: "pass", False: "FAIL", None: "n/a"}
lines = ["| metric | ours: master | ours: slave | reference | ours/ref | goal | pass |",
         "|---|---|---|---|---|---|---|"]
for r in rows:
    lines.append("| %s | %s | %s | %s | %s | %s | %s |" % (
        r["metric"], fmt(r["master"], r["digits"]), fmt(r["slave"], r["digits"]),
        fmt(r["reference"], 1), "-" if r["ratio"] is None else "%.2f" % r["ratio"], r["goal"],
        verdict[r["passed"]] if r["goal"] else ""))
goal_rows = [r for r in rows if r["goal"]]
tally = {k: sum(1 for r in goal_rows if r["passed"] is v)
         for k, v in (("pass", True), ("fail", False), ("no_data", None))}
notes = [
    "Goals: issue 10, judged on the worse of master and slave (ours/ref as well); n/a: no "
    "figure (reference or node missing). %d pass, %d fail, %d n/a."
    % (tally["pass"], tally["fail"], tally["no_data"]),
    "References: wakeup latency = cyclictest -q -m -p 80 -t1 -h 2000, -i 1000 -l %d (1k) and "
    "-i 100 -l %d (10k), p50/p99 from its 1 us histogram; round trip = ddsperf -u -T KS ping 1kHz "
    "(10kHz) "
    "size 600 / pong (best effort like our topics, 600-byte keyed samples; our StateSample is "
    "~580 bytes), reported values doubled (ddsperf prints half the round trip), p50/p99 = median "
    "of its 1 s windows, max = overall." % (dur * 1000, dur * 10000),
    "Ours: SCHED_FIFO 80 loop (if permitted), simulated drives, shipped loopback configs, %g s per "
    "run; round trip is NTP-style (the peer's hold time removed); loss = lost/(accepted+lost) of "
    "the peer's samples." % dur,
    "Safe entries count those before the peer's loop ended: both nodes stop at their own "
    "--duration, a few ms apart, and the one still running goes safe 50 ms later; that entry is "
    "the end of the run (the JSON has the raw count too).",
]
if with_load:
    notes.append("Under load: deploy/compile-load.sh, %d loops of g++ -O2 on a source with "
                 "<regex>, <iostream>, <map> and Eigen, at normal priority, during both runs; "
                 "cores busy %s%% (1k run), %s%% (10k run)."
                 % (os.cpu_count(), fmt(busy.get("1k-load")), fmt(busy.get("10k-load"))))
else:
    notes.append("Runs under load skipped (HAPNET_TIMING_LOAD=0).")
if overflow:
    notes.append("Our latency histograms have 20000 bins of 1 us: a percentile beyond 20 ms reads "
                 "as the maximum (p50 = p99 = max), i.e. most round trips took longer than 20 ms. "
                 "Seen at 10 kHz on a 2-vCPU host: the nodes' DDS receive sockets stay full "
                 "(2 MiB queued, drops counted; check with ss -uamp while it runs), so samples "
                 "wait ~0.2 s each way and the excess is lost.")
if cyc_note:
    notes.append("cyclictest: " + cyc_note)
if dp_note:
    notes.append("ddsperf: " + dp_note)
for tag, dp in dps.items():
    if dp:
        notes.append("ddsperf %s: %d round trips in %d windows, worst-window p99 %.1f us."
                     % (tag, dp["count"], dp["windows"], dp["p99_worst"]))
for tag, ct in cts.items():
    if ct:
        notes.append("cyclictest %s: %d samples, avg %.0f us, histogram overflows %d."
                     % (tag, ct["count"], ct.get("avg", float("nan")), ct.get("overflows", 0)))
text = "\n".join(lines) + "\n\n" + "\n".join("- " + n for n in notes) + "\n"
with open(os.path.join(out, "timing.md"), "w") as f:
    f.write(text)

def clean(v):
    """JSON without Infinity/NaN: an overflowed cyclictest percentile becomes "> 2000"."""
    if isinstance(v, float) and not math.isfinite(v):
        return "> 2000" if v == INF else None
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [clean(x) for x in v]
    return v

report = dict(duration_s=dur, goals=tally,
              rows=[{k: v for k, v in r.items() if k != "digits"} for r in rows],
              nodes=nodes, references=dict(cyclictest=cts, ddsperf=dps),
              load=dict(enabled=with_load, loops=os.cpu_count() if with_load else 0,
                        cpu_busy_pct=busy),
              notes=notes)
with open(os.path.join(out, "timing.json"), "w") as f:
    json.dump(clean(report), f, indent=1)
print()
print(text)
print("written to %s/timing.md and timing.json (raw outputs beside them)" % out)
PY

# --- the CPU table -------------------------------------------------------------------------------
"$py" - "$out" <<'PY'
import json, os, re, sys
out = sys.argv[1]

def load(name):
    try:
        with open(os.path.join(out, name)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}

pair, an, dp = load("cpu-pair.json"), load("cpu-analyzer.json"), load("cpu-ddsperf.json")
db = load("cpu-deadband.json")
# ddsperf's achieved round trips a second (it does not always keep its nominal rate).
rates = []
try:
    for line in open(os.path.join(out, "ddsperf-ping-cpu.txt"), errors="replace"):
        m = re.search(r" cnt (\d+)", line)
        if m:
            rates.append(int(m.group(1)))
except OSError:
    pass
dp_rate = sorted(rates)[len(rates) // 2] if rates else None
ref = None
if "ping" in dp and "pong" in dp:
    ref = (dp["ping"]["cpu_pct"] + dp["pong"]["cpu_pct"]) / 2.0

def busiest(entry):
    return ", ".join("%s %.1f" % (t["name"], t["cpu_pct"]) for t in entry["threads"][:3]
                     if t["cpu_pct"] >= 0.05)

# ddsperf's ping waits for each pong, so it does not reach its nominal 10 kHz here: the goal is
# judged per exchanged sample (CPU / rate against ddsperf's CPU / its measured rate), with the
# plain ratio beside it.
per_ref = ref / dp_rate if ref and dp_rate else None
lines = ["| run | process | CPU [% of one CPU] | busiest threads [%] | / ddsperf | "
         "/ ddsperf per sample | goal | pass |", "|---|---|---|---|---|---|---|---|"]
verdicts = {}
for run, d in (("pair alone", pair), ("pair, deadband", db), ("pair + analyzer", an)):
    for name in ("master", "slave", "analyzer"):
        if name not in d:
            continue
        e = d[name]
        ratio = e["cpu_pct"] / ref if ref and name != "analyzer" else None
        per = e["cpu_pct"] / 10000.0 / per_ref if per_ref and name != "analyzer" else None
        if name == "analyzer":
            goal, ok = "<= 10% of a CPU", e["cpu_pct"] <= 10.0
        elif d is db:
            # Fewer samples, so not judged per sample: against the same node without it.
            plain = pair.get(name, {}).get("cpu_pct")
            per = None
            goal = "below the pair without it (%s)" % ("%.1f" % plain if plain else "n/a")
            ok = plain is not None and e["cpu_pct"] < plain
        else:
            goal, ok = "<= 1.5 x ddsperf per sample", (per is not None and per <= 1.5)
        verdicts["%s: %s" % (run, name)] = ok
        lines.append("| %s | %s | %.1f | %s | %s | %s | %s | %s |" % (
            run, name, e["cpu_pct"], busiest(e), "-" if ratio is None else "%.2f" % ratio,
            "-" if per is None else "%.2f" % per, goal, "pass" if ok else "FAIL"))
for name in ("ping", "pong"):
    if name in dp:
        lines.append("| ddsperf 10 kHz | %s | %.1f | %s | | | | |" % (
            name, dp[name]["cpu_pct"], busiest(dp[name])))
window = pair.get("master", {}).get("window_s")
notes = ["CPU: user plus system time per thread from /proc over %s s in the middle of each 10 kHz "
         "run (deploy/cpu-threads.py); 100%% is one CPU of this %d-CPU machine."
         % ("%.0f" % window if window else "n/a", os.cpu_count()),
         "ddsperf reference: the mean of its ping and pong processes (%s), at %s round trips a "
         "second measured (nominal 10 000)." % ("%.1f%%" % ref if ref else "n/a",
                                                dp_rate if dp_rate else "n/a")]
text = "\n## CPU at 10 kHz\n\n" + "\n".join(lines) + "\n\n" + \
    "\n".join("- " + n for n in notes) + "\n"
print(text)
with open(os.path.join(out, "timing.md"), "a") as f:
    f.write(text)
with open(os.path.join(out, "cpu.json"), "w") as f:
    json.dump(dict(pair=pair, deadband_run=db, analyzer_run=an, ddsperf=dp, ddsperf_mean_pct=ref,
                   ddsperf_round_trips_per_s=dp_rate, verdicts=verdicts), f, indent=1)
PY
