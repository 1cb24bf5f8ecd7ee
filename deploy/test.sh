#!/usr/bin/env bash
# Installs missing dependencies, builds with warnings as errors, and runs the test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/build.sh
cd build
ctest --output-on-failure --timeout 300 "$@"
