"""Reports on an optimisation file: ``gaitjax info`` lines, rollouts to reach a target, and the
comparison of each optimisation with the best cell of a grid sweep of the same axes."""

from __future__ import annotations

import json
import math

import numpy as np

from gaitjax.store.optimization import OptimizationData, load_optimization, match_point


def evals_to_reach(d: OptimizationData, point: int, target: float,
                   instance: int | None = None) -> int | None:
    """Rollouts the optimisation of ``point`` (or only its run ``instance``, counting that run's
    own rollouts) used until its first cost <= ``target`` (None if it never got there)."""
    sel = d.point == point
    if instance is not None:
        sel &= d.instance == instance
    c = d.cost[sel]
    hit = np.flatnonzero(np.isfinite(c) & (c <= target))
    return int(hit[0]) + 1 if hit.size else None


def info_lines(path: str) -> list[str]:
    """What ``gaitjax info`` prints for an optimisation file."""
    d = load_optimization(path)
    name, robot, gait = (d.attrs[k] for k in ("spec_name", "robot", "gait"))
    runs = d.attrs["instances"]
    lines = [f"{path}: optimisation {name} ({robot} / {gait}), {d.method} minimising {d.metric}"
             + (f", {runs} independent runs a point" if runs > 1 else ""),
             "  free: " + ", ".join(f"{n} in [{lo:g}, {hi:g}]{' ' + u if u not in ('', '1') else ''}"
                                     for n, lo, hi, u in zip(d.free, d.low, d.high, d.units))]
    for p, lab in enumerate(d.labels):
        n_p = int((d.point == p).sum())
        if d.best_done[p]:
            xs = ", ".join(f"{n}={v:.4g}" for n, v in zip(d.free, d.best_x[p]))
            lines.append(f"  {lab}: {n_p} rollouts, best {d.metric} {d.best_cost[p]:.4g} at {xs}")
        else:
            c = d.cost[d.point == p]
            best = f", best so far {np.min(c):.4g}" if c.size and np.isfinite(c).any() else ""
            lines.append(f"  {lab}: {n_p} rollouts stored, not finished{best}")
    lines.append(f"  archive: {len(d.cost)} samples ({int(np.isinf(d.cost).sum())} failed), "
                 f"{len(d.history.get('evals', []))} generations; complete={int(d.complete)}")
    try:
        v = json.loads(d.attrs["versions"])
        lines.append("  versions: " + ", ".join(f"{k} {v[k]}" for k in
                                                 ("gaitjax", "jax", "mujoco", "mujoco-mjx") if k in v))
    except ValueError:
        pass
    return lines


def compare_with_grid(opt_path: str, grid_path: str) -> list[str]:
    """Lines comparing each optimisation with the best cell of the matching grid panel."""
    from gaitjax.store.panels import panel_minima
    from gaitjax.store.sweep import read_results

    d = load_optimization(opt_path)
    x = d.free[0] if d.free else None
    y = d.free[1] if len(d.free) > 1 else None
    minima = panel_minima(grid_path, metric=d.metric, x=x, y=y)
    axes, _, _ = read_results(grid_path)
    cells = int(np.prod([len(axes[n]) for n in d.free if n in axes])) if d.free else 0
    out = []
    for pm in minima:
        p = match_point(d, pm.panel)
        head = ", ".join(f"{k}={v}" for k, v in pm.panel.items()) or "all"
        if p is None:
            out.append(f"{head}: no optimisation of these coordinates in {opt_path}")
            continue
        n_p = int((d.point == p).sum())
        best = float(np.min(d.cost[d.point == p])) if n_p else math.inf
        if pm.value is None:
            out.append(f"{head}: the grid has no valid cell; optimiser best {d.metric} {best:.4g}")
            continue
        k = evals_to_reach(d, p, pm.value)
        reach = (f"reached the grid's best after {k} rollouts" if k is not None
                 else "did not reach the grid's best")
        out.append(f"{head}: grid best {d.metric} {pm.value:.4g} over {cells} cells; optimiser best "
                   f"{best:.4g} in {n_p} rollouts; {reach}")
    return out


__all__ = ["compare_with_grid", "evals_to_reach", "info_lines"]
