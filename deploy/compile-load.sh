#!/usr/bin/env bash
# Keeps every core busy with realistic normal-priority work, as a developer's build does on the
# control host: one endless loop of C++ compiles per core (heavy standard headers and Eigen,
# templates instantiated; about 15 s and 0.8 GB per compile here). Runs until SIGTERM/SIGINT,
# and its compiles stop with it.
# Usage: deploy/compile-load.sh [--while-pid PID] [loops]     (default: nproc loops)
# --while-pid: stop by itself once PID is gone, so that the load cannot outlive a caller that was
# killed with SIGKILL. It leads its own process group (pgid = its pid): SIGTERM to it stops every
# compile with it, and so does SIGTERM to the group (kill -TERM -- -<pid>) if it was SIGKILLed.
set -euo pipefail
# Not a group leader (a background job of a script): become one, keeping the pid the caller has.
if [ "$(ps -o pgid= -p $$ | tr -d ' ')" != "$$" ]; then exec setsid bash "$0" "$@"; fi
watch=""
if [ "${1:-}" = --while-pid ]; then watch="$2"; shift 2; fi
loops="${1:-$(nproc)}"
if ! command -v g++ >/dev/null || [ ! -f /usr/include/eigen3/Eigen/Dense ]; then
  echo "compile-load: needs g++ and Eigen (deploy/setup-deps.sh)"; exit 2
fi
dir="$(mktemp -d /tmp/hapnet-compile-load.XXXXXX)"
cat >"$dir/gen.cpp" <<'CPP'
#include <Eigen/Dense>
#include <algorithm>
#include <iostream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

template <int N>
Eigen::Matrix<double, N, N> Solve(const Eigen::Matrix<double, N, N>& a) {
  return a.llt().solve(a) + a.partialPivLu().solve(a.transpose());
}

template <typename K, typename V>
std::string Dump(const std::map<K, V>& m) {
  std::ostringstream s;
  for (const auto& [k, v] : m) s << k << '=' << v << '\n';
  return s.str();
}

int main() {
  const std::string text = "a=1 b=2.5";
  const std::regex re(R"((\w+)=([0-9.]+))");
  std::map<std::string, double> m;
  for (std::sregex_iterator it(text.begin(), text.end(), re), end; it != end; ++it) {
    m[(*it)[1]] = std::stod((*it)[2]);
  }
  std::cout << Dump(m) << Dump(std::map<int, std::string>{{1, "x"}});
  std::cout << Solve<3>(Eigen::Matrix3d::Random())
            << Solve<6>(Eigen::Matrix<double, 6, 6>::Random()) << '\n';
  const Eigen::MatrixXd x = Eigen::MatrixXd::Random(16, 16);
  std::vector<double> v(x.data(), x.data() + x.size());
  std::sort(v.begin(), v.end());
  std::cout << x.colPivHouseholderQr().solve(x).norm() << v[0] << '\n';
}
CPP

others() {  # live members of this process group besides this shell
  ps -e -o pid=,pgid=,stat= | awk -v me=$$ '$2 == me && $1 != me && $3 !~ /^Z/ { print $1 }'
}
stop() {
  trap - EXIT
  trap '' TERM INT  # the group signal below reaches this shell too
  kill -TERM -- -$$ 2>/dev/null || true
  wait 2>/dev/null || true
  # g++'s own children (cc1plus, as) are not ours to wait for: give them a moment, then force.
  for _ in $(seq 50); do [ -z "$(others)" ] && break; sleep 0.1; done
  for p in $(others); do kill -KILL "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap stop EXIT
trap 'exit 143' TERM
trap 'exit 130' INT

# -pipe: no temporary files.
for _ in $(seq "$loops"); do
  (while :; do g++ -O2 -pipe -std=c++17 -I/usr/include/eigen3 -c "$dir/gen.cpp" -o /dev/null ||
     true; done) &
done
echo "compile-load: $loops compile loop(s) in process group $$, source $dir/gen.cpp"
if [ -z "$watch" ]; then wait; exit 0; fi
while kill -0 "$watch" 2>/dev/null; do sleep 1 & wait $!; done
echo "compile-load: pid $watch is gone, stopping"
