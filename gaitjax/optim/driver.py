"""Host-side drivers: the ask/evaluate/tell loop, termination, restarts and the archive.

:func:`minimize` runs CMA-ES (optionally with IPOP or BIPOP restarts) and
:func:`minimize_nelder_mead` runs Nelder-Mead, both on a *batched* cost function::

    cost_fn(X: np.ndarray (k, n) float64) -> array-like (k,)     # costs, minimised

called once per generation (one batched rollout for the whole population). ``X`` holds
phenotypes: points inside the box bounds, if any (see :mod:`gaitjax.optim.bounds`). Costs may be
``inf`` or ``nan`` (a fallen or diverged gait): they rank last, are stored as ``+inf`` in the
archive and never reach the update arithmetic.

Everything evaluated is kept (the Minitaur seed maps cost of transport over the parameter space
from *all* samples, not only from the optimum): :class:`Archive` has every sample, its cost, its
generation and its restart; :class:`History` has one row per generation.

Precision: ``init``/``ask``/``tell`` run in float64 inside :func:`gaitjax.optim._precision.x64`
(``precision="float64"``, the default), which is entered only around those calls and restores the
previous setting; ``cost_fn`` is always called outside it, so float32 MJX code in the same process
is unaffected. ``precision="float32"`` keeps JAX's default dtype.

Example::

    import numpy as np
    from gaitjax.optim import minimize
    res = minimize(lambda X: np.sum(X**2, axis=1), x0=np.ones(5), sigma0=0.5, ftarget=1e-8)
    res.x, res.cost, res.evals, res.archive.samples.shape
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Any, Callable, Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax.errors import UserError
from gaitjax.optim import bounds as _bounds
from gaitjax.optim._precision import x64
from gaitjax.optim.cmaes import cmaes, default_popsize
from gaitjax.optim.lockstep import CostFn, evaluate_rows, run_steps, run_together, sent_costs
from gaitjax.optim.records import Archive, GenerationInfo, History, OptimizeResult, Recorder, Run
from gaitjax.optim.nelder_mead import REFLECT, nelder_mead
from gaitjax.optim.termination import RunMonitor, Termination

#: reasons that end the whole optimisation, not only one run
GLOBAL_STOPS = ("ftarget", "max_evals", "timeout", "callback", "max_restarts")


# ---------------------------------------------------------------------------------------------
# input checks (one-line UserErrors)
# ---------------------------------------------------------------------------------------------
def _check_x0(x0) -> np.ndarray:
    try:
        x = np.asarray(x0, dtype=np.float64)
    except (TypeError, ValueError):
        raise UserError(f"x0 must be a vector of numbers, got {x0!r}") from None
    if x.ndim != 1:
        raise UserError(f"x0 must be a 1-D vector of parameters, got shape {x.shape}")
    if x.size == 0:
        raise UserError("x0 is empty: the dimension must be at least 1 (no parameters to optimise)")
    if not np.all(np.isfinite(x)):
        raise UserError(f"x0 must be finite, got {x.tolist()}")
    return x


def _check_scale(v, n: int, what: str, positive: bool = True) -> np.ndarray:
    try:
        s = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise UserError(f"{what} must be a number or one number per parameter, got {v!r}") from None
    if s.ndim == 0:
        s = np.full(n, float(s))
    if s.shape != (n,):
        raise UserError(f"{what} has {s.size} values for {n} parameters")
    if not np.all(np.isfinite(s)):
        raise UserError(f"{what} must be finite, got {s.tolist()}")
    if positive and np.any(s <= 0):
        raise UserError(f"{what} must be positive, got {_fmt(s)}")
    if not positive and np.any(s == 0):
        raise UserError(f"{what} must be non-zero in every coordinate, got {_fmt(s)}")
    return s


def _fmt(s: np.ndarray) -> str:
    return f"{s[0]:g}" if np.all(s == s[0]) else str(s.tolist())


def _check_count(v, what: str, minimum: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < minimum:
        raise UserError(f"{what} must be an integer of at least {minimum}, got {v!r}")
    return int(v)


def _apply_overrides(p, overrides: Mapping[str, float] | None):
    if not overrides:
        return p
    fields = [f for f in p._fields if f != "weights"]
    bad = [k for k in overrides if k not in fields]
    if bad:
        raise UserError(f"unknown hyper-parameter {bad[0]!r}; valid: {', '.join(fields)}")
    dtype = getattr(p, fields[0]).dtype
    return p._replace(**{k: jnp.asarray(float(v), dtype=dtype) for k, v in overrides.items()})






@functools.lru_cache(maxsize=128)
def _compiled(kind: str, n: int, size: int, flag: bool):
    """A strategy and its jitted functions, built once per static configuration."""
    if kind == "cmaes":
        s = cmaes(n, popsize=size, active=flag)
    else:
        s = nelder_mead(n, repeats=size, speculative=flag)

    def ask_at(key, g, state, params):  # the generation's key is derived inside the jit
        return s.ask(jax.random.fold_in(key, g), state, params)

    return s, jax.jit(ask_at), jax.jit(s.tell), jax.jit(s.mask)


def _precision(precision: str) -> bool:
    if precision not in ("float64", "float32"):
        raise UserError(f"precision must be 'float64' or 'float32', got {precision!r}")
    return precision == "float64"


# ---------------------------------------------------------------------------------------------
# CMA-ES
# ---------------------------------------------------------------------------------------------
def minimize(cost_fn: CostFn, x0, sigma0, *, eval_batch: int | None = None,
             **options) -> OptimizeResult:
    """Minimise ``cost_fn`` with CMA-ES, one batched ``cost_fn`` call per generation.

    ``options`` are those of :func:`cmaes_steps` (bounds, popsize, restarts, budget, seed, ...).

    Args:
      cost_fn: ``(lambda, n) float64 -> (lambda,)`` costs; non-finite allowed (ranks last).
      x0, sigma0: see :func:`cmaes_steps`.
      eval_batch: if set, ``cost_fn`` always receives exactly this many rows (a population is
        cut into chunks, the last padded with copies of its last row whose costs are dropped:
        neither archived nor counted). Restarts change lambda; a fixed batch lets a compiled
        MJX evaluator be reused instead of compiled once per population size.

    Returns:
      :class:`OptimizeResult` with the archive of every sample.
    """
    if eval_batch is not None:
        eval_batch = _check_count(eval_batch, "eval_batch", 1)
    steps = cmaes_steps(x0, sigma0, **options)
    return run_steps(steps, lambda P: evaluate_rows(cost_fn, P, eval_batch))


def cmaes_steps(x0, sigma0, *, bounds=None, names: Sequence[str] | None = None,
                popsize: int | None = None, active: bool = True, restarts: str | None = None,
                max_restarts: int = 9, incpopsize: float = 2.0, max_evals: float = math.inf,
                ftarget: float = -math.inf, timeout: float = math.inf,
                termination: Termination | None = None, params: Mapping[str, float] | None = None,
                seed: int = 0, callback: Callable[[GenerationInfo], Any] | None = None,
                precision: str = "float64"):
    """CMA-ES as a generator: it yields each generation's population (phenotypes, (lambda, n)
    float64), is sent back its costs (non-finite allowed: they rank last), and returns the
    :class:`OptimizeResult`. :func:`minimize` drives one with a cost function; :func:`run_together`
    drives several at once, so that independent runs share one batched evaluation.

    Args:
      x0: initial mean (n,), inside ``bounds``; or a callable ``rng -> (n,)`` (a
        ``np.random.Generator``) drawn anew for every (re)start.
      sigma0: initial step size, scalar or one per coordinate (n,) (> 0). A good choice is about
        a quarter of the range in which the optimum is expected.
      bounds: ``(lo, hi)`` scalars or per-parameter sequences (``None``/``inf`` for an open side);
        enforced by the transformation of :mod:`gaitjax.optim.bounds`.
      names: parameter names for error messages (e.g. ``["ellipse.period", "ellipse.lag"]``).
      popsize: lambda of the first run; default ``4 + floor(3 ln n)``.
      active: active CMA (negative weights), the default of [H16] and pycma.
      restarts: ``None`` (one run), ``"ipop"`` (each restart doubles lambda, Auger & Hansen 2005)
        or ``"bipop"`` (Hansen 2009): after the first run (default lambda, counted as a small
        run), a "large" IPOP run (lambda doubled each time, sigma0) follows whenever the small
        runs have used at least as many evaluations as the large ones, otherwise a "small" run
        with ``lambda = floor(lambda0 (lambda_L / lambda0)^(U1^2))`` (lambda_L: the last large
        lambda), ``sigma = sigma0 10^(-2 U2)`` and at most half the large runs' evaluations
        (U1, U2 uniform in [0, 1]).
      max_restarts: restarts after the first run (for BIPOP: large-regime restarts; small runs are
        not counted, as in pycma).
      incpopsize: lambda multiplier per IPOP / large restart.
      max_evals, ftarget, timeout: global budget (evaluations), target cost (stop once a cost
        ``<= ftarget`` is seen), wall-clock limit in seconds (checked after each generation).
      termination: per-run tests, :class:`~gaitjax.optim.termination.Termination` (pycma-like).
      params: overrides of scalar CMA-ES hyper-parameters, e.g. ``{"c_1": 0.01}``.
      seed: seeds the JAX sampling key and the restart draws; the same seed gives the same run.
      callback: called with a :class:`GenerationInfo` after every generation; ``True`` stops.
      precision: ``"float64"`` (default; see module doc) or ``"float32"``.

    Raises:
      UserError: an empty or non-finite ``x0``, ``sigma0 <= 0``, bad bounds (``lo >= hi``),
        ``x0`` outside the bounds, ``popsize < 2``, an unknown ``restarts`` mode.
    """
    t_start = time.monotonic()
    use64 = _precision(precision)
    rng = np.random.default_rng(seed)
    x0_fn = x0 if callable(x0) else None
    x_first = _check_x0(x0_fn(rng) if x0_fn else x0)
    n = x_first.size
    box = _bounds.make_box(bounds, n, names)
    _bounds.check_inside(box, x_first, names)
    s0 = _check_scale(sigma0, n, "sigma0")
    lam0 = default_popsize(n) if popsize is None else _check_count(popsize, "the population size", 2)
    mode = "none" if restarts is None else str(restarts).lower()
    if mode not in ("none", "ipop", "bipop"):
        raise UserError(f"restarts must be None, 'ipop' or 'bipop', got {restarts!r}")
    max_restarts = _check_count(max_restarts, "max_restarts", 0)
    if not incpopsize > 1:
        raise UserError(f"incpopsize must be greater than 1, got {incpopsize!r}")
    term = Termination() if termination is None else termination
    base_key = jax.random.PRNGKey(int(seed))
    rec = Recorder(n)
    runs: list[Run] = []
    stop: tuple[str, ...] = ()
    budget = {"small": 0, "large": 0}
    last_large_popsize = lam0
    n_large = 0  # large-regime restarts so far (IPOP doublings)
    irun = 0
    while True:
        # ---- choose this run's configuration (restart policy) ----
        max_gen = None
        sig = s0
        if irun == 0:
            regime, lam = "first", lam0
        elif mode == "ipop":
            regime, lam = "ipop", int(round(lam0 * incpopsize**irun))
        elif budget["small"] < budget["large"]:
            regime = "small"
            u1, u2 = rng.uniform(), rng.uniform()
            lam = int(math.floor(lam0 * (last_large_popsize / lam0) ** (u1**2)))
            sig = s0 * 10.0 ** (-2.0 * u2)
            max_gen = max(1, int(math.ceil(0.5 * budget["large"] / lam)))
        else:
            n_large += 1
            regime, lam = "large", int(round(lam0 * incpopsize**n_large))
        x_run = x_first if irun == 0 else (_check_x0(x0_fn(rng)) if x0_fn else x_first)
        if irun > 0 and x0_fn:
            _bounds.check_inside(box, x_run, names)
        run_term = term
        if max_gen is not None:
            default_mg = term.resolved(n, lam).max_generations
            run_term = dataclasses.replace(term, max_generations=min(default_mg, max_gen))

        strat, ask, tell, _ = _compiled("cmaes", n, lam, bool(active))
        with x64(use64):
            p = _apply_overrides(strat.default_params(), params)
            state = strat.init(_bounds.to_geno(box, x_run), sig, p)
            sigma_scalar = float(state.sigma)
        monitor = RunMonitor(run_term, n, lam, sig, sigma_scalar)
        run_key = jax.random.fold_in(base_key, irun)
        evals_before = rec.evals
        run_best = math.inf
        g = 0
        reasons: list[str] = []
        global_reason = None
        while True:
            with x64(use64):
                X = ask(run_key, g, state, p)
                Xn = np.asarray(X)
            P = _bounds.to_pheno(box, Xn)
            costs = sent_costs((yield P), P.shape[0])
            rec.samples(P, costs, g, irun)
            with x64(use64):
                state = tell(state, X, costs, p)
                s = jax.device_get(state)
            f_sorted = np.sort(costs)
            run_best = min(run_best, float(f_sorted[0]))
            mean_p = _bounds.to_pheno(box, np.asarray(s.mean, dtype=np.float64))
            cond = float((np.max(s.D) / np.min(s.D)) ** 2)
            rec.row(irun, g, lam, costs, s.sigma, mean_p, cond)
            g += 1
            reasons = monitor.update(f_sorted, s)
            if rec.best_cost <= ftarget:
                global_reason = "ftarget"
            elif rec.evals >= max_evals:
                global_reason = "max_evals"
            elif time.monotonic() - t_start >= timeout:
                global_reason = "timeout"
            elif callback is not None and callback(GenerationInfo(
                    irun, g - 1, rec.evals, rec.best_cost, lam, float(s.sigma))):
                global_reason = "callback"
            if reasons or global_reason:
                break
        run_evals = rec.evals - evals_before
        runs.append(Run(irun, regime, lam, sigma_scalar, g, run_evals, run_best, mean_p,
                        tuple(reasons)))
        # BIPOP accounting (Hansen 2009, as pycma): the first run counts as a small one
        if regime in ("small", "first"):
            budget["small"] += run_evals
        else:
            budget["large"] += run_evals
            last_large_popsize = lam
        if global_reason is None and mode == "none":
            stop = tuple(reasons)
            break
        if global_reason is None and mode != "none":
            restarts_done = irun if mode == "ipop" else n_large
            next_is_large = mode == "ipop" or not budget["small"] < budget["large"]
            if next_is_large and restarts_done >= max_restarts:
                global_reason = "max_restarts"
        if global_reason is not None:
            stop = tuple(reasons) + (global_reason,)
            break
        irun += 1

    best_run = runs[rec.best_run] if rec.best_x is not None else runs[-1]
    x_best = rec.best_x if rec.best_x is not None else x_first
    return OptimizeResult(
        x=x_best, cost=rec.best_cost, x_mean=best_run.x_mean, evals=rec.evals,
        generations=sum(r.generations for r in runs), stop=stop, runs=tuple(runs),
        archive=rec.archive(), history=rec.history(), wall_time=time.monotonic() - t_start,
        method="cmaes")


# ---------------------------------------------------------------------------------------------
# Nelder-Mead
# ---------------------------------------------------------------------------------------------
def minimize_nelder_mead(cost_fn: CostFn, x0, step, *, eval_batch: int | str | None = None,
                         **options) -> OptimizeResult:
    """Minimise ``cost_fn`` with Nelder-Mead (see :mod:`gaitjax.optim.nelder_mead`).

    ``options`` are those of :func:`nelder_mead_steps` (bounds, repeats, budget, ...).

    Args:
      cost_fn: ``(k, n) float64 -> (k,)`` costs; ``k`` is the number of candidates of the step
        (n + 1 for the initial simplex, 1 to 4 per iteration, n for a shrink) times ``repeats``.
        With ``repeats > 1``, a candidate's trials are consecutive rows: give them different
        noise (e.g. different rollout keys).
      x0, step: see :func:`nelder_mead_steps`.
      eval_batch: as for :func:`minimize`; ``"auto"`` takes the strategy's static batch
        (``max(n + 1, 4) * repeats``), so ``cost_fn`` always gets one shape.
    """
    if eval_batch == "auto":
        n = _check_x0(x0).size
        r = _check_count(options.get("repeats", 1), "repeats (trials per candidate)", 1)
        eval_batch = _compiled("nelder_mead", n, r, bool(options.get("speculative", True)))[0].batch
    elif eval_batch is not None:
        eval_batch = _check_count(eval_batch, "eval_batch", 1)
    steps = nelder_mead_steps(x0, step, **options)
    return run_steps(steps, lambda P: evaluate_rows(cost_fn, P, eval_batch))


def nelder_mead_steps(x0, step, *, bounds=None, names: Sequence[str] | None = None,
                      repeats: int = 1, speculative: bool = True,
                      max_iterations: int | None = None, max_evals: float = math.inf,
                      ftarget: float = -math.inf, timeout: float = math.inf,
                      xatol: float = 1e-4, fatol: float = 1e-4,
                      params: Mapping[str, float] | None = None,
                      callback: Callable[[GenerationInfo], Any] | None = None,
                      precision: str = "float64"):
    """Nelder-Mead as a generator, like :func:`cmaes_steps`: it yields each step's candidates
    (phenotypes, ``(k, n)``, possibly ``k = 0``), with a candidate's ``repeats`` trials in
    consecutive rows, is sent their costs and returns the :class:`OptimizeResult`.

    Args:
      x0: first vertex (n,), inside ``bounds``.
      step: initial simplex edge, scalar or per coordinate (non-zero; its sign is the direction):
        the vertices are ``x0`` and ``x0 + step_i e_i``. Small keeps the search local.
      bounds, names: as for :func:`minimize`.
      repeats: trials per candidate, averaged (the RHex seed uses 2).
      speculative: evaluate an iteration's four trial points in one batch (default) or one at a
        time (the textbook evaluation count).
      max_iterations: default ``200 n`` (as scipy).
      max_evals, ftarget, timeout: global budget, target cost, wall-clock limit (s).
      xatol, fatol: stop when every vertex is within ``xatol`` (max-norm, genotype) of the best
        one and every vertex cost within ``fatol`` of the best cost (scipy's test).
      params: overrides of ``rho``, ``chi``, ``gamma``, ``sigma``.
      callback: as for :func:`minimize`.

    Returns:
      :class:`OptimizeResult`; its archive holds every evaluated trial (padding excluded).

    Raises:
      UserError: an empty or non-finite ``x0``, a zero step, ``repeats < 1``, bad bounds.
    """
    t_start = time.monotonic()
    use64 = _precision(precision)
    x = _check_x0(x0)
    n = x.size
    box = _bounds.make_box(bounds, n, names)
    _bounds.check_inside(box, x, names)
    st = _check_scale(step, n, "the initial simplex step", positive=False)
    r = _check_count(repeats, "repeats (trials per candidate)", 1)
    max_it = 200 * n if max_iterations is None else _check_count(max_iterations, "max_iterations", 1)
    strat, ask, tell, mask = _compiled("nelder_mead", n, r, bool(speculative))
    with x64(use64):
        p = _apply_overrides(strat.default_params(), params)
        state = strat.init(_bounds.to_geno(box, x), st, p)
    rec = Recorder(n)
    key = jax.random.PRNGKey(0)
    g = 0
    reasons: tuple[str, ...] = ()
    while not reasons:
        with x64(use64):
            X = ask(key, g, state, p)
            m = np.asarray(mask(state))
            Xn = np.asarray(X)
        P = _bounds.to_pheno(box, Xn[m])
        c = sent_costs((yield P), P.shape[0])
        full = np.full(Xn.shape[0], np.inf)
        full[m] = c
        rec.samples(P, c, g, 0, track_best=False)  # every trial is archived
        with x64(use64):
            state = tell(state, X, full, p)
            s = jax.device_get(state)
        # the best is judged on trial-averaged costs, as tell does (not on a lucky single trial)
        rec.best_cost = float(s.best_cost)
        rec.best_x = _bounds.to_pheno(box, np.asarray(s.best_x, dtype=np.float64))
        simplex = np.asarray(s.simplex, dtype=np.float64)
        diam = float(np.max(np.abs(simplex[1:] - simplex[0])))
        rec.row(0, g, int(c.size), c.reshape(-1, r).mean(axis=1), diam,
                _bounds.to_pheno(box, simplex[0]), math.nan)
        g += 1
        out: list[str] = []
        fs = np.asarray(s.costs, dtype=np.float64)
        if int(s.phase) == REFLECT and diam <= xatol and np.all(np.isfinite(fs)) \
                and float(np.max(np.abs(fs[1:] - fs[0]))) <= fatol:
            out.append("xatol_fatol")
        if int(s.iteration) >= max_it:
            out.append("max_iterations")
        if rec.best_cost <= ftarget:
            out.append("ftarget")
        if rec.evals >= max_evals:
            out.append("max_evals")
        if time.monotonic() - t_start >= timeout:
            out.append("timeout")
        if callback is not None and callback(GenerationInfo(0, g - 1, rec.evals, rec.best_cost,
                                                            int(c.size), diam)):
            out.append("callback")
        reasons = tuple(out)
    best_vertex = _bounds.to_pheno(box, np.asarray(s.simplex[0], dtype=np.float64))
    run = Run(0, "nm", strat.batch, float(np.max(np.abs(st))), g, rec.evals, rec.best_cost,
              best_vertex, reasons)
    return OptimizeResult(
        x=rec.best_x if rec.best_x is not None else x, cost=rec.best_cost, x_mean=best_vertex,
        evals=rec.evals, generations=g, stop=reasons, runs=(run,), archive=rec.archive(),
        history=rec.history(), wall_time=time.monotonic() - t_start, method="nelder_mead")


def minimize_many(cost_fn: CostFn, runs: Sequence[Mapping[str, Any]], *,
                  method: str = "cmaes") -> list[OptimizeResult]:
    """Several independent optimisations whose populations share one ``cost_fn`` call a round.

    ``runs`` holds one keyword dict per optimisation: ``x0`` and ``sigma0`` (CMA-ES) or ``x0``
    and ``step`` (Nelder-Mead), plus any option of :func:`cmaes_steps` /
    :func:`nelder_mead_steps`; give each CMA-ES run its own ``seed``. ``cost_fn`` gets the rows
    of every running optimisation stacked, ``(sum of k_i, n)``, and returns their costs.

    Example (eight seeds of CMA-ES in one batch per generation)::

        res = minimize_many(f, [dict(x0=np.ones(5), sigma0=0.5, seed=s) for s in range(8)])
    """
    if method not in ("cmaes", "nelder_mead", "nelder-mead"):
        raise UserError(f"method must be 'cmaes' or 'nelder-mead', got {method!r}")
    if not runs:
        raise UserError("minimize_many needs at least one run")
    steps = []
    for kw in runs:
        kw = dict(kw)
        x0 = kw.pop("x0")
        steps.append(cmaes_steps(x0, kw.pop("sigma0"), **kw) if method == "cmaes"
                     else nelder_mead_steps(x0, kw.pop("step"), **kw))

    def evaluate(pops, ids):
        costs = evaluate_rows(cost_fn, np.concatenate(pops))
        return np.split(costs, np.cumsum([len(p) for p in pops])[:-1])

    return run_together(steps, evaluate)


__all__ = ["Archive", "GenerationInfo", "History", "OptimizeResult", "Run", "cmaes_steps",
           "minimize", "minimize_many", "minimize_nelder_mead", "nelder_mead_steps", "run_steps",
           "run_together"]
