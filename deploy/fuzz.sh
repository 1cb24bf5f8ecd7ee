#!/usr/bin/env bash
# Fuzzes hapnet's inputs with libFuzzer (clang, -fsanitize=fuzzer,address,undefined): the
# recording CSV reader, every YAML reader, the CAN input (cannelloni datagrams through every
# CANopen/CiA 402 decoder, the virtual drives and CanDrive's receive handling), the cannelloni
# parser alone, and the node's acceptance of arbitrary StateSamples. Seed corpora come from the
# shipped files. Prints one line per harness (runs, time, crashes) and writes OUT/fuzz.md.
# Exit code 1 if any harness found a crash, a leak or a hang (> 1 s per input).
# Usage: deploy/fuzz.sh [--runs N] [--max-time S] [--out DIR] [--only HARNESS] [--jobs J]
#   default 1000000 runs of each harness, each stopped after S seconds if it is not done by then
#   (default: no limit), results in out/fuzz; --only runs one harness (e.g. fuzz_yaml_configs);
#   --jobs runs J processes per harness on one corpus, N/J inputs each (default 1)
# AddressSanitizer keeps no allocation stacks (malloc_context_size=0): that makes the YAML
# harness, which allocates in yaml-cpp all the time, 1.5 times faster. Leaks and errors are still
# found; run an artifact again (build-fuzz/bin/HARNESS ARTIFACT) for the full report.
# Environment: BUILD_FUZZ (default build-fuzz).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
runs=1000000
max_time=0
out=out/fuzz
only=""
jobs=1
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --max-time) max_time="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    *) echo "fuzz.sh: unknown option $1"; exit 2 ;;
  esac
done
bash deploy/setup-deps.sh >/dev/null
build="${BUILD_FUZZ:-build-fuzz}"
harnesses=(fuzz_recording_csv fuzz_yaml_configs fuzz_can fuzz_cannelloni fuzz_state_sample
  fuzz_telemetry_batch)
if [ ! -f "$build/build.ninja" ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DHAPNET_FUZZ=ON -DHAPNET_BUILD_TESTS=OFF -DHAPNET_BUILD_BENCHMARKS=OFF \
    -DHAPNET_PYTHON=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
if [ -n "$only" ]; then
  case " ${harnesses[*]} " in
    *" $only "*) harnesses=("$only") ;;
    *) echo "fuzz.sh: no harness $only (one of: ${harnesses[*]})"; exit 2 ;;
  esac
fi
cmake --build "$build" --target "${harnesses[@]}" >/dev/null

# --- seed corpora from the shipped files -----------------------------------------------------
seeds="$out/seeds"
rm -rf "$seeds"
mkdir -p "$seeds"/{csv,yaml,can,state,telemetry}
/usr/bin/python3 - "$root" "$seeds" <<'PY'
import os, struct, sys
root, seeds = sys.argv[1], sys.argv[2]
# YAML: every shipped config and scenario, and node configs with an absolute base: (the fuzzed
# file does not sit beside the shipped ones).
n = 0
for d in ("deploy/config", "deploy/scenarios", "deploy/two-host", "tests/integration/config"):
    for f in sorted(os.listdir(os.path.join(root, d))):
        if f.endswith(".yaml"):
            text = open(os.path.join(root, d, f), "rb").read()
            text = text.replace(b"../", (os.path.join(root, d) + "/../").encode())
            open(os.path.join(seeds, "yaml", "%02d-%s" % (n, f)), "wb").write(text)
            n += 1
for side in ("master", "slave"):
    for extra in ("rate_hz: 2000\n", "limits: {travel_min_m: -0.01, travel_max_m: 0.01}\n",
                  "control: {delay_compensation: tdpa}\n"):
        open(os.path.join(seeds, "yaml", "base-%s-%d.yaml" % (side, n)), "w").write(
            "base: %s/deploy/config/%s.yaml\n%s" % (root, side, extra))
        n += 1
# CSV: a short recording as the analyzer writes it, and its header variants.
hdr = ["t"] + ["%s_%s%d" % (s, q, k) for q in "xf" for s in "ms" for k in range(1, 4)]
rows = ["# angles_deg: 0,120,240", "# generator: hapnet-analyzer live", ",".join(hdr + ["phase"])]
for i in range(20):
    rows.append(",".join(["%.4f" % (i * 1e-3)] + ["%.6f" % (0.001 * i * (j + 1)) for j in range(12)]
                         + ["grasp" if i > 10 else "free"]))
open(os.path.join(seeds, "csv", "recording.csv"), "w").write("\n".join(rows) + "\n")
open(os.path.join(seeds, "csv", "header-only.csv"), "w").write("\n".join(rows[:3]) + "\n")
# CAN: cannelloni datagrams with the frames a CiA 402 bus carries.
def frame(can_id, data, fd=False, flags=0):
    b = struct.pack(">I", can_id) + bytes([len(data) | (0x80 if fd else 0)])
    if fd:
        b += bytes([flags])
    return b + bytes(data)
