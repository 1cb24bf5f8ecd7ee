# shellcheck shell=bash disable=SC2154  # $bin and $out come from the sourcing script
# Sourced by the measurement scripts (not run on its own): child processes stopped on exit, and
# a master and a slave on simulated drives run side by side on this machine.
# Needs: $bin (the built binaries), $out (where statistics and logs go); run from the source root.

pids=()  # background children still running; add yours too
cleanup_children() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup_children EXIT

# run_pair TAG SECONDS NODE-OPTIONS...: starts the slave, then the master, with the loopback
# configs and NODE-OPTIONS; their statistics go to $out/{master,slave}-TAG.json and their output
# to $out/{master,slave}-TAG.log. Waits for both; either is interrupted SECONDS + 20 s after it
# started. $pair_config_suffix picks other configs (-deadband: deploy/config/*-deadband.yaml).
run_pair() {
  local tag=$1 seconds=$2 side
  shift 2
  local -A pid=()
  for side in slave master; do
    timeout -s INT $((seconds + 20)) "$bin/hapnet-$side" -c "deploy/config/$side${pair_config_suffix:-}.yaml" "$@" \
      --stats-file "$out/$side-$tag.json" >"$out/$side-$tag.log" 2>&1 &
    pid[$side]=$!
    pids+=("${pid[$side]}")
  done
  wait "${pid[master]}" || echo "   master ($tag) exited with $?"
  wait "${pid[slave]}" || echo "   slave ($tag) exited with $?"
  pids=()
}
