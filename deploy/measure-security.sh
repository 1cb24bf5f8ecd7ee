#!/usr/bin/env bash
# Measures what DDS Security costs in round trip, in one run: master and slave exchange their
# 580-byte state samples at 1 kHz (standalone latency runs: no coupling, no motion) over Cyclone
# DDS on loopback, alternately without and with DDS Security (authenticated, signed and
# encrypted), REPEAT times each, interleaved so that the VM's drift hits both alike. Prints a
# table of round-trip percentiles and the secured/unsecured ratios, and writes it to
# OUT/security-cost.md. Takes about 2 * REPEAT * (SECONDS + 3) s.
# Usage: deploy/measure-security.sh [out dir]        (default out/security)
# Environment: BUILD (build), HAPNET_DOMAIN (default 171), HAPNET_SECURITY_S (default 10 s per
# run), HAPNET_SECURITY_REPEAT (default 3).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/security}"
bin="${BUILD:-build}/bin"
domain="${HAPNET_DOMAIN:-171}"
prefix="hapnet_seccost_$$_"
dur="${HAPNET_SECURITY_S:-10}"
repeat="${HAPNET_SECURITY_REPEAT:-3}"
mkdir -p "$out"
for exe in hapnet-master hapnet-slave; do
  [ -x "$bin/$exe" ] || { echo "measure-security: $bin/$exe not built (deploy/build.sh)"; exit 2; }
done
rm -rf "$out/credentials"
bash deploy/security/make-credentials.sh --out "$out/credentials" --prefix "$prefix" \
  --domains "$domain" >/dev/null

# shellcheck source=deploy/node-pair.sh
source deploy/node-pair.sh

run() {  # tag extra-args...
  local tag=$1
  shift
  run_pair "$tag" "$dur" --domain "$domain" --topic-prefix "$prefix" --standalone --rate 1000 \
    --duration "$dur" --no-realtime -q "$@"
}

for i in $(seq "$repeat"); do
  echo "== run $i of $repeat: without DDS Security, $dur s"
  run "plain-$i" --no-security
  echo "== run $i of $repeat: with DDS Security, $dur s"
  run "secure-$i" --security-dir "$out/credentials"
done

/usr/bin/python3 - "$out" "$repeat" <<'PY'
import json, statistics, sys
out, repeat = sys.argv[1], int(sys.argv[2])
rows = {}
for mode in ("plain", "secure"):
    vals = {"p50_us": [], "p90_us": [], "p99_us": [], "count": [], "compute_p50_us": []}
    for i in range(1, repeat + 1):
        for side in ("master", "slave"):
            st = json.load(open("%s/%s-%s-%d.json" % (out, side, mode, i)))
            assert st["security"] == (mode == "secure"), "%s run %d: security flag" % (mode, i)
            rt = st["round_trip"]
            for k in ("p50_us", "p90_us", "p99_us", "count"):
                vals[k].append(rt[k])
            vals["compute_p50_us"].append(st["compute_time"]["p50_us"])
    rows[mode] = {k: statistics.median(v) for k, v in vals.items()}
p, s = rows["plain"], rows["secure"]
lines = ["| round trip, 580 B at 1 kHz, loopback | without security | with security | ratio |",
         "|---|---|---|---|"]
for k, label in (("p50_us", "p50 [us]"), ("p90_us", "p90 [us]"), ("p99_us", "p99 [us]")):
    lines.append("| %s | %.0f | %.0f | %.2f |" % (label, p[k], s[k], s[k] / p[k]))
lines.append("| loop compute time p50 [us] | %.0f | %.0f | %.2f |"
             % (p["compute_p50_us"], s["compute_p50_us"], s["compute_p50_us"] / p["compute_p50_us"]))
lines.append("")
lines.append("Medians over %d runs x 2 nodes each; %d-%d round trips per node and run."
             % (repeat, min(p["count"], s["count"]), max(p["count"], s["count"])))
text = "\n".join(lines)
print(text)
open(out + "/security-cost.md", "w").write(text + "\n")
PY
echo "measure-security: written to $out/security-cost.md"
