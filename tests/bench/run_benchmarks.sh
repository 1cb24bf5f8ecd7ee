#!/usr/bin/env bash
# Runs the hapnet benchmarks and compares the offline analyzer with the numpy reference.
#
# Usage (from the repository root):  tests/bench/run_benchmarks.sh [BUILD_DIR]
#   BUILD_DIR  a configured and built tree (default: build), e.g. after
#              cmake -S . -B build -G Ninja && cmake --build build -j2
# Environment:
#   HAPNET_BENCH_MIN_TIME     --benchmark_min_time of the micro-benchmarks, seconds (default 0.2)
#   HAPNET_BENCH_REPETITIONS  repetitions of every benchmark; the summary gives the median and
#                             the range (default 3: a shared VM drifts by 10-40 % in minutes)
#   HAPNET_BENCH_OFFLINE_RUNS runs of each offline tool, alternating (default 3)
#   PYTHON                    interpreter of numpy_offline.py (default /usr/bin/python3)
#
# Prints the machine, the Google Benchmark tables, a summary of the key numbers, then the offline
# analyzer (hapnet-analyzer offline) against tests/bench/numpy_offline.py on a recording of every
# cycle of deploy/scenarios/paper.yaml (230 000 rows). Takes about a minute on 2 cores.
set -euo pipefail

build_arg=${1:-build}
min_time=${HAPNET_BENCH_MIN_TIME:-0.2}
repetitions=${HAPNET_BENCH_REPETITIONS:-3}
offline_runs=${HAPNET_BENCH_OFFLINE_RUNS:-3}
python=${PYTHON:-/usr/bin/python3}

if [[ ! -d $build_arg ]]; then
  echo "run_benchmarks.sh: build directory '$build_arg' not found (run from the repository root," \
       "or pass the build directory)" >&2
  exit 2
fi
build=$(cd "$build_arg" && pwd)
bin=$build/bin
# Everything else is relative to the repository root (this script is in tests/bench/).
cd "$(dirname "${BASH_SOURCE[0]}")/../.."


for exe in bench_control bench_modal bench_sim bench_dashboard bench_analyzer hapnet-sim hapnet-analyzer; do
  if [[ ! -x $bin/$exe ]]; then
    echo "run_benchmarks.sh: $bin/$exe missing; build with HAPNET_BUILD_BENCHMARKS=ON" \
         "(cmake --build $build_arg --target benchmarks)" >&2
    exit 2
  fi
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/hapnet-bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

now() { date +%s.%N; }

# --- machine -------------------------------------------------------------------------------
cpu=$(grep -m1 '^model name' /proc/cpuinfo | sed 's/^[^:]*: *//' || true)
build_type=$(sed -n 's/^CMAKE_BUILD_TYPE:STRING=//p' "$build/CMakeCache.txt" 2>/dev/null || true)
compiler=$(sed -n 's/^CMAKE_CXX_COMPILER:FILEPATH=//p' "$build/CMakeCache.txt" 2>/dev/null || true)
compiler_version=$("${compiler:-c++}" --version 2>/dev/null | head -n1 || true)
libbenchmark=$(dpkg-query -W -f='${Version}' libbenchmark-dev 2>/dev/null || echo unknown)
numpy_version=$("$python" -c 'import numpy; print(numpy.__version__)' 2>/dev/null || echo missing)
echo "machine: $(nproc) cores, ${cpu:-unknown CPU}, $(uname -sr)"
echo "build:   $build (${build_type:-?}), ${compiler_version:-unknown compiler}," \
     "libbenchmark $libbenchmark, numpy $numpy_version"
echo "load:    $(cut -d' ' -f1-3 /proc/loadavg) (1/5/15 min) at $(date -u +%Y-%m-%dT%H:%M:%SZ)"
echo

# --- micro-benchmarks and whole simulation ---------------------------------------------------
run_bench() {
  local name=$1
  shift
  echo "== $name"
  "$bin/$name" --benchmark_out="$tmp/$name.json" --benchmark_out_format=json \
    --benchmark_repetitions="$repetitions" --benchmark_display_aggregates_only=true "$@"
  echo
}
run_bench bench_control --benchmark_min_time="$min_time"
run_bench bench_modal --benchmark_min_time="$min_time"
# The whole 23 s scenario once per case (fixed iterations; the 1 s variants are for bench_smoke).
run_bench bench_sim '--benchmark_filter=^(BM_Sim/paper(_recording)?/|BM_ReadRecording)'
# The live analyzer's work per paired cycle, and the dashboard's.
run_bench bench_dashboard --benchmark_min_time="$min_time"
run_bench bench_analyzer --benchmark_min_time="$min_time"

