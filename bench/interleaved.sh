#!/usr/bin/env bash
# Interleaved rerun of the compiled solvers only, for a noisy shared machine.
#
#   bash bench/interleaved.sh ANCHORS_COPY DYNLAB_EXAMPLE [BASELINE_EXAMPLE] [ROUNDS]
#
# ANCHORS_COPY is a writable copy of bench-anchors with build/gsl_bench, build/rhs_cost and
# rust_ode_solvers/target/release/anchors_rust built (KEEP=1 bash bench/work_precision.sh leaves
# one in /tmp/anchors.*). Each round runs, for each problem, the C RHS cost, GSL, ode_solvers,
# dynlab and (if given) the baseline dynlab build one after another, so a burst of load from other
# processes hits every solver of that round alike. Raw rows (the harness's raw format with the
# round number in front) go to stdout; bench/interleaved.py takes the median CPU time of each
# configuration over the rounds and prints the comparison tables.
set -euo pipefail
A="$1"; NEW="$2"; OLD="${3:-}"; ROUNDS="${4:-5}"
for r in $(seq 1 "$ROUNDS"); do
  echo "[interleaved] round $r/$ROUNDS, loadavg $(cut -d' ' -f1-3 /proc/loadavg)" >&2
  "$A/build/rhs_cost" | sed "s/^/$r,/"
  for p in pendulum arenstorf pleiades; do
    "$A/build/gsl_bench" "$p" | sed "s/^/$r,/"
    "$A/rust_ode_solvers/target/release/anchors_rust" adaptive "$p" | sed "s/^/$r,/"
    "$NEW" "$A/reference.json" --raw "$p" | sed "s/^/$r,/"
    if [ -n "$OLD" ]; then
      "$OLD" "$A/reference.json" --raw "$p" | sed "s/^\([a-z]*\),dynlab_/\1,before_dynlab_/; s/^/$r,/"
    fi
  done
done
