#!/usr/bin/env bash
# Installs every system dependency of hapnet with apt. Idempotent: packages already present are
# not reinstalled, and apt-get update runs only when something is missing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  cyclonedds-dev cyclonedds-tools libddsc0debian
  libeigen3-dev
  googletest libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libyaml-cpp-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  python3 python3-matplotlib python3-numpy
  clang-format
  # libFuzzer harnesses (deploy/fuzz.sh): clang with its sanitizer and fuzzer runtimes
  clang libclang-rt-14-dev
  # DDS Security: credential checks (libcrypto) and make-credentials.sh (openssl)
  libssl-dev openssl
  # two-host test in network namespaces (ip netns, bridge); a kernel-made network delay
  # there (NFQUEUE: iptables and libnetfilter-queue, tests/tools/netdelay.cpp)
  iproute2 iptables libnetfilter-queue-dev
  # tests and measurements: SocketCAN under qemu, cyclictest
  qemu-system-x86 busybox-static cpio can-utils rt-tests
  # the analyzer's live dashboard (HTTP server, plots) and its test in a real browser
  libcpp-httplib-dev libjs-chart.js chromium chromium-driver python3-selenium
  # Python bindings (import hapnet) and their tests; the API reference
  pybind11-dev python3-pybind11 python3-dev python3-pytest python3-pandas doxygen
  # a second DDS implementation on the wire (the interoperability test)
  libfastrtps-dev fastddsgen
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup-deps: done"
