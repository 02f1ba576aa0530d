"""Tables from bench/interleaved.sh output: CPU time over the rounds per configuration.

Usage: python3 bench/interleaved.py ROWS.csv REFERENCE.json [--min] [--targets 1e-6,1e-10]
(prints Markdown; the targets are the achieved errors compared, 1e-6 and 1e-10 by default)

With --min, every time (and the C RHS cost) is the minimum over the rounds instead of the
median: on a shared machine other processes only ever add time, so the best round is the
estimate least disturbed by them. Counts and errors are the same in every round.

err = largest absolute final-state error against reference.json's y_ref_float, as the harness's
py/collect.py computes it. The cheapest run of a solver is its configuration with the fewest RHS
evaluations reaching the target error; its time is the median (or, with --min, the minimum) over
rounds of the per-round median CPU time. Overhead = cpu / (nfev x C chain RHS cost, the same
statistic over rounds).

The cheapest run depends on where a solver's tolerance grid happens to land (a run at
err 1.1e-6 does not count for 1e-6, and the next tolerance is ten times tighter), so each
table is followed by the time at *equal achieved error*: each adaptive solver's
work-precision curve (log CPU time against log err, tolerance by tolerance) interpolated
linearly at the target, between the loosest tolerance that reaches it and the one before.
"""
import json
import math
import statistics
import sys
from collections import defaultdict

rows_path, ref_path = sys.argv[1], sys.argv[2]
stat, stat_name = (min, "min") if "--min" in sys.argv[3:] else (statistics.median, "median")
targets = (1e-6, 1e-10)
if "--targets" in sys.argv[3:]:
    targets = tuple(float(v) for v in sys.argv[sys.argv.index("--targets") + 1].split(","))
refs = json.load(open(ref_path))
cost = defaultdict(list)
runs = defaultdict(list)  # (problem, solver, setting) -> [(nfev, cpu, err)]
rounds = set()
for line in open(rows_path):
    parts = line.strip().split(",")
    if len(parts) < 3:
        continue
    rounds.add(parts[0])
    if parts[1] == "rhs_cost":
        _, _, prob, lang, mode, ns = parts
        cost[(prob, lang, mode)].append(float(ns))
        continue
    _, prob, solver, rtol, dt, nfev, nsteps, t, cpu, reps, ys = parts
    y = [float(v) for v in ys.split()]
    yr = refs[prob]["y_ref_float"]
    err = max((abs(a - b) if math.isfinite(a) else math.inf) for a, b in zip(y, yr))
    setting = ("rtol " + rtol) if rtol else ("dt " + dt)
    runs[(prob, solver, setting)].append((int(nfev), float(cpu), err))


def ft(t):
    return "%.3g ms" % (t * 1e3) if t >= 1e-3 else "%.3g µs" % (t * 1e6)


def kind(s):
    return "before" if s.startswith("before_dynlab") else ("ours" if s.startswith("dynlab") else "peer")


print("%d rounds, %s over the rounds.\n" % (len(rounds), stat_name))
for prob in ("pendulum", "arenstorf", "pleiades"):
    c = stat(cost[(prob, "c", "chain")])
    print("### %s (C RHS cost %.1f ns/call, %s of the rounds)\n" % (prob, c, stat_name))
    for target in targets:
        best = {}
        for (p, s, setting), v in runs.items():
            if p != prob:
                continue
            nfev, _, err = v[0]
            if err <= target and (s not in best or nfev < best[s][1]):
                cpus = [x[1] for x in v]
                best[s] = (setting, nfev, err, stat(cpus), min(cpus), max(cpus))
        if not best:
            print("err ≤ %.0e: no run reaches it\n" % target)
            continue
        print("err ≤ %.0e | setting | nfev | err | cpu %s (min–max) | overhead |" % (target, stat_name))
        print("|---|---|---|---|---|---|")
        order = sorted(best, key=lambda s: best[s][3])
        for s in order:
            setting, nfev, err, med, lo, hi = best[s]
            name = {"ours": "**%s**", "before": "*%s*", "peer": "%s"}[kind(s)] % s
            print("| %s | %s | %d | %.1e | %s (%s–%s) | %.2f× |" % (
                name, setting, nfev, err, ft(med), ft(lo), ft(hi), med / (nfev * c * 1e-9)))
        ours = [s for s in order if kind(s) == "ours"]
        peers = [s for s in order if kind(s) == "peer"]
        if ours and peers:
            o = ours[0]
            print("\nfastest dynlab %s: ÷ each peer " % o + ", ".join(
                "%s %.2f" % (p, best[o][3] / best[p][3]) for p in peers))
        at = {}
        for s in best:
            if s.endswith("_fixed"):
                continue
            pts = sorted(
                ((float(setting.split()[1]), stat([x[1] for x in v]), v[0][2])
                 for (p, s2, setting), v in runs.items()
                 if p == prob and s2 == s and setting.startswith("rtol")),
                reverse=True)
            for (_, t0, e0), (_, t1, e1) in zip(pts, pts[1:]):
                if e0 > target >= e1 and e1 > 0:
                    w = (math.log(e0) - math.log(target)) / (math.log(e0) - math.log(e1))
                    at[s] = math.exp((1 - w) * math.log(t0) + w * math.log(t1))
                    break
        ours_at = sorted((s for s in at if kind(s) == "ours"), key=at.get)
        peers_at = sorted((s for s in at if kind(s) == "peer"), key=at.get)
        if ours_at and peers_at:
            o = ours_at[0]
            print("\nat err = %.0e (interpolated): fastest dynlab %s %s; ÷ each peer " % (
                target, o, ft(at[o])) + ", ".join(
                "%s %.2f" % (p, at[o] / at[p]) for p in peers_at))
        after_before = ["%s %.2f" % (s, best[s][3] / best["before_" + s][3]) for s in ours if "before_" + s in best]
        if after_before:
            print("dynlab after ÷ before: " + ", ".join(after_before))
        print()
