"""Work–precision plots from a bench-anchors results.csv (with dynlab's rows).

For each problem, docs/bench/work_precision_<problem>.png: error vs RHS evaluations and
error vs median thread CPU time, log–log, one line per solver (dynlab's solid and thick,
peers thin and dashed; an older dynlab build run as BASELINE grey and dotted).

Usage: python3 plot_work_precision.py RESULTS.csv OUTDIR
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PROBLEMS = ["pendulum", "arenstorf", "pleiades"]


def main():
    path, outdir = sys.argv[1], sys.argv[2]
    rows = list(csv.DictReader(open(path)))
    for prob in PROBLEMS:
        pr = [r for r in rows if r["problem"] == prob]
        if not pr:
            continue
        solvers = sorted(set(r["solver"] for r in pr), key=lambda s: (not s.startswith("dynlab"), s))
        fig, axes = plt.subplots(1, 2, figsize=(15, 6.5))
        cmap = plt.get_cmap("tab20")
        ours_colors = iter(["black", "tab:red", "tab:blue", "tab:green", "tab:purple"])
        for i, s in enumerate(solvers):
            sr = [r for r in pr if r["solver"] == s and 0 < float(r["err"]) < 1e3]
            sr.sort(key=lambda r: int(r["nfev"]))
            if not sr:
                continue
            ours = s.startswith("dynlab")
            style = dict(marker="o" if ours else ".", lw=2.4 if ours else 1.0,
                         ls="-" if ours else "--", ms=5 if ours else 4, label=s,
                         color=next(ours_colors) if ours else cmap((2 * i + 1) % 20), alpha=1 if ours else 0.8)
            if s.startswith("before_dynlab"):
                # An older dynlab build from the same session (BASELINE=...): grey, dotted.
                style.update(color="0.55", ls=":", lw=1.6, marker="x", alpha=0.9)
            err = [float(r["err"]) for r in sr]
            axes[0].loglog([int(r["nfev"]) for r in sr], err, **style)
            axes[1].loglog([float(r["cpu_s"]) for r in sr], err, **style)
        for ax, xl in zip(axes, ["RHS evaluations (nfev)", "median thread CPU time per solve [s]"]):
            ax.set_xlabel(xl)
            ax.set_ylabel("max abs final-state error")
            ax.grid(True, which="both", alpha=0.3)
            for target in (1e-6, 1e-10):
                ax.axhline(target, color="k", lw=0.6, alpha=0.5)
        axes[1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
        fig.suptitle("work-precision, %s (dynlab: solid lines; peers: dashed; before_dynlab: grey dotted)" % prob)
        fig.tight_layout()
        out = os.path.join(outdir, "work_precision_%s.png" % prob)
        fig.savefig(out, dpi=90)
        plt.close(fig)
        print("wrote", out)


if __name__ == "__main__":
    main()
