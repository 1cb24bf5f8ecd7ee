#!/usr/bin/env bash
# Installs missing dependencies, builds with warnings as errors, and runs the test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/build.sh
cd build
# A test that fails is run once more before it counts as failed: the multi-process tests measure
# real timing, and this class of shared VM sometimes stalls a vCPU for 10-30 ms. A real
# regression fails both times; the first failure's output stays in the log.
ctest --output-on-failure --timeout 300 --repeat until-pass:2 "$@"
