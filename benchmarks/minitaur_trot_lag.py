"""Where a lag line's CoT is lowest, with its interval: the Minitaur trot's fore-leg lag.

    python benchmarks/minitaur_trot_lag.py trot_lag.h5 [--window 0.7,1.5] [--resamples 1000]

Reads a replicated sweep whose last axis is ``ellipse.lag`` (``sweeps/minitaur_trot_lag_cpu.toml``)
and, for every setting of the other axes, fits the optimal lag as the rule in
``gaitjax/studies/MINITAUR.md`` ("Where our trot's lag comes from") fixes it, before the run:

- a cell counts when at least half its replicates survive (finite CoT, not failed); its value
  is the mean CoT of its survivors;
- the optimal lag is the vertex of the least-squares quadratic in the lag through the counting
  cells inside the window (default 0.7-1.5 pi), when at least 5 cells count and the quadratic
  opens upwards; otherwise there is none;
- its 95 % interval: the 2.5 and 97.5 percentiles of the vertex over resamples that draw each
  counting cell's survivors with replacement (a resample whose quadratic does not open upwards
  counts as a vertex at the window's far end on the side of its lower end value, so it widens
  the interval instead of vanishing);
- the lowest cell's lag and mean are shown beside it.

A setting's vertex "lies above pi" (the fore foot lags its diagonal hind foot: the hind foot
leads) when its whole interval is above pi, "below" when it is below, else "at pi". Exit status
2 on bad input.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from gaitjax.errors import UserError  # noqa: E402
from gaitjax.store.sweep_read import read_results  # noqa: E402

LAG = "ellipse.lag"


def vertex(lag, mean):
    """The quadratic's vertex through (lag, mean), or None if it does not open upwards."""
    c2, c1, _ = np.polyfit(lag, mean, 2)
    if not c2 > 0:
        return None
    return -c1 / (2.0 * c2)


def fit_line(lag, cot, ok, window, resamples, rng):
    """One lag line: cot and ok of shape (n_lag, n_rep). Returns a dict of the fit."""
    lo, hi = window
    surv = ok.mean(axis=1)
    inside = (lag >= lo - 1e-9) & (lag <= hi + 1e-9)
    use = inside & (surv >= 0.5)
    means = np.array([cot[i, ok[i]].mean() if ok[i].any() else np.inf for i in range(lag.size)])
    best = int(np.argmin(np.where(use, means, np.inf))) if use.any() else None
    out = {"cells": int(use.sum()), "best_lag": None if best is None else float(lag[best]),
           "best_mean": None if best is None else float(means[best]), "vertex": None, "interval": None}
    if use.sum() < 5:
        return out
    v = vertex(lag[use], means[use])
    out["vertex"] = v
    if v is None:
        return out
    idx = np.flatnonzero(use)
    boots = np.empty(resamples)
    for r in range(resamples):
        m = np.empty(idx.size)
        for j, i in enumerate(idx):
            x = cot[i, ok[i]]
            m[j] = x[rng.integers(0, x.size, x.size)].mean()
        b = vertex(lag[idx], m)
        if b is None:  # flat or capped: the end of the window whose cell is lower
            b = lag[idx[0]] if m[0] < m[-1] else lag[idx[-1]]
        boots[r] = b
    out["interval"] = (float(np.percentile(boots, 2.5)), float(np.percentile(boots, 97.5)))
    return out


def side(iv):
    if iv is None:
        return ""
    if iv[0] > math.pi:
        return "above pi"
    if iv[1] < math.pi:
        return "below pi"
    return "at pi"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file")
    ap.add_argument("--window", default="0.7,1.5", help="lag window in units of pi (default 0.7,1.5)")
    ap.add_argument("--resamples", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    try:
        lo, hi = (float(x) * math.pi for x in a.window.split(","))
        if not lo < hi:
            raise ValueError
    except ValueError:
        print(f"minitaur_trot_lag: error: --window needs LO,HI in units of pi with LO < HI, got {a.window!r}",
              file=sys.stderr)
        return 2
    try:
        axes, data, attrs = read_results(a.file)
    except UserError as e:
        print(f"minitaur_trot_lag: error: {e}", file=sys.stderr)
        return 2
    names = list(attrs["axis_names"])
    if not attrs["replicates"] or names[-1] != LAG or "cot" not in data:
        print(f"minitaur_trot_lag: error: {a.file}: needs a replicated file whose last axis is {LAG} "
              f"and a cot metric (axes: {', '.join(names)})", file=sys.stderr)
        return 2
    lag = axes[LAG]
    cot = np.asarray(data["cot"], dtype=np.float64)
    # survivors as the studies count them (done, not failed) with a finite CoT to average
    ok = np.isfinite(cot) & data["done"]
    if "failed" in data:
        ok &= np.asarray(data["failed"]) == 0
    rng = np.random.default_rng(a.seed)
    others = names[:-1]
    print(f"{a.file}: {int(attrs['replicates'])} replicates a cell; window {lo / math.pi:.2f}-"
          f"{hi / math.pi:.2f} pi; {a.resamples} resamples")
    print("| " + " | ".join(others) + " | cells fitted | vertex (pi) [95 %] | lowest cell (pi): mean CoT | side |")
    print("|" + "---|" * (len(others) + 4))
    for ix in itertools.product(*(range(axes[n].size) for n in others)):
        r = fit_line(lag, cot[ix], ok[ix], (lo, hi), a.resamples, rng)
        vals = [str(axes[n][i]) if axes[n].dtype.kind in "US" else f"{axes[n][i]:g}" for n, i in zip(others, ix)]
        v = "none" if r["vertex"] is None else (
            f"{r['vertex'] / math.pi:.3f} [{r['interval'][0] / math.pi:.3f}, {r['interval'][1] / math.pi:.3f}]")
        b = "none" if r["best_lag"] is None else f"{r['best_lag'] / math.pi:.2f}: {r['best_mean']:.2f}"
        print(f"| {' | '.join(vals)} | {r['cells']} | {v} | {b} | {side(r['interval'])} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
