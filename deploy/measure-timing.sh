#!/usr/bin/env bash
# Measures, in one run on this machine, our loop timing and node-to-node round trip over Cyclone
# DDS on loopback, beside the standard references:
#  (a) wakeup latency of our fixed-rate loops (slave + master, simulated drives) at 1 kHz and
#      10 kHz, against cyclictest (rt-tests) at the same periods, SCHED_FIFO 80, mlockall;
#  (b) round trip master <-> slave at both rates, against ddsperf ping/pong at the same rates, best effort,
#      600-byte keyed samples (our StateSample is about 580 bytes).
# Prints a table with our/reference ratios and writes it to OUT/timing.md. Takes about 75 s.
# Usage: deploy/measure-timing.sh [out dir]     (default out/timing)
# Environment: BUILD (build), HAPNET_DOMAIN (default 170), HAPNET_TIMING_S (default 10 s per run).
# As root, installs rt-tests with apt-get when cyclictest is missing; otherwise skips cyclictest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/timing}"
bin="${BUILD:-build}/bin"
domain="${HAPNET_DOMAIN:-170}"
prefix="hapnet_timing_$$_"
dur="${HAPNET_TIMING_S:-10}"
py=/usr/bin/python3
mkdir -p "$out"
for exe in hapnet-master hapnet-slave; do
  [ -x "$bin/$exe" ] || { echo "measure-timing: $bin/$exe not built (deploy/build.sh)"; exit 2; }
done

# shellcheck source=deploy/node-pair.sh
source deploy/node-pair.sh

# --- (a) our loops at 1 kHz and 10 kHz -------------------------------------------------------
run_nodes() {  # rate tag
  echo "== nodes at $1 Hz for $dur s"
  run_pair "$2" "$dur" --domain "$domain" --topic-prefix "${prefix}${2}_" --rate "$1" \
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
rm -f "$out/cyclictest-1k.txt" "$out/cyclictest-10k.txt"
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
  fi
fi

# --- (b) ddsperf ping/pong at 1 kHz ------------------------------------------------------------
ddsperf_note=""
rm -f "$out"/ddsperf-ping-*.txt
if command -v ddsperf >/dev/null 2>&1; then
  export CYCLONEDDS_URI="file://$root/deploy/dds/cyclonedds-loopback.xml"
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
  unset CYCLONEDDS_URI
else
  ddsperf_note="ddsperf not installed (package cyclonedds-tools): skipped"
fi

# --- the table ---------------------------------------------------------------------------------
"$py" - "$out" "$dur" "$cyclic_note" "$ddsperf_note" <<'PY'
import json, os, re, statistics, sys
out, dur, cyc_note, dp_note = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4]

def stats(side, tag):
    try:
        with open(os.path.join(out, "%s-%s.json" % (side, tag))) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

def cyclictest(tag):
    """p50/p99 from the histogram (1 us buckets, overflows above), min/avg/max from the summary."""
    path = os.path.join(out, "cyclictest-%s.txt" % tag)
    if not os.path.exists(path):
        return None
    hist, r = {}, {}
    for line in open(path, errors="replace"):
        m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
        if m:
            hist[int(m.group(1))] = hist.get(int(m.group(1)), 0) + int(m.group(2))
            continue
        m = re.match(r"^# (Min|Avg|Max) Latencies:\s+(\d+)", line)
        if m:
            r[m.group(1).lower()] = float(m.group(2))
        m = re.match(r"^# Histogram Overflows:\s+(\d+)", line)
        if m:
            r["overflows"] = int(m.group(1))
    total = sum(hist.values()) + r.get("overflows", 0)
    if total == 0:
        return None
    def pct(p):
        need, acc = p / 100.0 * total, 0
        for us in sorted(hist):
            acc += hist[us]
            if acc >= need:
                return float(us)
        return float("inf")  # in the overflow bucket (> histogram range)
    r.update(p50=pct(50), p99=pct(99), count=total)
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

def fmt(v, nd=1):
    if v is None:
        return "-"
    if v == float("inf"):
        return "> 2000"
    return ("%." + str(nd) + "f") % v