echo "== summary (median of $repetitions repetitions, [min - max])"
"$python" - "$tmp" <<'EOF'
import json, sys
runs = {}     # run_name -> list of per-repetition results
for name in ('bench_control', 'bench_modal', 'bench_sim', 'bench_dashboard', 'bench_analyzer'):
    with open(f'{sys.argv[1]}/{name}.json') as f:
        for b in json.load(f)['benchmarks']:
            if b.get('run_type', 'iteration') == 'iteration':
                runs.setdefault(b['run_name'], []).append(b)
scale = {'ns': 1.0, 'us': 1e3, 'ms': 1e6, 's': 1e9}
def values(name, key):
    if key == 'ns':
        return sorted(b['real_time'] * scale[b['time_unit']] for b in runs[name])
    return sorted(b[key] for b in runs[name])
def median(v):
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])
def fmt(name, key='ns', unit='ns', digits=0):
    v = values(name, key)
    return f'{median(v):.{digits}f}{" " + unit if unit else ""}  [{v[0]:.{digits}f} - {v[-1]:.{digits}f}]'
rows = [
    ('control cycle, both sides, N=5', fmt('BM_ControlCycle/5')),
    ('control cycle, both sides, N=16', fmt('BM_ControlCycle/16')),
    ('lockstep Step(), paper, free motion', fmt('BM_LockstepStep/start_ms:0')),
    ('lockstep Step(), paper, grasped ball', fmt('BM_LockstepStep/start_ms:12500')),
    ('DFS+THD+content rates, one side, N=5', fmt('BM_ModalAnalyze/N:5', unit='ns/sample', digits=1)),
    ('DFS+THD+content rates, one side, N=16', fmt('BM_ModalAnalyze/N:16', unit='ns/sample', digits=1)),
    ('DFS Forward() only, N=5', fmt('BM_DfsForward/N:5', digits=1)),
    ('DFS Forward() only, N=16', fmt('BM_DfsForward/N:16', digits=1)),
    ('live analyzer per pair: modes only', fmt('BM_AnalyzerPair/what:0')),
    ('live analyzer per pair: + recording', fmt('BM_AnalyzerPair/what:1')),
    ('live analyzer per pair: + dashboard', fmt('BM_AnalyzerPair/what:4')),
    ('live analyzer per pair: all (demo)', fmt('BM_AnalyzerPair/what:7')),
    ('recording row, N=5 (27 values)', fmt('BM_RecordingRow')),
    ('one value %.10g: FormatG10', fmt('BM_FormatNumber/fast:1', digits=1)),
    ('one value %.10g: std::to_chars', fmt('BM_FormatNumber/fast:0', digits=1)),
    ('dashboard: a pair and two node samples', fmt('BM_FeedPairAndNode')),
    ('dashboard: an event (200 listed) and its frame', fmt('BM_Event', unit='ns')),
]
for case, label in (('BM_Sim/paper/iterations:1/manual_time', 'no recording'),
                    ('BM_Sim/paper_recording/iterations:1/manual_time', 'recording every cycle')):
    rows.append((f'paper.yaml 23 s, {label}',
                 'real-time factor ' + fmt(case, 'realtime_factor', unit='', digits=1)
                 + f"  ({median(values(case, 'ns')) / 1e6:.0f} ms wall)"))
mbs = [x / 1e6 for x in values('BM_ReadRecording/paper_5s', 'bytes_per_second')]
rows.append(('CSV read alone (RecordingReader), paper.yaml',
             f'{median(mbs):.0f} MB/s  [{mbs[0]:.0f} - {mbs[-1]:.0f}]'))
width = max(len(r[0]) for r in rows)
for what, value in rows:
    print(f'  {what:<{width}}  {value}')
EOF
echo

# --- offline analyzer: C++ against numpy -----------------------------------------------------
echo "== offline analyzer vs numpy (paper.yaml, every cycle recorded)"
"$bin/hapnet-sim" -q -s deploy/scenarios/paper.yaml -o "$tmp/rec.csv" 2>"$tmp/sim.err"
sed 's/^/  /' "$tmp/sim.err"
echo "  recording: $(($(grep -vc '^#' "$tmp/rec.csv") - 1)) rows, $(du -h "$tmp/rec.csv" | cut -f1)"

