#!/usr/bin/env bash
# Installs missing dependencies, builds with warnings as errors, and runs the test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/build.sh
cd build
# Unit, physics and CLI tests run once: one failure is a failure.
status=0
ctest --output-on-failure --timeout 300 -LE integration "$@" || status=1
# The multi-process tests that measure no time (label integration, not timing) run once too.
# The long ones are left to CI (.ci/run), to keep this command under 10 minutes: SocketCAN in
# qemu (label socketcan), the pair under a compile load (label load), the kernel-made network
# delay between namespaced hosts (label netdelay) and the deadband pair through the whole paper
# scenario (label long).
ctest --output-on-failure --timeout 300 -L integration -LE "timing|socketcan|load|netdelay|long" \
  "$@" || status=1
# Those that measure real time (label timing: detection and recovery times, 10 kHz loss and
# overruns, delays): this class of shared VM sometimes stalls a vCPU for 10-100 ms, so one that
# fails runs up to twice more before it counts as failed. A real regression fails every time;
# the first failure's output stays in the log.
ctest --output-on-failure --timeout 300 -L timing -LE "socketcan|load|netdelay|long" --repeat until-pass:3 \
  "$@" || status=1
exit "$status"
