"""How often independent CMA-ES runs reach a grid's best cell, from one file of many runs.

An optimisation file written with ``[optimize] instances = R`` holds R independent runs per
outer point (own seeds, own start points after the first). A run given a budget b evaluates
exactly the first b rows of a run given more (the budget only stops it), so the first b rows
of each of the R runs are R draws of "one run of budget b". From them this script estimates,
for a point budget B split over K runs (b = B // K each), the chance that at least one of the
K reaches the grid's best cost of the same panel:

- ``groups``: the R runs cut into floor(R / K) disjoint groups of K, and how many groups
  reached it (a direct count, no model);
- ``1-(1-p)^K``: the same from the per-run rate p at budget b.

The rollouts a group used until its first hit are about K times the hitting run's own count
(the K runs go in lock step with equal populations); they are given as ``~K*e``.

usage: python benchmarks/cmaes_reach.py RUNS.h5 --grid GRID.h5 [--budget 3000] [--k 1,2,4,6,8]
       [--json OUT.json]   (per point: the grid's best, each run's best and first hit)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from gaitjax.optimize.report import evals_to_reach  # noqa: E402
from gaitjax.store.optimization import load_optimization, match_point  # noqa: E402
from gaitjax.store.panels import panel_minima  # noqa: E402


def first_hits(d, p: int, target: float) -> tuple[np.ndarray, np.ndarray]:
    """Per run of point ``p``: its own evaluation count at the first cost <= target (inf if
    never) and its number of rows."""
    runs = np.unique(d.instance[d.point == p])
    hit = np.array([evals_to_reach(d, p, target, instance=int(i)) or math.inf for i in runs])
    n = np.array([int(((d.point == p) & (d.instance == i)).sum()) for i in runs])
    return hit, n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs")
    ap.add_argument("--grid", required=True)
    ap.add_argument("--budget", type=int, default=3000, help="rollouts per point (default 3000)")
    ap.add_argument("--k", default="1,2,3,4,6,8", help="runs the budget is split over")
    ap.add_argument("--json", help="write each run's best and first hit here")
    a = ap.parse_args(argv)
    dump = {}
    d = load_optimization(a.runs)
    minima = panel_minima(a.grid, metric=d.metric, x=d.free[0], y=d.free[1] if len(d.free) > 1 else None)
    for pm in minima:
        p = match_point(d, pm.panel)
        head = ", ".join(f"{k}={v}" for k, v in pm.panel.items()) or "all"
        if p is None or pm.value is None:
            continue
        sel = d.point == p
        cost, inst = d.cost[sel], d.instance[sel]
        T = float(pm.value)
        hit, n = first_hits(d, p, T)
        R = len(hit)
        best = np.array([np.min(cost[inst == i]) for i in np.unique(inst)])
        dump[head] = {"grid_best": T, "run_rollouts": n.tolist(),
                      "run_best": [float(b) if np.isfinite(b) else None for b in best],
                      "first_hit": [int(h) if np.isfinite(h) else None for h in hit]}
        print(f"{head}: grid best {T:.4g}; {R} runs of {int(np.median(n))} rollouts each "
              f"({int(np.isfinite(best).sum())} with a finite best; median best "
              f"{np.median(best):.4g}, lowest {np.min(best):.4g})")
        print(f"  runs reaching it: {int(np.isfinite(hit).sum())} of {R}; their own rollouts to "
              f"reach it: {sorted(int(h) for h in hit[np.isfinite(hit)])}")
        for K in (int(k) for k in a.k.split(",")):
            b = a.budget // K
            if b > int(np.min(n)):
                print(f"  K={K}: {b} rollouts a run exceeds the runs' {int(np.min(n))}; skipped")
                continue
            ok = hit <= b
            p_run = ok.mean()
            G = R // K
            grp = [np.min(hit[g * K:(g + 1) * K]) for g in range(G)]
            won = [h for h in grp if h <= b]
            cost_txt = (f", rollouts to the first hit ~K*e: {sorted(int(K * h) for h in won)}"
                        if won else "")
            print(f"  K={K} x {b}: per-run rate {p_run:.2f}, 1-(1-p)^K = {1 - (1 - p_run) ** K:.2f};"
                  f" disjoint groups {len(won)} of {G}{cost_txt}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(dump, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
