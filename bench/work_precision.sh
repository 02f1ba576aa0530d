#!/usr/bin/env bash
# Work–precision run of dynlab's integrators beside the peer solvers of bench-anchors.
#
#   bash bench/work_precision.sh            # ~5-6 min on 2 idle cores
#
# 1. copies the harness (ANCHORS, default /work/shared/bench-anchors, read-only) to a temp dir;
# 2. runs its run_all.sh there (installs GSL/SUNDIALS/numpy/scipy/mpmath if missing, builds,
#    runs every peer one after another, writes results.csv, rhs_cost.csv, tables.md);
# 3. in the same session, builds and runs crates/core/examples/work_precision.rs (--release)
#    and adds its rows to the copy: as raw/dynlab_<problem>.csv in the harness's raw format,
#    because py/collect.py rebuilds results.csv from raw/*.csv (a row appended to results.csv
#    alone would be dropped); then reruns `python3 py/collect.py .`, so results.csv and
#    tables.md hold the peers' rows and dynlab's together;
# 4. copies results.csv, rhs_cost.csv, tables.md, meta.txt into docs/bench/ and draws
#    docs/bench/work_precision_<problem>.png (error vs nfev, error vs CPU time; matplotlib)
#    and docs/bench/summary.md (bench/summarize.py: the tables of docs/performance.md).
#
# Env: ANCHORS=path of the harness, KEEP=1 keeps the temp dir, SKIP_INSTALL=1 passed to run_all.sh,
#      BASELINE=path of an older build of the work_precision example (e.g. one built from the
#      commit before an optimisation): it runs right after the current one, in the same session,
#      and its rows are named before_dynlab_* (summarize.py lists them apart from the peers).
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ANCHORS="${ANCHORS:-/work/shared/bench-anchors}"
PY="${PYTHON:-python3}"
log() { printf '[work_precision %s] %s\n' "$(date +%H:%M:%S)" "$*" >&2; }

WORK="$(mktemp -d /tmp/anchors.XXXXXX)"
[ "${KEEP:-0}" = 1 ] || trap 'rm -rf "$WORK"' EXIT
log "copying $ANCHORS to $WORK"
cp -r "$ANCHORS"/. "$WORK"/
chmod -R u+w "$WORK"

log "running the harness (run_all.sh)"
bash "$WORK/run_all.sh"

log "building dynlab's work_precision example (--release)"
(cd "$REPO" && cargo build -q -p dynlab-core --release --example work_precision)
EX="$REPO/target/release/examples/work_precision"
for p in pendulum arenstorf pleiades; do
  t0=$SECONDS
  "$EX" "$WORK/reference.json" --raw "$p" > "$WORK/raw/dynlab_$p.csv" 2> "$WORK/raw/dynlab_$p.log"
  echo "group dynlab_$p: $((SECONDS - t0)) s, loadavg $(cut -d' ' -f1-3 /proc/loadavg)" >> "$WORK/raw/meta.txt"
  log "dynlab $p done in $((SECONDS - t0)) s"
done
if [ -n "${BASELINE:-}" ]; then
  for p in pendulum arenstorf pleiades; do
    t0=$SECONDS
    "$BASELINE" "$WORK/reference.json" --raw "$p" 2> "$WORK/raw/before_dynlab_$p.log" \
      | sed 's/^\([a-z]*\),dynlab_/\1,before_dynlab_/' > "$WORK/raw/before_dynlab_$p.csv"
    echo "group before_dynlab_$p: $((SECONDS - t0)) s, loadavg $(cut -d' ' -f1-3 /proc/loadavg)" >> "$WORK/raw/meta.txt"
    log "baseline $p done in $((SECONDS - t0)) s"
  done
fi
find "$WORK/raw" -name '*.log' -empty -delete
echo "dynlab: $(cd "$REPO" && git rev-parse --short HEAD) $(cd "$REPO" && git diff --quiet && echo clean || echo dirty)" >> "$WORK/raw/meta.txt"

(cd "$WORK" && "$PY" py/collect.py .)

OUT="$REPO/docs/bench"
mkdir -p "$OUT"
cp "$WORK/results.csv" "$WORK/rhs_cost.csv" "$WORK/tables.md" "$OUT/"
cp "$WORK/raw/meta.txt" "$OUT/meta.txt"

"$PY" -c "import matplotlib" 2>/dev/null || { log "pip install matplotlib"; "$PY" -m pip install -q matplotlib; }
"$PY" "$REPO/bench/plot_work_precision.py" "$OUT/results.csv" "$OUT"
"$PY" "$REPO/bench/summarize.py" "$OUT" > "$OUT/summary.md"
log "wrote $OUT: results.csv rhs_cost.csv tables.md meta.txt summary.md work_precision_*.png"