# Both tools alternately, so a drift of the machine's speed affects both alike; medians reported.
cpp_s=() cpp_wall=() np_s=() np_wall=() np_compute=()
cpp_rows='' np_rows=''
for ((run = 1; run <= offline_runs; ++run)); do
  t0=$(now)
  "$bin/hapnet-analyzer" offline -i "$tmp/rec.csv" -o "$tmp/modes.csv" >"$tmp/cpp.out" 2>"$tmp/cpp.err"
  t1=$(now)
  # "hapnet-analyzer: R rows, N = 5, S s (V rows/s) -> FILE"
  line=$(grep -m1 '^hapnet-analyzer: [0-9]* rows, N = ' "$tmp/cpp.err" || true)
  if [[ -z $line ]]; then
    echo "run_benchmarks.sh: unexpected hapnet-analyzer output:" >&2
    cat "$tmp/cpp.out" "$tmp/cpp.err" >&2
    exit 1
  fi
  cpp_rows=$(sed -E 's/^hapnet-analyzer: ([0-9]+) rows.*/\1/' <<<"$line")
  cpp_s+=("$(sed -E 's/.*, ([0-9.eE+-]+) s \(.*/\1/' <<<"$line")")
  cpp_wall+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')")

  t0=$(now)
  "$python" tests/bench/numpy_offline.py --input "$tmp/rec.csv" --output "$tmp/modes-np.csv" \
    >"$tmp/np.out"
  t1=$(now)
  # "numpy_offline: rows=R seconds=S rows_per_s=V compute_s=C"
  line=$(grep -m1 '^numpy_offline: rows=' "$tmp/np.out" || true)
  if [[ -z $line ]]; then
    echo "run_benchmarks.sh: unexpected numpy_offline.py output:" >&2
    cat "$tmp/np.out" >&2
    exit 1
  fi
  np_rows=$(sed -E 's/.* rows=([0-9]+).*/\1/' <<<"$line")
  np_s+=("$(sed -E 's/.* seconds=([0-9.eE+-]+).*/\1/' <<<"$line")")
  np_compute+=("$(sed -E 's/.* compute_s=([0-9.eE+-]+).*/\1/' <<<"$line")")
  np_wall+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')")
done

if [[ $cpp_rows != "$np_rows" ]]; then
  echo "run_benchmarks.sh: row counts differ: hapnet-analyzer $cpp_rows, numpy $np_rows" >&2
  exit 1
fi

median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END {
  printf "%.3f", (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
range() { printf '%s\n' "$@" | sort -g | awk 'NR == 1 { lo = $1 } { hi = $1 } END {
  printf "%.3f - %.3f", lo, hi }'; }
row() {  # tool rows seconds...
  local tool=$1 rows=$2
  shift 2
  awk -v t="$tool" -v r="$rows" -v s="$(median "$@")" -v range="$(range "$@")" \
    'BEGIN { printf "  %-44s %8d %9.3f %12.0f   [%s s]\n", t, r, s, r / s, range }'
}
echo "  median of $offline_runs alternating runs, [min - max]:"
printf '  %-44s %8s %9s %12s\n' tool rows seconds rows/s
row "hapnet-analyzer offline (read+compute+write)" "$cpp_rows" "${cpp_s[@]}"
row "  same, process wall time" "$cpp_rows" "${cpp_wall[@]}"
row "numpy_offline.py (read+compute+write)" "$np_rows" "${np_s[@]}"
row "  same, process wall time (with startup)" "$np_rows" "${np_wall[@]}"
row "  numpy compute only (for context)" "$np_rows" "${np_compute[@]}"
awk -v c="$(median "${cpp_s[@]}")" -v n="$(median "${np_s[@]}")" \
    -v cw="$(median "${cpp_wall[@]}")" -v nw="$(median "${np_wall[@]}")" 'BEGIN {
  printf "  ratio C++/numpy in rows/s, end to end: %.1fx (own timers), %.1fx (process wall)\n",
         n / c, nw / cw }'

# --- pandas' CSV reader on the same file (read only), against hapnet's whole run -------------
mb=$(awk -v b="$(stat -c %s "$tmp/rec.csv")" 'BEGIN { printf "%.1f", b / 1e6 }')
pd_s=()
for ((run = 1; run <= offline_runs; ++run)); do
  pd=$("$python" - "$tmp/rec.csv" <<'PY' 2>/dev/null || true
import sys, time
try:
    import pandas
except ImportError:
    sys.exit(0)
t0 = time.perf_counter()
frame = pandas.read_csv(sys.argv[1], comment="#")
print("%.4f %d" % (time.perf_counter() - t0, len(frame)))
PY
)
  [[ -n $pd ]] && pd_s+=("${pd%% *}")
done
if ((${#pd_s[@]})); then
  row "pandas.read_csv (read only, C engine)" "$cpp_rows" "${pd_s[@]}"
  awk -v c="$(median "${cpp_s[@]}")" -v p="$(median "${pd_s[@]}")" -v mb="$mb" 'BEGIN {
    printf "  %s MB: hapnet whole run %.0f MB/s, pandas read alone %.0f MB/s (%.1fx)\n",
           mb, mb / c, mb / p, p / c }'
else
  echo "  pandas: not installed (apt install python3-pandas), no comparison"
fi
