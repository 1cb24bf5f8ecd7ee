#!/usr/bin/env bash
# The installed package on its own: an outside CMake project built against it, and the installed
# tools run with the source and build trees out of reach (a private mount namespace with empty
# tmpfs over both), so that nothing compiled in from them can be found.
#
#   test_installed.sh --stage BUILD_DIR SOURCE_DIR   DESTDIR install of BUILD_DIR into a temp dir
#   test_installed.sh --deb FILE.deb BUILD_DIR SOURCE_DIR   the .deb's contents, unpacked
#
# The tools: hapnet-sim on the installed paper scenario; hapnet-analyzer offline with the
# summary and the figures; a standalone master/slave pair over DDS with latency records, then
# hapnet-analyzer latency --plot. Exit 0 passed, 1 failed, 2 usage, 77 skipped (no root or no
# mount namespaces, so the trees cannot be hidden).
set -euo pipefail
mode=${1:-}; shift || true
case $mode in
  --stage) [ $# -eq 2 ] || exit 2; build=$(cd "$1" && pwd); src=$(cd "$2" && pwd); deb="" ;;
  --deb) [ $# -eq 3 ] || exit 2; deb=$(readlink -f "$1"); build=$(cd "$2" && pwd); src=$(cd "$3" && pwd) ;;
  *) sed -n '2,13p' "$0"; exit 2 ;;
esac
if [ "$(id -u)" != 0 ] || ! unshare -m true 2>/dev/null; then
  echo "skipped: hiding the trees needs root and mount namespaces (unshare -m)"; exit 77
fi
work=$(mktemp -d /tmp/hapnet-installed-XXXXXX)
trap 'rm -rf "$work"' EXIT
if [ -n "$deb" ]; then
  dpkg-deb -x "$deb" "$work/root"
  prefix="$work/root/usr"
else
  DESTDIR="$work/root" cmake --install "$build" >"$work/install.log"
  prefix="$work/root$(grep -E '^CMAKE_INSTALL_PREFIX:' "$build/CMakeCache.txt" | cut -d= -f2)"
fi
echo "== installed tree: $prefix"
ls "$prefix/bin" | sed 's/^/   /'

echo "== an outside CMake project against the package"
cmake -S "$src/tests/package/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
  >"$work/consumer-configure.log" 2>&1 || { cat "$work/consumer-configure.log"; exit 1; }
cmake --build "$work/consumer" >"$work/consumer-build.log" 2>&1 \
  || { cat "$work/consumer-build.log"; exit 1; }
# From an empty folder, which it must leave empty (its recording goes to a temporary folder).
mkdir "$work/consumer-cwd"
(cd "$work/consumer-cwd" && "$work/consumer/consumer")
left=$(ls -A "$work/consumer-cwd")
[ -z "$left" ] || { echo "the consumer left files in its working directory: $left"; exit 1; }

echo "== the installed tools, with $src and $build out of reach"
cat >"$work/run.sh" <<RUN
set -euo pipefail
case "$build/" in
  "$src"/*) ;;                          # inside the source tree: hidden with it
  *) mount -t tmpfs tmpfs "$build" ;;
esac
mount -t tmpfs tmpfs "$src"
[ -z "\$(ls -A "$src")" ] || { echo "the source tree is still visible"; exit 1; }
export PATH="$prefix/bin:/usr/bin:/bin"
unset HAPNET_PLOT_SCRIPT HAPNET_DATA_DIR CYCLONEDDS_URI
share="$prefix/share/hapnet"
cd "$work"
hapnet-sim -s "\$share/scenarios/paper.yaml" -o sim.csv --record-rate 1000 >sim.log 2>&1 \
  || { cat sim.log; exit 1; }
echo "   hapnet-sim: \$(grep -c . sim.csv) lines"
hapnet-analyzer offline -i sim.csv -o modes.csv --summary --plot figures >offline.log 2>&1 \
  || { cat offline.log; exit 1; }
test -s figures/fig6_bilateral.png && test -s figures/fig7_indices.png
echo "   hapnet-analyzer offline --summary --plot: \$(ls figures | tr '\n' ' ')"
common=(--domain 166 --topic-prefix installed_\$\$_ --standalone --rate 1000 -q)
hapnet-slave -c "\$share/config/slave.yaml" "\${common[@]}" --duration 3 \
  --latency-record slave-lat.csv >slave.log 2>&1 &
hapnet-master -c "\$share/config/master.yaml" "\${common[@]}" --duration 3 \
  --latency-record master-lat.csv >master.log 2>&1 || { cat master.log; exit 1; }
wait \$! || { cat slave.log; exit 1; }
hapnet-analyzer latency -i master-lat.csv -i slave-lat.csv -o latency --plot >latency.log 2>&1 \
  || { cat latency.log; exit 1; }
test -s latency/latency.png
echo "   node pair + hapnet-analyzer latency --plot: \$(ls latency | tr '\n' ' ')"
pydir=\$(ls -d "$prefix"/lib/python3*/dist-packages | head -1)
PYTHONPATH="\$pydir" /usr/bin/python3 -c "import hapnet; r = hapnet.read_recording('sim.csv'); \
a = hapnet.analyze(r['angles_deg'], r['slave_position_m'], r['slave_force_N']); \
print('   import hapnet from', hapnet.__file__, '->', len(a['thd_f']), 'samples analysed')"
RUN
unshare -m bash "$work/run.sh"
echo "== installed package: all passed"
