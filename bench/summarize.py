"""Tables for docs/performance.md from docs/bench/results.csv and rhs_cost.csv.

Usage: python3 bench/summarize.py docs/bench   (prints Markdown)
"""
import csv
import os
import sys

D = sys.argv[1] if len(sys.argv) > 1 else "docs/bench"
rows = list(csv.DictReader(open(os.path.join(D, "results.csv"))))
for r in rows:
    r["nfev"] = int(r["nfev"])
    r["err"] = float(r["err"])
    r["cpu_s"] = float(r["cpu_s"])
    r["time_s"] = float(r["time_s"])
cost = {(c["problem"], c["lang"], c["mode"]): float(c["ns_per_call"])
        for c in csv.DictReader(open(os.path.join(D, "rhs_cost.csv")))}
PROBS = ["pendulum", "arenstorf", "pleiades"]


def ft(t):
    return "%.3g ms" % (t * 1e3) if t >= 1e-3 else "%.3g µs" % (t * 1e6)


def is_ours(s):
    return s.startswith("dynlab")


def is_before(s):
    """Rows of an older dynlab build run in the same session (BASELINE=... in work_precision.sh)."""
    return s.startswith("before_dynlab")


def knob(r):
    return ("rtol " + r["rtol"]) if r["rtol"] else ("dt " + r["dt"])


for prob in PROBS:
    pr = [r for r in rows if r["problem"] == prob]
    c = cost[(prob, "c", "chain")]
    print("### %s (C RHS cost %.1f ns/call, Rust %.1f ns/call)\n" % (prob, c, cost.get((prob, "rust", "chain"), float("nan"))))
    for target in (1e-6, 1e-10):
        print("err ≤ %.0e: cheapest run (fewest nfev) of each solver reaching it, sorted by CPU time\n" % target)
        print("| solver | setting | nfev | err | cpu | overhead |")
        print("|---|---|---|---|---|---|")
        best = []
        for s in sorted(set(r["solver"] for r in pr)):
            ok = [r for r in pr if r["solver"] == s and r["err"] <= target]
            if ok:
                best.append(min(ok, key=lambda r: r["nfev"]))
        best.sort(key=lambda r: r["cpu_s"])
        for b in best:
            name = "**%s**" % b["solver"] if is_ours(b["solver"]) else (
                "*%s*" % b["solver"] if is_before(b["solver"]) else b["solver"])
            print("| %s | %s | %d | %.1e | %s | %.1f× |" % (name, knob(b), b["nfev"], b["err"], ft(b["cpu_s"]),
                                                      b["cpu_s"] / (b["nfev"] * c * 1e-9)))
        ours = [b for b in best if is_ours(b["solver"])]
        before = {b["solver"]: b for b in best if is_before(b["solver"])}
        peers = [b for b in best if not is_ours(b["solver"]) and not is_before(b["solver"])]
        if ours and before:
            print("\ndynlab after ÷ before (cpu, cheapest run each): " + ", ".join(
                "%s %.2f" % (o["solver"], o["cpu_s"] / before["before_" + o["solver"]]["cpu_s"])
                for o in ours if "before_" + o["solver"] in before))
        if ours and peers:
            o, p = ours[0], peers[0]
            print("\nfastest dynlab: %s %s; fastest peer: %s %s; ratio dynlab/peer = %.2f" % (
                o["solver"], ft(o["cpu_s"]), p["solver"], ft(p["cpu_s"]), o["cpu_s"] / p["cpu_s"]))
            print("dynlab best vs each peer (cpu ratio): " + ", ".join(
                "%s %.2f" % (q["solver"], o["cpu_s"] / q["cpu_s"]) for q in peers))
        elif not best:
            print("\n(no run reaches it)")
        print()
    print("Equal tolerance, dynlab vs Hairer's codes (scipy ode):\n")
    print("| rtol | dynlab_dopri5 nfev (err) | scipy_ode_dopri5 nfev (err) | ratio | dynlab_dop853 nfev (err) | scipy_ode_dop853 nfev (err) | ratio |")
    print("|---|---|---|---|---|---|---|")
    idx = {(r["solver"], r["rtol"]): r for r in pr}
    for tol in sorted(set(r["rtol"] for r in pr if r["rtol"]), key=lambda t: -float(t)):
        cells = [tol]
        for a, b in (("dynlab_dopri5", "scipy_ode_dopri5"), ("dynlab_dop853", "scipy_ode_dop853")):
            x, y = idx.get((a, tol)), idx.get((b, tol))
            cells.append("%d (%.1e)" % (x["nfev"], x["err"]) if x else "-")
            cells.append("%d (%.1e)" % (y["nfev"], y["err"]) if y else "-")
            cells.append("%.3f" % (x["nfev"] / y["nfev"]) if x and y else "-")
        print("| " + " | ".join(cells) + " |")
    print()
