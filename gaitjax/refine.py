"""Gradient refinement of a gait's continuous parameters through the differentiable MJX rollout.

``gaitjax refine SPEC [--from OPT.h5]`` starts at each optimisation point's best (or at the
spec's ``init`` values) and takes ``steps`` optax steps on the expected cost, estimated as the
mean over ``seeds`` rollouts that differ in their random initial perturbation (the same keys at
every step: common random numbers).

The gradient is taken in *forward* mode (``jax.jacfwd``: one tangent per free parameter). MJX's
Newton solver iterates in a ``while_loop``, which reverse mode cannot differentiate when
``opt.iterations > 1``; forward mode can, and with a handful of free parameters it costs no more.

Through contact the gradient of one rollout is not the gradient of the expected cost: contact
switches make the rollout's cost piecewise smooth with jumps, so per-seed gradients scatter
widely. The noise is measured and stored: the per-seed gradients' mean and standard deviation at
every step, and at the start a central finite difference of the seed-averaged cost to compare
the mean gradient with. A step whose cost or gradient is not finite (a seed fell: CoT = inf) is
not taken; the learning rate is halved instead.

Costs are minimised; parameters move in box-normalised coordinates u = (x - low) / (high - low),
projected back into [0, 1] after every step.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from gaitjax.errors import UserError
from gaitjax.store.refine import write_refine
from gaitjax.sweep.spec import Spec


@dataclass
class RefineResult:
    label: str
    x: np.ndarray  #: (steps + 1, n) parameters after each step (row 0: the start)
    cost: np.ndarray  #: (steps + 1,) mean cost over the seeds at each row of x
    cost_std: np.ndarray
    grad_mean: np.ndarray  #: (steps + 1, n) mean per-seed gradient d cost / d x
    grad_std: np.ndarray  #: (steps + 1, n) standard deviation of the per-seed gradients
    n_finite: np.ndarray  #: (steps + 1,) seeds with a finite cost
    lr: np.ndarray  #: (steps + 1,) learning rate used for the step from this row
    fd_grad: np.ndarray  #: (n,) central finite difference of the mean cost at the start
    fd_h: np.ndarray  #: (n,) its step per parameter
    taken: np.ndarray  #: (steps,) whether each step was taken

    @property
    def best(self) -> tuple[np.ndarray, float]:
        c = np.where(np.isfinite(self.cost), self.cost, np.inf)
        i = int(np.argmin(c))
        return self.x[i], float(self.cost[i])


class GradEvaluator:
    """``f(X (S, n), keys (S, 2)) -> (cost (S,), jac (S, n))``: per-seed cost of the metric and
    its forward-mode gradient with respect to the free parameters ``names``; every other
    parameter takes its value in ``base`` (or its default). The compiled function depends only
    on (evaluator, names, metric): evaluators for other base values share it."""

    def __init__(self, ev, base: dict[str, float], names, metric: str):
        self.ev, self.names, self.metric = ev, list(names), metric
        all_names = [s.name for s in ev.param_set.specs]
        for n in list(self.names) + list(base):
            if n not in all_names:
                raise UserError(f"unknown parameter {n!r}")
        self._base = np.array([base.get(s.name, s.default_number) for s in ev.param_set.specs],
                              np.float32)
        self._f = _grad_fn(ev, tuple(self.names), metric)

    def __call__(self, X, keys):
        c, j = self._f(np.asarray(X, np.float32), keys, self._base)
        return np.asarray(c, np.float64), np.asarray(j, np.float64)


_GRAD_FNS: dict = {}


def _grad_fn(ev, names: tuple, metric: str):
    key = (id(ev), names, metric)
    if key in _GRAD_FNS:
        return _GRAD_FNS[key][1]
    import jax

    from gaitjax.params import nest

    specs = [s.name for s in ev.param_set.specs]
    pos = [specs.index(n) for n in names]
    dtype = ev.dtype

    def one(x, key, base):
        vec = base.astype(dtype).at[np.array(pos)].set(x.astype(dtype))
        c = ev.run(nest({n: vec[i] for i, n in enumerate(specs)}), key, record=False)[metric]
        return c, c

    def per_seed(x, key, base):
        jac, c = jax.jacfwd(one, has_aux=True)(x, key, base)
        return c, jac

    f = jax.jit(jax.vmap(per_seed, in_axes=(0, 0, None)))
    _GRAD_FNS[key] = (ev, f)  # keep ev alive so its id is not reused
    return f


def refine_point(gev: GradEvaluator, x0, lo, hi, *, steps: int, lr: float, seeds: int,
                 seed: int, fd_rel: float = 1e-3, label: str = "", verbose: bool = False,
                 optimizer: str = "adam") -> RefineResult:
    """Refine ``x0`` (n,) inside the box [lo, hi] by ``steps`` optax steps (see module doc)."""
    import optax

    from gaitjax.rollout import rollout_keys

    if steps < 0 or seeds < 1 or not lr > 0:
        raise UserError(f"refine: steps >= 0, seeds >= 1 and lr > 0 are needed (got steps={steps}, "
                        f"seeds={seeds}, lr={lr:g})")
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    span = hi - lo
    n = len(span)
    keys = rollout_keys(seed, np.arange(seeds))
    make = {"adam": optax.adam, "sgd": optax.sgd}
    if optimizer not in make:
        raise UserError(f"refine: unknown optimizer {optimizer!r} (valid: {', '.join(make)})")

    def measure(x):
        X = np.repeat(np.asarray(x, float)[None], seeds, axis=0)
        c, jac = gev(X, keys)
        fin = np.isfinite(c) & np.all(np.isfinite(jac), axis=1)
        cm = float(np.mean(c)) if np.all(np.isfinite(c)) else math.inf
        cs = float(np.std(c)) if np.all(np.isfinite(c)) else math.inf
        gm = np.mean(jac[fin], axis=0) if fin.any() else np.full(n, np.nan)
        gs = np.std(jac[fin], axis=0) if fin.any() else np.full(n, np.nan)
        return cm, cs, gm, gs, int(fin.sum())

    # finite-difference check of the mean gradient at the start (same seeds)
    h = fd_rel * span
    fd = np.zeros(n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = h[j]
        xp, xm = np.clip(x0 + e, lo, hi), np.clip(x0 - e, lo, hi)
        cp, *_ = measure(xp)
        cm_, *_ = measure(xm)
        fd[j] = (cp - cm_) / (xp[j] - xm[j]) if xp[j] != xm[j] else np.nan

    rows_x, rows = [np.array(x0, float)], [measure(x0)]
    lrs, taken = [lr], []
    u = (np.asarray(x0, float) - lo) / span
    rate = lr
    opt = make[optimizer](learning_rate=lambda count: rate)  # noqa: B023 - read at each update
    state = opt.init(u)
    for k in range(steps):
        cm, cs, gm, gs, nf = rows[-1]
        if not (math.isfinite(cm) and np.all(np.isfinite(gm)) and nf == seeds):
            taken.append(False)  # a seed fell or the gradient is not finite: no step
            rate *= 0.5
            x_new = rows_x[-1]
        else:
            g_u = gm * span  # d cost / d u
            upd, state = opt.update(g_u, state, u)
            u_new = np.clip(np.asarray(optax.apply_updates(u, upd)), 0.0, 1.0)
            taken.append(True)
            u = u_new
            x_new = lo + u * span
        rows_x.append(np.array(x_new, float))
        rows.append(measure(x_new) if taken[-1] else rows[-1])
        lrs.append(rate)
        if verbose:
            c = rows[-1][0]
            print(f"gaitjax: refine {label} step {k + 1}/{steps}: cost {c:.4g}, "
                  f"x = {np.array2string(x_new, precision=4)}", file=sys.stderr, flush=True)
    arr = lambda i: np.array([r[i] for r in rows])  # noqa: E731
    return RefineResult(label=label, x=np.array(rows_x), cost=arr(0), cost_std=arr(1),
                        grad_mean=arr(2), grad_std=arr(3), n_finite=arr(4), lr=np.array(lrs),
                        fd_grad=fd, fd_h=h, taken=np.array(taken, bool))


def start_points(spec: Spec, start: str | None = None) -> list[np.ndarray]:
    """Where each outer point's refinement starts: the spec's init, or the best of the
    optimisation file ``start`` at that point (UserError: not an optimisation of these free
    parameters, or a point without a finished, finite best). Reads files only: nothing is
    compiled."""
    from gaitjax.optimize.run import outer_points
    from gaitjax.store.optimization import load_optimization, match_point

    names = list(spec.free_names)
    pts = outer_points(spec)
    starts = [np.array([f.init for f in spec.free]) for _ in pts]
    if start is None:
        return starts
    d = load_optimization(start)
    if d.free != names:
        raise UserError(f"{start}: its free parameters {d.free} differ from the spec's {names}")
    for p, (label, vals) in enumerate(pts):
        coords = {}
        for ax in spec.axes:
            v = vals[ax.param]
            coords[ax.param] = (ax.labels[int(np.flatnonzero(ax.values == v)[0])]
                                if ax.labels is not None else v)
        q = match_point(d, coords) if spec.axes else 0
        if q is None or not d.best_done[q] or not np.isfinite(d.best_cost[q]):
            raise UserError(f"{start}: no finished optimisation with a finite best for {label}")
        starts[p] = d.best_x[q]
    return starts


def run_refine(spec: Spec, out: str, *, start: str | None = None, steps: int = 20,
               lr: float = 0.02, seeds: int = 8, optimizer: str = "adam",
               verbose: bool = False) -> list[RefineResult]:
    """Refine every outer point of an optimisation spec; write ``out`` (HDF5)."""
    from gaitjax.optimize.run import outer_points
    from gaitjax.registry import get_evaluator
    from gaitjax.versions import versions

    if not spec.is_optimization:
        raise UserError(f"{spec.path or '<spec>'}: has no [[free]] parameters to refine")
    from gaitjax.store.tmpfiles import refuse_spec

    refuse_spec(out, spec.path)
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent) or not os.access(parent, os.W_OK):
        raise UserError(f"{out}: directory {parent} does not exist or is not writable")
    names = list(spec.free_names)
    lo = np.array([f.low for f in spec.free])
    hi = np.array([f.high for f in spec.free])
    pts = outer_points(spec)
    starts = start_points(spec, start)
    ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
    results = []
    t0 = time.perf_counter()
    for p, (label, vals) in enumerate(pts):
        gev = GradEvaluator(ev, {**spec.fixed, **vals}, names, spec.optimize.metric)
        r = refine_point(gev, starts[p], lo, hi, steps=steps, lr=lr, seeds=seeds,
                         seed=spec.seed, label=label, verbose=verbose, optimizer=optimizer)
        results.append(r)
    wall = time.perf_counter() - t0
    write_refine(out, {"spec": spec.text, "metric": spec.optimize.metric, "optimizer": optimizer,
                       "lr": lr, "steps": steps, "seeds": seeds, "start": start or "spec init",
                       "versions": versions(), "wall_s": wall}, names, results)
    return results


def summary_lines(r: RefineResult, names, metric: str) -> list[str]:
    """Human-readable lines: start, best, gradient noise and the finite-difference check."""
    x_best, c_best = r.best
    fmt = lambda x: ", ".join(f"{n}={v:.4g}" for n, v in zip(names, x))  # noqa: E731
    snr = np.abs(r.grad_mean[0]) / np.where(r.grad_std[0] > 0, r.grad_std[0], np.nan)
    lines = [f"{r.label}: start {metric} {r.cost[0]:.4g} (+- {r.cost_std[0]:.2g} over seeds; "
             f"{int(r.n_finite[0])} of them with a finite {metric} and gradient) at "
             f"{fmt(r.x[0])}; best {c_best:.4g} at {fmt(x_best)} "
             f"({'improved' if c_best < r.cost[0] else 'no improvement'}; "
             f"{int(r.taken.sum())}/{len(r.taken)} steps taken)"]
    for j, n in enumerate(names):
        lines.append(f"  d{metric}/d{n} at start: mean over seeds {r.grad_mean[0][j]:.4g}, std "
                     f"{r.grad_std[0][j]:.4g} (|mean|/std {snr[j]:.2f}); central difference of "
                     f"the mean cost (h={r.fd_h[j]:.2g}) {r.fd_grad[j]:.4g}")
    return lines
