#!/usr/bin/env bash
# Sanitizer builds and runs, as CI does after the test command:
#  - AddressSanitizer + UndefinedBehaviorSanitizer (build-asan, -DHAPNET_SANITIZE=ON): the unit,
#    physics and CLI tests, and the multi-process tests whose bounds survive the sanitizer's
#    slowdown (retried once, as they measure timing). Left out: the tests that need 10 kHz
#    throughput end to end (loopback demo, 10 kHz pair, pair under load, the kill -9 recording:
#    the instrumented analyzer records a third of the rows; the watchdog and emulator tests:
#    the instrumented nodes overran half of their 10 kHz cycles on this VM), the two-host
#    namespaces and qemu;
#  - ThreadSanitizer (build-tsan, -DHAPNET_TSAN=ON): the node, queue, supervisor and cycle tests
#    (with real DDS in one process), and a master/slave pair as two processes over DDS for 6 s
#    at 1 kHz whose logs must hold no ThreadSanitizer report, with the reviewed suppressions of
#    deploy/sanitizers/tsan.supp (Cyclone DDS's uninstrumented library only).
# ASan with clang (as deploy/fuzz.sh): with the sanitizers it compiles hapnet 2.5 times faster
# than GCC (measured: the ASan build 201 s against 520 s on 2 cores), and CI has 30 minutes.
# TSan with GCC: clang's static TSan runtime defines operator new and delete itself, which the
# tests' allocation counter replaces (a duplicate definition at link time); the TSan build is
# 5 targets.
# Both without the Python module: an instrumented extension cannot load into python3.
# Any sanitizer report fails the test that printed it (halt_on_error / exitcode).
# Usage: deploy/sanitize.sh [asan|tsan|all]   (default all)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
what="${1:-all}"
bash deploy/setup-deps.sh >/dev/null
status=0
# The build's output only when it fails (its last 40 lines), then exit 1.
quiet_build() {
  local log
  log=$(mktemp)
  if ! cmake --build "$@" >"$log" 2>&1; then
    tail -40 "$log"
    echo "sanitize.sh: the build in $1 failed"
    rm -f "$log"
    exit 1
  fi
  rm -f "$log"
}
if [ "$what" = asan ] || [ "$what" = all ]; then
  echo "== AddressSanitizer + UndefinedBehaviorSanitizer (build-asan)"
  # -g1: line tables are all the reports need; full debug info only slows the build.
  cmake -S . -B build-asan -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DHAPNET_SANITIZE=ON \
    -DHAPNET_BUILD_BENCHMARKS=OFF -DHAPNET_PYTHON=OFF -DHAPNET_INTEROP=OFF >/dev/null
  quiet_build build-asan
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=0
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  # The two whole-scenario model-mediation sweeps (8 paper runs, 150 s under ASan) and the
  # deadband's three 50 ms paper runs (22 s) and the modal control's paper runs (12 s in the
  # release build) are left to the release build: the same cycle runs under ASan in the shorter
  # mmt, deadband and modal tests.
  (cd build-asan && ctest --output-on-failure --timeout 300 -LE "integration|socketcan|bench" \
    -E "^(DelayCompensation\.ModelMediation(TracksTheDelayedMasterAt50ms|StaysBoundedAt200ms)|DeadbandPaper\.WorksWithTheDelayCompensationAt50ms|ModalPaper.*\..*)$") ||
    status=1
  (cd build-asan && ctest --output-on-failure --timeout 300 --repeat until-pass:2 \
    -R "^(latency_run|dds_security|delay_compensation)$") ||
    status=1
  unset ASAN_OPTIONS UBSAN_OPTIONS
fi
if [ "$what" = tsan ] || [ "$what" = all ]; then
  echo "== ThreadSanitizer (build-tsan)"
  cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DHAPNET_TSAN=ON \
    -DHAPNET_BUILD_BENCHMARKS=OFF -DHAPNET_PYTHON=OFF -DHAPNET_INTEROP=OFF >/dev/null
  quiet_build build-tsan --target test_node test_cycle test_telemetry hapnet-master hapnet-slave \
    hapnet-analyzer
  export TSAN_OPTIONS="suppressions=$root/deploy/sanitizers/tsan.supp:halt_on_error=1:exitcode=66"
  (cd build-tsan && ctest --output-on-failure --timeout 300 \
    -R "^(BilateralNode|Supervisor|SpscQueue|SpscRing|LoopTimer|BilateralCycle|PeerInbox|Telemetry)\." ) ||
    status=1
  # The pair as two processes (1 kHz: the sanitizer slows every access), then their logs.
  tlog=$(mktemp -d)
  for side in slave master; do
    timeout -s INT 40 "build-tsan/bin/hapnet-$side" -c "deploy/config/$side.yaml" --rate 1000 \
      --duration 6 --domain 219 --topic-prefix "tsan_$$_" -q >"$tlog/$side.log" 2>&1 &
  done
  wait || true
  if grep -l "ThreadSanitizer" "$tlog"/*.log; then
    echo "ThreadSanitizer reports in the node pair:"; grep -A30 "WARNING: ThreadSanitizer" "$tlog"/*.log | head -80
    status=1
  else
    echo "node pair under ThreadSanitizer: no report ($(grep -h "cycles at" "$tlog"/*.log | tr '\n' ' '))"
  fi
  rm -rf "$tlog"
  unset TSAN_OPTIONS
fi
exit "$status"
