#!/usr/bin/env bash
# Runs every fuzz target for a set number of executions (default 10⁶ each; RUNS=… to
# change) with cargo-fuzz on the nightly toolchain, and prints the counts. A crash stops
# its target with the input saved under fuzz/artifacts/<target>/: turn it into a
# regression test before fixing it.
# Usage: bash fuzz/run.sh [TARGET…]
set -euo pipefail
cd "$(dirname "$0")"
if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "fuzz: skipped — no nightly toolchain on this machine (rustup toolchain install nightly)"
  exit 0
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
  echo "fuzz: installing cargo-fuzz"
  cargo install cargo-fuzz --locked
fi
runs="${RUNS:-1000000}"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(units run_request table fit fit_request model project)
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t"
  # Seeds: the example model files and measurement tables of the repository.
  case "$t" in
    model) cp -n ../models/*.toml ../models/activities/*.toml "corpus/$t/" 2>/dev/null || true ;;
    table) cp -n ../data/*.csv "corpus/$t/" 2>/dev/null || true ;;
  esac
  # And every input that ever failed (fuzz/regressions/, replayed by cargo test too).
  cp -n regressions/"$t"/* "corpus/$t/" 2>/dev/null || true
  start=$(date +%s)
  # The fuzzer's own status, not grep's: a crash, a hang (-timeout) or an OOM is non-zero.
  set +e
  cargo +nightly fuzz run "$t" "corpus/$t" -- -runs="$runs" -max_len=4096 -timeout=10 -rss_limit_mb=2048 \
    2>&1 | grep -E "^(#[0-9]+ +DONE|==[0-9]+== ERROR|SUMMARY|Done)"
  status=${PIPESTATUS[0]}
  set -e
  if [ "$status" -eq 0 ]; then
    echo "fuzz $t: $runs runs, no crash, hang or OOM, $(( $(date +%s) - start )) s"
  else
    echo "fuzz $t: FAILED (exit $status) after $(( $(date +%s) - start )) s; the input is in fuzz/artifacts/$t/"
    exit "$status"
  fi
done
