#!/usr/bin/env bash
# Hairer and Wanner's own Fortran DOPRI5 and DOP853 on the harness's three problems, with
# the harness's tolerances; rows in the harness's CSV format (problem, solver, rtol, nfev,
# nsteps, err) beside dynlab's in docs/bench/results.csv.
#
# The Fortran is not in this repository: put Hairer's dopri5.f and dop853.f (from his
# software page, the versions with dense output) in a directory and name it.
# Usage: bash bench/hairer/run.sh FORTRAN_DIR [ANCHORS_DIR] > hairer_fortran.csv
# Needs gfortran and gcc (apt-get install gfortran).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
src="${1:?usage: run.sh FORTRAN_DIR [ANCHORS_DIR]}"
anchors="${2:-/work/shared/bench-anchors}"
for f in dopri5.f dop853.f; do
  [ -f "$src/$f" ] || { echo "run.sh: $src/$f is missing" >&2; exit 2; }
done
command -v gfortran >/dev/null || { echo "run.sh: gfortran is not installed" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for m in dopri5 dop853; do
  gfortran -O2 -std=legacy -c "$src/$m.f" -o "$work/$m.o"
  gcc -O2 -Wall -I"$anchors/c" -DMETHOD_"${m^^}" -c "$here/driver.c" -o "$work/drv_$m.o"
  gfortran "$work/drv_$m.o" "$work/$m.o" -o "$work/run_$m" -lm
  "$work/run_$m" >> "$work/raw.csv"
done
# err as the harness computes it: the largest |y_i − y_ref_i| at t_end (py/collect.py).
python3 - "$work/raw.csv" "$anchors/reference.json" <<'PY'
import csv, json, math, sys
ref = json.load(open(sys.argv[2]))
out = csv.writer(sys.stdout)
out.writerow(["problem", "solver", "rtol", "nfev", "nsteps", "err", "nrejct", "idid"])
for line in open(sys.argv[1]):
    prob, solver, rtol, nfcn, nstep, nacc, nrej, idid, ys = line.strip().split(",")
    y = [float(v) for v in ys.split()]
    err = max(abs(a - b) if math.isfinite(a) else math.inf
              for a, b in zip(y, ref[prob]["y_ref_float"]))
    out.writerow([prob, solver, "%.0e" % float(rtol), nfcn, nacc, "%.3e" % err, nrej, idid])
PY
