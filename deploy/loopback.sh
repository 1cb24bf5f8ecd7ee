#!/usr/bin/env bash
# Runs master, slave and analyzer as three processes over Cyclone DDS on this machine (loopback),
# with simulated drives, for one pass of the scenario; then stops them cleanly and analyses the
# recording (summary table and figures).
# Usage: deploy/loopback.sh [output dir] [extra node options, e.g. --rate 2000]
# Environment: HAPNET_DOMAIN (default 42), HAPNET_PREFIX (default hapnet_demo_), BUILD (build),
# HAPNET_SECURE=1: DDS Security on for all three, with fresh credentials in <output dir>/credentials.
# HAPNET_HTTP: the live dashboard's address (default 127.0.0.1:8080, any free port if that one is
# taken; "off": none); HAPNET_DASHBOARD_LINGER_S: keep it up this long after the run (default 0).
# HAPNET_DEADBAND=1: the nodes run deploy/config/{master,slave}-deadband.yaml (link.deadband on,
# docs/deadband.md); the demo then prints the samples each node sent and received a second.
# HAPNET_MODAL=grasp-soft|manipulation-stiff: the nodes run deploy/config/{master,slave}-<that>.yaml
# (control.modal_space, docs/control.md); the summary's per-mode table shows what it changes.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/loopback}"
shift || true
bin="${BUILD:-build}/bin"
domain="${HAPNET_DOMAIN:-42}"
prefix="${HAPNET_PREFIX:-hapnet_demo_}"
mkdir -p "$out"
common=(--domain "$domain" --topic-prefix "$prefix")
if [ "${HAPNET_SECURE:-0}" = 1 ]; then
  bash deploy/security/make-credentials.sh --out "$out/credentials" --prefix "$prefix" \
    --domains "$domain" --force >/dev/null
  common+=(--security-dir "$out/credentials")
  echo "== DDS Security on: credentials in $out/credentials"
fi
configs=(deploy/config/master.yaml deploy/config/slave.yaml)
if [ "${HAPNET_DEADBAND:-0}" = 1 ]; then
  configs=(deploy/config/master-deadband.yaml deploy/config/slave-deadband.yaml)
  echo "== deadband coding on: ${configs[*]}"
fi
if [ -n "${HAPNET_MODAL:-}" ]; then
  if [ "${HAPNET_DEADBAND:-0}" = 1 ]; then
    echo "HAPNET_MODAL and HAPNET_DEADBAND: one at a time (each picks the node configs)" >&2
    exit 2
  fi
  configs=("deploy/config/master-$HAPNET_MODAL.yaml" "deploy/config/slave-$HAPNET_MODAL.yaml")
  for c in "${configs[@]}"; do
    [ -f "$c" ] || { echo "HAPNET_MODAL=$HAPNET_MODAL: no $c" >&2; exit 2; }
  done
  echo "== control in the modal space: ${configs[*]}"
fi
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

http="${HAPNET_HTTP:-127.0.0.1:8080}"
start_analyzer() {
  local dash=()
  [ "$1" = off ] || dash=(--http "$1")
  "$bin/hapnet-analyzer" live -c deploy/config/analyzer.yaml "${common[@]}" "${dash[@]}" \
    --recording "$out/recording.csv" >"$out/analyzer.log" 2>&1 &
  analyzer=$!
}
start_analyzer "$http"
if [ "$http" != off ]; then
  for _ in $(seq 50); do
    grep -q "dashboard at" "$out/analyzer.log" 2>/dev/null && break
    if ! kill -0 "$analyzer" 2>/dev/null; then
      grep -q "cannot listen" "$out/analyzer.log" && { start_analyzer "${http%:*}:0"; continue; }
      cat "$out/analyzer.log"; exit 1
    fi
    sleep 0.1
  done
  url=$(grep -o "dashboard at .*" "$out/analyzer.log" | cut -d' ' -f3)
  echo "== live dashboard: ${url:-(not up, see $out/analyzer.log)}  (open it now: the run takes about 25 s)"
fi
pids+=("$analyzer")
"$bin/hapnet-slave" -c "${configs[1]}" "${common[@]}" --stats-file "$out/slave-stats.json" \
  "$@" >"$out/slave.log" 2>&1 &
slave=$!; pids+=("$slave")
echo "== loopback: analyzer (pid $analyzer) and slave (pid $slave) started; running the master"
"$bin/hapnet-master" -c "${configs[0]}" "${common[@]}" \
  --stats-file "$out/master-stats.json" "$@" 2>&1 | tee "$out/master.log" | grep -E "coupled|SAFE|statistics|wakeup|compute|round trip|peer:|telemetry|error" || true
linger="${HAPNET_DASHBOARD_LINGER_S:-0}"
if [ "$http" != off ] && [ "$linger" != 0 ]; then
  echo "== master finished; the dashboard stays up for $linger s"
  sleep "$linger"
fi
echo "== master finished; stopping slave and analyzer"
kill -TERM "$slave" "$analyzer"
wait "$slave" || { echo "slave exited with $?"; exit 1; }
wait "$analyzer" || { echo "analyzer exited with $?"; exit 1; }
pids=()
grep -E "statistics|wakeup|round trip|peer:|telemetry|final" "$out/slave.log" || true
tail -n 3 "$out/analyzer.log"
# The telemetry path is lossless: every cycle of both nodes reached the recording (issue 25).
counts=$(grep -o "master samples [0-9]* (lost [0-9]*), slave samples [0-9]* (lost [0-9]*), telemetry batches [0-9]* / [0-9]*, dropped by the nodes [0-9]* / [0-9]*" "$out/analyzer.log" | tail -n 1)
read -r m_lost s_lost m_drop s_drop < <(echo "$counts" |
  sed -E 's/.*\(lost ([0-9]+)\).*\(lost ([0-9]+)\).*dropped by the nodes ([0-9]+) \/ ([0-9]+).*/\1 \2 \3 \4/')
if [ -z "$counts" ] || [ "$m_lost$s_lost$m_drop$s_drop" != 0000 ]; then
  echo "== the recording is NOT complete: ${counts:-no analyzer counters} (see $out/analyzer.log)"
  exit 1
fi
echo "== recording complete: every cycle of both nodes (lost 0 / 0, dropped by the nodes 0 / 0)"
# Samples on the control exchange, as each node counted them (all 10 000 a second without a
# deadband; the recording above has every cycle either way).
/usr/bin/python3 - "$out/master-stats.json" "$out/slave-stats.json" <<'PY'
import json, sys
for path in sys.argv[1:]:
    s = json.load(open(path))
    print("== %s: sent %.0f, received %.0f samples a second of %.0f cycles (deadband %s); "
          "control law: %s" % (s["side"], s["samples_sent_per_s"], s["samples_received_per_s"],
                               s["rate_hz"], s["deadband"], s.get("control_law", "?")))
PY
echo "== offline analysis of the live recording"
# The modes CSV comes from the recording, by the same per-sample code as live: writing its 46
# columns live as well would double the analyzer's CPU at 10 kHz (docs/nodes.md).
"$bin/hapnet-analyzer" offline -i "$out/recording.csv" -o "$out/modes.csv" --summary \
  --summary-file "$out/summary.md" --plot "$out/figures"
cat <<TXT

Done. Files in $out/:
  recording.csv                   written live by hapnet-analyzer from the nodes' telemetry
  modes.csv                       the DFS modes, THD and content rates of every recorded cycle
  summary.md                      per-phase table (also printed above)
  figures/fig6_bilateral.png, figures/fig7_indices.png
  master-stats.json, slave-stats.json, *.log   loop timing, round trip, loss, safe-state events
TXT