rows = []
def row(metric, m, s, ref, nd=1):
    vals = [v for v in (m, s) if v is not None]
    ours = max(vals) if vals else None
    ratio = "-" if ours is None or ref in (None, 0) or ref == float("inf") else "%.2f" % (ours / ref)
    rows.append((metric, fmt(m, nd), fmt(s, nd), fmt(ref, nd), ratio))

for tag, rate, period in (("1k", 1000, 1000), ("10k", 10000, 100)):
    ms, ss = stats("master", tag), stats("slave", tag)
    ct = cyclictest(tag)
    g = lambda st, k: st["wakeup_latency"][k] if st else None
    row("%s: wakeup latency p50 [us]" % tag, g(ms, "p50_us"), g(ss, "p50_us"), ct and ct["p50"])
    row("%s: wakeup latency p99 [us]" % tag, g(ms, "p99_us"), g(ss, "p99_us"), ct and ct["p99"])
    row("%s: wakeup latency max [us]" % tag, g(ms, "max_us"), g(ss, "max_us"), ct and ct["max"])
    row("%s: overruns" % tag, ms and ms["overruns"], ss and ss["overruns"], None, 0)
    rate_of = lambda st: st["cycles"] / dur if st else None
    row("%s: achieved rate [Hz] (cycles/%g s)" % (tag, dur), rate_of(ms), rate_of(ss),
        float(rate), 1)
    row("%s: compute time p99 [us]" % tag, ms and ms["compute_time"]["p99_us"],
        ss and ss["compute_time"]["p99_us"], None)
overflow = False
dps = {}
for tag in ("1k", "10k"):
    ms, ss = stats("master", tag), stats("slave", tag)
    rt = lambda st, k: st["round_trip"][k] if st and st["round_trip"]["count"] else None
    for st in (ms, ss):
        if st and st["round_trip"]["count"] and st["round_trip"]["p50_us"] >= 20000:
            overflow = True
    ref = dps[tag] = ddsperf(tag)
    row("%s: round trip p50 [us]" % tag, rt(ms, "p50_us"), rt(ss, "p50_us"), ref and ref["p50"])
    row("%s: round trip p99 [us]" % tag, rt(ms, "p99_us"), rt(ss, "p99_us"), ref and ref["p99"])
    row("%s: round trip max [us]" % tag, rt(ms, "max_us"), rt(ss, "max_us"), ref and ref["max"])
    row("%s: lost samples" % tag, ms and ms["lost"], ss and ss["lost"], None, 0)

lines = ["| metric | ours: master | ours: slave | reference | ours/ref |",
         "|---|---|---|---|---|"]
lines += ["| %s | %s | %s | %s | %s |" % r for r in rows]
notes = [
    "ours/ref uses the worse of master and slave.",
    "References: wakeup latency = cyclictest -q -m -p 80 -t1 -h 2000, -i 1000 -l %d (1k) and "
    "-i 100 -l %d (10k), p50/p99 from its 1 us histogram; round trip = ddsperf -u -T KS ping 1kHz "
    "(10kHz) "
    "size 600 / pong (best effort like our topics, 600-byte keyed samples; our StateSample is "
    "~580 bytes), reported values doubled (ddsperf prints half the round trip), p50/p99 = median "
    "of its 1 s windows, max = overall." % (dur * 1000, dur * 10000),
    "Ours: SCHED_FIFO 80 loop (if permitted), simulated drives, %g s per rate; round trip is "
    "NTP-style (the peer's hold time removed)." % dur,
]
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
for tag in ("1k", "10k"):
    ct = cyclictest(tag)
    if ct:
        notes.append("cyclictest %s: %d samples, avg %.0f us, histogram overflows %d."
                     % (tag, ct["count"], ct.get("avg", float("nan")), ct.get("overflows", 0)))
text = "\n".join(lines) + "\n\n" + "\n".join("- " + n for n in notes) + "\n"
with open(os.path.join(out, "timing.md"), "w") as f:
    f.write(text)
print()
print(text)
print("written to %s/timing.md (raw outputs beside it)" % out)
PY