def datagram(frames, seq=0):
    return bytes([2, 0, seq]) + struct.pack(">H", len(frames)) + b"".join(frames)
boot = [frame(0x701, [0]), frame(0x581, [0x60, 0x60, 0x60, 0, 0, 0, 0, 0])]
cycle = [frame(0x181 + i, [0x37, 0x06, 0x10, 0x27, 0, 0, 0x64, 0]) for i in range(3)]
emcy = [frame(0x082, [0x10, 0x23, 0x01, 0, 0, 0, 0, 0]), frame(0x702, [5])]
fd = [frame(0x183, [0x37, 0x06] + [0] * 10, fd=True, flags=3)]
for name, frames in (("boot", boot), ("cycle", cycle), ("emcy", emcy), ("fd", fd),
                     ("empty", [])):
    open(os.path.join(seeds, "can", name), "wb").write(datagram(frames, 7))
# StateSamples: zeros (a sample of nobody), and one plausible slave sample (side 1, 5 axes).
open(os.path.join(seeds, "state", "zeros"), "wb").write(bytes(2 * 700))
s = bytearray(700)
s[0], s[1], s[2], s[3] = 1, 5, 255, 2
open(os.path.join(seeds, "state", "slave"), "wb").write(bytes(s) * 3)
# Telemetry batches: a valid slave batch of 2 records of 5 axes (40 values), and zeros.
t = bytearray([1, 5, 2, 20]) + bytearray(2 * 64)  # hapnet_msg_TelemetryRecord: 64 bytes
t[4] = 1        # record 1: sequence 1 (its first field)
t[4 + 64] = 2   # record 2: sequence 2
t += bytes(40 * 8)
open(os.path.join(seeds, "telemetry", "slave"), "wb").write(bytes(t))
open(os.path.join(seeds, "telemetry", "zeros"), "wb").write(bytes(600))
PY
seed_of() {
  case "$1" in
    fuzz_recording_csv) echo csv ;; fuzz_yaml_configs) echo yaml ;;
    fuzz_can|fuzz_cannelloni) echo can ;; fuzz_state_sample) echo state ;;
    fuzz_telemetry_batch) echo telemetry ;;
  esac
}

# --- runs --------------------------------------------------------------------------------------
status=0
{
  echo "| harness | runs | time [s] | exec/s | corpus | result |"
  echo "|---|---|---|---|---|---|"
} >"$out/fuzz.md"
for h in "${harnesses[@]}"; do
  corpus="$out/corpus/$h"
  mkdir -p "$corpus" "$out/artifacts/$h"
  # --jobs N: N processes share the corpus folder (libFuzzer reloads it every second), each
  # running its share of the inputs; the figures are their sums.
  rm -f "$out/$h".log "$out/$h".*.log
  per_job=$(( (runs + jobs - 1) / jobs ))
  pids=()
  for j in $(seq 1 "$jobs"); do
    log="$out/$h.log"
    [ "$jobs" -gt 1 ] && log="$out/$h.$j.log"
    ASAN_OPTIONS=detect_leaks=1:malloc_context_size=0 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      "$build/bin/$h" -runs="$per_job" -max_total_time="$max_time" -timeout=1 \
      -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1 \
      -artifact_prefix="$out/artifacts/$h/" "$corpus" "$seeds/$(seed_of "$h")" >"$log" 2>&1 &
    pids+=($!)
  done
  rc=0
  for pid in "${pids[@]}"; do
    wait "$pid" || rc=$?
  done
  done_runs=0
  secs=0
  complete=1
  for log in "$out/$h".log "$out/$h".*.log; do
    [ -f "$log" ] || continue
    done_line=$(grep -E "^Done [0-9]+ runs in [0-9]+ second" "$log" | tail -1 || true)
    if [ -z "$done_line" ]; then complete=0; continue; fi
    done_runs=$((done_runs + $(echo "$done_line" | awk '{print $2}')))
    s=$(echo "$done_line" | awk '{print $5}')
    [ "$s" -gt "$secs" ] && secs=$s
  done
  units=$(find "$corpus" -type f | wc -l)
  result="ok: 0 crashes, 0 leaks, 0 hangs"
  if [ "$rc" -ne 0 ] || [ "$complete" -eq 0 ] || [ "$done_runs" -eq 0 ]; then
    result="FAIL (exit $rc; see $out/$h*.log and $out/artifacts/$h/)"
    status=1
  fi
  eps="-"
  if [ "$secs" -gt 0 ]; then eps=$((done_runs / secs)); fi
  line="| $h | $done_runs | $secs | $eps | $units files | $result |"
  echo "$line" >>"$out/fuzz.md"
  echo "$line"
done
echo "written to $out/fuzz.md"
exit "$status"
