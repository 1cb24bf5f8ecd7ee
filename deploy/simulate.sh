#!/usr/bin/env bash
# The paper experiment in the lockstep simulation (one process, 10 kHz), then its analysis:
# per-phase summary table, modes CSV, and Fig. 6 / Fig. 7 style figures.
# Usage: deploy/simulate.sh [scenario.yaml] [output dir]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scenario="${1:-deploy/scenarios/paper.yaml}"
out="${2:-out/sim}"
bash deploy/build.sh
mkdir -p "$out"
name="$(basename "$scenario" .yaml)"
echo "== hapnet-sim: $scenario"
build/bin/hapnet-sim --scenario "$scenario" --output "$out/$name.csv" --record-rate 1000
echo "== hapnet-analyzer offline"
build/bin/hapnet-analyzer offline --input "$out/$name.csv" --output "$out/$name-modes.csv" \
  --summary --plot "$out/figures"
cat <<TXT

Done. Files:
  recording (1 kHz):     $out/$name.csv
  modes, THD, content:   $out/$name-modes.csv
  summary (markdown):    $out/$name-modes.summary.md
  figures:               $out/figures/fig6_bilateral.png
                         $out/figures/fig7_indices.png
TXT
