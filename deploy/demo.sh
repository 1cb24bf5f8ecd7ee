#!/usr/bin/env bash
# The main job: install what is missing, build, then run hapnet-master, hapnet-slave and
# hapnet-analyzer as three processes over Cyclone DDS on this machine (loopback), with simulated
# drives, through the paper scenario; stop them cleanly; print the summary and write the figures.
# Usage: deploy/demo.sh [output dir]   (default out/demo)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/build.sh
bash deploy/loopback.sh "${1:-out/demo}"
