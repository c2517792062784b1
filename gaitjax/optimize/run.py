"""``gaitjax optimize``, the run: tune a spec's free parameters with CMA-ES or Nelder-Mead.

An optimisation spec is a sweep spec with ``[[free]]`` parameters (box-bounded) and an
``[optimize]`` table (see :mod:`gaitjax.sweep.spec`). Its ``[[axes]]``, if any, form an outer
grid: one optimisation per grid point (the Minitaur seed optimises each left/right symmetry
separately). The optimisations of all outer points run together, and with ``instances = K``
each point has K independent runs (own seeds and start points, the point's ``max_evals`` split
between them): every round, the populations of all of them are one batched rollout of the
spec's robot and gait, padded to one fixed batch so that a single compiled function serves every
round (and every restart, whose larger populations are cut into batches of that size).

A failed rollout (a fall, a divergence, no progress: cost inf) ranks after every finite cost,
as the optimisers require; among failed ones the optimiser is shown how long the robot stayed
upright and how far it went (:func:`ranking_costs`), so that a search started among falls is
led towards gaits that stand. The archive keeps the true cost (inf).

Everything evaluated is kept, as the Minitaur seed uses every CMA-ES sample to map CoT over the
parameter space: the archive has every sample's parameters, cost, generation, restart, outer
point and all its metrics (``fell``, ``distance``, ``speed``, ...).

The results file (netCDF-4, ``gaitjax_kind = "optimize"``) is laid out, written and read by
:mod:`gaitjax.store.optimization`: every sample with its metrics, one row per generation, the
best of each outer point.

Noisy costs (a spec with ``[replicates] n``): every sample the optimiser asks for is
evaluated ``n`` times (independent keys, fresh ``[randomize]`` draws), all in the round's one
batch, and the optimiser sees one statistic of them (:func:`replicate_objective`, the
``[optimize] objective``): the mean (or median) over the surviving rollouts times
``1 + survival_penalty x (fraction failed)``, or a quantile with failed rollouts +inf. The
archive keeps that cost and, per sample, each float metric's mean over the survivors (flags: the
fraction of rollouts with the flag set, so ``failed`` is one minus the survival). ``max_evals``
counts samples: the rollouts are ``n`` times more.

Nelder-Mead's starts (``[optimize] starts``): with ``"box"`` (the default) run 0 of a point
starts at ``init`` and the others uniform in the box; with ``"perturbed"`` *every* run starts at
``init`` plus a Gaussian of standard deviation ``perturb`` x (high - low) per coordinate, clipped
to the box (:func:`perturbed_start`; its stream, :func:`start_seed`, follows from the spec's
seed, the point and the run, so a resume replays it), as the RHex seed's experimenter started
each descent from a variation of the hand-made gait. No run is left unperturbed, so that the
runs are alike and their successes a rate. A draw whose gait is invalid at the start (a tangled
PLH, :func:`start_validator`) is re-drawn, never scored.

The reported best is never a lucky draw: when the runs are done, each point's best sample is
re-evaluated on ``[optimize] reevaluate`` fresh rollouts (keys and draws of another seed
stream) and reported with its mean, bootstrap interval and survival
(:func:`gaitjax.stats.reduce_replicates`), stored in the ``best`` group as ``reeval_*``.

Like a sweep, the file is written as the optimisation goes (each generation's rows flushed, then
marked done) and is never left unreadable by a killed process: storage is preallocated, so
writes change raw data only. Interrupted (SIGINT/SIGTERM after the generation in flight, or a
kill), the same command resumes it: the optimiser is deterministic given the spec's seed, so it
is replayed from the stored costs without simulating again (the replayed samples are checked
against the stored ones) until it reaches the first generation not stored. ``stop_after`` (the
CLI's ``--stop-after``) pauses a run the same way on purpose, after a wall-clock limit, so that a
budget too large for one sitting is spent over several calls.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from dataclasses import dataclass

import numpy as np

from gaitjax.errors import UserError
from gaitjax.store import optimization as store
from gaitjax.store.optimization import PointResult
from gaitjax.sweep.spec import Spec


@dataclass
class OptimizeReport:
    path: str
    method: str
    metric: str
    points: list[PointResult]
    computed: int  #: rollouts simulated by this call
    replayed: int  #: rollouts served from the file (resume)
    evaluated: int  #: rollouts the device ran, padding included
    batch: int  #: the fixed batch of the compiled evaluator
    interrupted: bool
    wall_s: float
    already_complete: bool = False
    reevaluated: int = 0  #: rollouts re-evaluating the runs' bests (fresh keys), not in computed
    paused: bool = False  #: stopped by ``stop_after`` (``interrupted`` too): the file resumes


def instance_seed(seed: int, point: int, instance: int) -> int:
    """The seed of run ``instance`` at outer point ``point``: the spec's seed plus the point for
    the first run (as with one run a point), a hash of all three for the others."""
    if instance == 0:
        return int(seed) + int(point)
    return int(np.random.SeedSequence([int(seed), int(point), int(instance)]).generate_state(1)[0]
               % 2**31)


def _start(x0: np.ndarray, lo: np.ndarray, span: np.ndarray, instance: int, restart_from: str):
    """Where a CMA-ES run (and its restarts) starts: ``init`` everywhere, or, with
    ``restart_from = "random"``, the first run of the first instance at init and every other
    start uniform in the box."""
    if restart_from != "random":
        return x0
    calls: list[int] = []

    def start(rng):
        calls.append(1)
        if instance == 0 and len(calls) == 1:
            return x0
        return lo + rng.random(len(lo)) * span

    return start


#: re-draws of a perturbed start whose gait is invalid (a tangled PLH) before giving up
START_TRIES = 100


def perturbed_start(x0, lo, hi, scale: float, seed: int, valid=None, tries: int = START_TRIES):
    """A Nelder-Mead start near ``x0``: ``x0 + scale (hi - lo) z``, z standard normal per
    coordinate (``np.random.default_rng(seed)``, so reproducible from the seed), clipped to
    ``[lo, hi]``. A draw that ``valid(x)`` refuses (a tangled PLH) is re-drawn from the same
    stream, up to ``tries`` times (then UserError). Returns (x, draws used)."""
    x0, lo, hi = (np.asarray(a, np.float64) for a in (x0, lo, hi))
    rng = np.random.default_rng(int(seed))
    for k in range(1, tries + 1):
        x = np.clip(x0 + scale * (hi - lo) * rng.standard_normal(x0.shape), lo, hi)
        if valid is None or valid(x):
            return x, k
    raise UserError(f"no valid start in {tries} perturbations of init by {scale:g} x range "
                    "(every draw was refused: a smaller [optimize] perturb?)")


def start_validator(ev, base: dict, names):
    """``x -> bool``: the gait's ``valid`` flag of its initial state for the free values ``x``
    over ``base`` (the clock gait: its PLH is not tangled), on the host; None for a gait
    without one."""
    gait = ev.gait
    if gait.valid is None:
        return None
    import jax

    from gaitjax.params import nest

    def ok(x) -> bool:
        full = ev.param_set.fill({**base, **dict(zip(names, map(float, x)))}, ev.dtype)
        st = gait.init(nest(full)[gait.name], jax.random.PRNGKey(0))
        return bool(np.asarray(gait.valid(st)))

    return ok


def start_seed(seed: int, point: int, instance: int) -> int:
    """The seed of run ``instance``'s perturbed start at outer point ``point`` (a stream of its own)."""
    return int(np.random.SeedSequence([int(seed), int(point), int(instance), 0x57A27]).generate_state(1)[0])


class _Point:
    """The bookkeeping of one outer point's optimisation: what each of its runs evaluated, one
    segment of archive rows a round (the runs' rows interleave), and its best so far."""

    def __init__(self, index: int, label: str, base: dict, row0: int):
        self.index, self.label, self.base, self.row0 = index, label, base, row0
        self.row = row0
        self.best = math.inf
        self.gen = 0
        self.segments: list[tuple[int, int, np.ndarray, np.ndarray, dict]] = []  # i, r, X, c, mets

    def add(self, i: int, r: int, X: np.ndarray, costs: np.ndarray, mets: dict) -> None:
        self.segments.append((i, r, X, costs, mets))
        fin = costs[np.isfinite(costs)]
        if fin.size:
            self.best = min(self.best, float(fin.min()))

    def of_run(self, i: int) -> list[tuple[int, int, np.ndarray, np.ndarray, dict]]:
        return [sg for sg in self.segments if sg[0] == i]

    def result(self, mine, metric_names) -> PointResult:
        rows = sorted(self.segments, key=lambda sg: sg[1])  # archive order
        allc = np.concatenate([sg[3] for sg in rows]) if rows else np.zeros(0)
        ib = _best_row(allc)
        if ib is not None:
            allx = np.concatenate([sg[2] for sg in rows])
            bm = {k: np.concatenate([sg[4][k] for sg in rows])[ib] for k in metric_names}
            x, cost = allx[ib], float(allc[ib])
        else:
            bm, x, cost = {}, np.asarray(mine[0][1].x), math.inf
        stop: list[str] = []
        for _, r in mine:
            stop += [s for s in r.stop if s not in stop]
        return PointResult(self.index, self.label, x, cost, int(self.row - self.row0),
                           int(sum(r.generations for _, r in mine)), tuple(stop), bm)


# ---------------------------------------------------------------------------------------------
# outer grid
# ---------------------------------------------------------------------------------------------
def outer_points(spec: Spec) -> list[tuple[str, dict[str, float]]]:
    """(label, {param: value}) of every outer grid point, C order (one point without axes)."""
    if not spec.axes:
        return [("all", {})]
    idx = np.stack(np.unravel_index(np.arange(spec.size), spec.shape), axis=1)
    out = []
    for row in idx:
        vals, parts = {}, []
        for ax, k in zip(spec.axes, row):
            vals[ax.param] = float(ax.values[k])
            shown = ax.labels[k] if ax.labels is not None else f"{ax.values[k]:g}"
            parts.append(f"{ax.param}={shown}")
        out.append((", ".join(parts), vals))
    return out


def _capacity(spec: Spec, n: int) -> tuple[int, int]:
    """(archive rows, first population) to preallocate for each optimisation."""
    from gaitjax.optim import default_popsize

    o = spec.optimize
    K = o.instances  # each run stops after the generation that reaches its share of max_evals
    share = -(-o.max_evals // K)
    if o.method == "cmaes":
        lam0 = o.popsize or default_popsize(n)
        biggest = lam0 * (2 ** 9 if o.restarts != "none" else 1)  # IPOP/BIPOP: 9 restarts at most
        return o.max_evals + K * min(biggest, max(share, lam0)), lam0
    # Nelder-Mead evaluates n + 1 vertices once, then 4 trial points per iteration (a shrink: n):
    # the batch follows the iterations, the rare larger steps are cut into several batches
    return o.max_evals + K * max(n + 1, 4) * o.repeats, 4 * o.repeats


def round_batch(jobs: int, first_population: int, replicates: int, cap: int) -> int:
    """Rollouts in the one compiled batch that serves every round: all ``jobs`` runs' first
    populations, each sample ``replicates`` rollouts, rounded up to a multiple of 8, at most
    ``cap`` (larger rounds are cut into several batches). Counting the replicates matters on a
    GPU, where a round's wall time is set by how many batches it takes, not their size."""
    return max(1, min(int(cap), int(math.ceil(max(1, jobs) * first_population * replicates / 8) * 8)))


# ---------------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------------
def run_optimize(spec: Spec, out: str, *, overwrite: bool = False, progress: bool = True,
                 verbose: bool = False, versions: dict | None = None,
                 stop_after: float | None = None) -> OptimizeReport:
    """Optimise ``spec``'s free parameters at every outer grid point; write ``out`` (HDF5).

    An existing file of the same spec is resumed (replayed from its stored costs) or, when
    complete, left alone; one of another spec is refused unless ``overwrite``.

    ``stop_after`` (s of wall clock from this call's start, compile included): once passed, the
    runs stop after the generation in flight and the file is left as an interrupt leaves it
    (its rows stored, no best, not complete), so that the same call resumes it. Unlike
    ``[optimize] timeout``, which ends the runs (their bests re-evaluated and stored) and is part
    of the spec, it cuts one call, not the optimisation: a budget too large for one sitting (a
    time-limited GPU job, say) is spent over several calls to the same file.
    """
    import jax

    from gaitjax.batch import BatchEvaluator, OutOfMemory
    from gaitjax.optim import Termination, cmaes_steps, nelder_mead_steps, run_together
    from gaitjax.registry import get_evaluator
    from gaitjax.sweep.memory import cap_per_device
    from gaitjax.signals import StopFlag
    from gaitjax.versions import versions as _versions

    if not spec.is_optimization:
        raise UserError(f"{spec.path or '<spec>'}: has no [[free]] parameters to optimise "
                        "(run it with 'gaitjax sweep')")
    t_start = time.perf_counter()
    o = spec.optimize
    n = len(spec.free)
    cap, gen0 = _capacity(spec, n)
    pts = outer_points(spec)
    f = store.open_optimization(out, spec, pts, cap, versions or _versions(), overwrite)
    names = list(spec.free_names)
    lo = np.array([fr.low for fr in spec.free])
    hi = np.array([fr.high for fr in spec.free])
    x0 = np.array([fr.init for fr in spec.free])
    span = hi - lo
    try:
        if int(f.attrs["complete"]):
            res = store.read_best(f, [lab for lab, _ in pts])
            return OptimizeReport(out, o.method, o.metric, res, 0, 0, 0, 0, False,
                                  time.perf_counter() - t_start, already_complete=True)
        ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
        was = store.read_stored(f)
        done_rows, stored_x, stored_cost = was.done, was.x, was.cost
        stored_metrics, hist_row, best_done = was.metrics, was.history_rows, was.best_done

        counters = {"computed": 0, "replayed": 0, "evaluated": 0, "reevaluated": 0}
        results: list = [None] * len(pts)  # every point gets its PointResult below
        interrupted = False
        bar = None
        if progress and not verbose:
            from tqdm.auto import tqdm

            bar = tqdm(total=o.max_evals * len(pts), unit="rollout", desc=spec.name,
                       file=sys.stderr, dynamic_ncols=True)
        K = o.instances
        n_rep = spec.n_replicates
        noisy = spec.replicated or bool(spec.randomize)
        budgets = [o.max_evals // K + (1 if i < o.max_evals % K else 0) for i in range(K)]
        with StopFlag("the generation in flight") as stop:
            # every point not finished by an earlier run, each with its K independent runs
            live: list[_Point] = []
            stored = store.read_best(f, [lab for lab, _ in pts]) if best_done.any() else []
            for p, (label, point_vals) in enumerate(pts):
                if best_done[p]:  # finished by an earlier run of this command
                    results[p] = stored[p]
                    if bar is not None:
                        bar.update(min(o.max_evals, results[p].evals))
                    continue
                live.append(_Point(p, label, {**spec.fixed, **point_vals}, p * cap))
            jobs: list[tuple[_Point, int]] = [(pt, i) for pt in live for i in range(K)]
            # one compiled batch for every round: the first round's rollouts (all runs' first
            # populations x the replicates of each sample), at most the device's cap; larger
            # rounds are cut into batches
            batch = round_batch(len(jobs), gen0, n_rep, cap_per_device(jax.default_backend()))
            bev = BatchEvaluator(ev)
            per_device = [max(1, math.ceil(batch / bev.n_devices))]  # halved on out-of-memory

            paused = [False]

            def make_callback(pt: _Point, i: int):
                def callback(info):
                    pt.gen += 1
                    if (stop_after is not None and not stop.stop
                            and time.perf_counter() - t_start >= stop_after):
                        stop.stop = paused[0] = True  # as an interrupt: the file resumes
                    if bar is not None:
                        bar.set_postfix_str(f"{pt.label} gen {pt.gen} best {pt.best:.4g}",
                                            refresh=False)
                    elif verbose:
                        run = f"run {i} " if K > 1 else ""
                        print(f"gaitjax: {pt.label}: {run}restart {info.restart} gen "
                              f"{info.generation + 1}: {info.evals} evals, best {o.metric} "
                              f"{pt.best:.4g}, sigma {info.sigma:.3g}", file=sys.stderr,
                              flush=True)
                    return stop.stop
                return callback

            steps = []
            for pt, i in jobs:
                common = dict(bounds=(lo, hi), names=names, max_evals=budgets[i],
                              timeout=o.timeout or math.inf, callback=make_callback(pt, i))
                if o.method == "cmaes":
                    steps.append(cmaes_steps(
                        _start(x0, lo, span, i, o.restart_from), o.sigma0 * span,
                        popsize=o.popsize or None,
                        restarts=None if o.restarts == "none" else o.restarts,
                        seed=instance_seed(spec.seed, pt.index, i),
                        termination=Termination(max_generations=o.generations or None), **common))
                elif o.starts == "perturbed":  # every run from init perturbed, tangles re-drawn
                    x_i, _ = perturbed_start(x0, lo, hi, o.perturb, start_seed(spec.seed, pt.index, i),
                                             start_validator(ev, pt.base, names))
                    steps.append(nelder_mead_steps(x_i, o.sigma0 * span, repeats=o.repeats,
                                                   max_iterations=o.generations or None,
                                                   **common))
                else:
                    x_i = _start(x0, lo, span, i, "random")(
                        np.random.default_rng(instance_seed(spec.seed, pt.index, i)))
                    steps.append(nelder_mead_steps(x_i, o.sigma0 * span, repeats=o.repeats,
                                                   max_iterations=o.generations or None,
                                                   **common))

            def evaluate(pops, ids):
                """One round: every running optimisation's population, in one batched rollout
                (rows already stored by an earlier run are served from the file)."""
                segs = []  # (job, first row, X, replayed); an empty population counts as stored
                for X, j in zip(pops, ids):
                    pt, i = jobs[j]
                    X = np.asarray(X, dtype=np.float64)
                    k = len(X)
                    r = pt.row
                    if r + k > pt.row0 + cap:
                        raise RuntimeError("archive capacity exceeded")  # guarded by max_evals
                    replay = bool(done_rows[r:r + k].all())
                    if replay and not np.allclose(stored_x[r:r + k], X, rtol=1e-9, atol=1e-12):
                        raise UserError(
                            f"{out}: cannot resume: the optimiser's replay differs from the "
                            f"stored run at evaluation {r - pt.row0} of point {pt.label!r} (other "
                            "package versions?); use --overwrite to start again")
                    segs.append((j, r, X, replay))
                    pt.row = r + k
                todo = [sg for sg in segs if not sg[3]]
                if todo:
                    Xs = np.concatenate([sg[2] for sg in todo])
                    rows = np.concatenate([np.arange(sg[1], sg[1] + len(sg[2])) for sg in todo])
                    base = {name: np.concatenate([np.full(len(sg[2]), jobs[sg[0]][0].base[name])
                                                  for sg in todo])
                            for name in live[0].base}
                    flat = base | {name: Xs[:, j] for j, name in enumerate(names)}
                    # keyed by archive row: a resumed run reproduces every rollout exactly
                    flat, keys = replicate_rows(spec, flat, rows)
                    try:
                        done = bev.evaluate(bev.rows(flat, keys), per_device[0])
                    except OutOfMemory as e:
                        raise UserError(f"{out}: {e}") from None
                    mets_all, per_device[0] = done.metrics, done.per_device
                    if noisy:
                        mets_all = reduce_samples(mets_all, len(Xs), spec, bev.metrics)
                    counters["computed"] += len(Xs) * n_rep
                    counters["evaluated"] += done.evaluated
                computed_at = 0
                out_costs = []
                for j, r, X, replay in segs:
                    pt, i = jobs[j]
                    k = len(X)
                    if replay:
                        costs = stored_cost[r:r + k]
                        mets = {m: v[r:r + k] for m, v in stored_metrics.items()}
                        counters["replayed"] += k
                    else:
                        mets = {m: v[computed_at:computed_at + k] for m, v in mets_all.items()}
                        computed_at += k
                        c = np.asarray(mets[o.metric], dtype=np.float64)
                        costs = np.where(np.isfinite(c), c, np.inf)
                        store.write_rows(f, r, X, costs, pt.index, mets)
                    pt.add(i, r, X, costs, mets)
                    if bar is not None:
                        bar.update(k)
                    out_costs.append(ranking_costs(costs, mets, spec.duration))
                return out_costs

            runs = run_together(steps, evaluate)
            finished = []
            for pt in live:
                mine = [(i, runs[j]) for j, (q, i) in enumerate(jobs) if q is pt]
                nrow = pt.row - pt.row0
                if sum(len(r.archive.costs) for _, r in mine) != nrow:
                    raise RuntimeError(f"archive rows of {pt.label!r} do not match the runs")
                store.write_columns(f, pt.row0, archive_columns(pt, mine))
                finished.append((pt, mine, pt.result(mine, list(stored_metrics))))
            if not stop.stop:
                reevaluate_best(spec, bev, finished, names, per_device[0], counters)
            for pt, mine, pr in finished:
                results[pt.index] = pr
                if stop.stop and any("callback" in r.stop for _, r in mine):
                    interrupted = True  # rows are stored; history and best come with the resume
                    continue
                hist_row = store.write_history(f, hist_row, pt.index, history_columns(pt, mine))
                store.write_best(f, pt.index, pr)
                if verbose or bar is None:
                    _say_point(pr, names, o.metric)
        if bar is not None:
            bar.close()
            for pr in results:
                _say_point(pr, names, o.metric)
        if not interrupted and len(results) == len(pts):
            f.attrs["complete"] = np.int8(1)
        f.flush()
        return OptimizeReport(out, o.method, o.metric, results, counters["computed"],
                              counters["replayed"], counters["evaluated"], per_device[0] * bev.n_devices, interrupted,
                              time.perf_counter() - t_start, reevaluated=counters["reevaluated"],
                              paused=interrupted and paused[0])
    finally:
        f.close()


def _say_point(pr: PointResult, names, metric) -> None:
    xs = ", ".join(f"{n}={v:.4g}" for n, v in zip(names, pr.x))
    r = pr.reeval
    again = ""
    if r and r.get("n"):
        again = (f"; re-evaluated on {int(r['n'])} fresh rollouts: mean {r['mean']:.4g} "
                 f"[{r['mean_lo']:.4g}, {r['mean_hi']:.4g}], survival {r['survival']:.0%}")
    print(f"gaitjax: {pr.label}: best {metric} {pr.cost:.4g} at {xs} after {pr.evals} samples,"
          f" {pr.generations} generations (stop: {', '.join(pr.stop) or '-'}){again}",
          file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# noisy costs: replicates of every sample, and the best re-evaluated
# ---------------------------------------------------------------------------------------------
def replicate_rows(spec: Spec, flat: dict, rows: np.ndarray):
    """(flat parameters, keys) of the rollouts of archive rows ``rows``: one per row, or with
    ``[replicates] n`` n per row (row-major: row i's replicates are rollouts i*n .. i*n+n-1),
    each with its own key and ``[randomize]`` draws (numbered row * n + replicate)."""
    from gaitjax.rollout import replicate_keys, rollout_keys
    from gaitjax.sweep.grid import draws

    rows = np.asarray(rows, dtype=np.int64)
    if not (spec.replicated or spec.randomize):
        return flat, rollout_keys(spec.seed, rows)
    n = spec.n_replicates
    rep = {k: np.repeat(np.asarray(v), n) if np.ndim(v) else v for k, v in flat.items()}
    rr, ri = np.repeat(rows, n), np.tile(np.arange(n, dtype=np.int64), len(rows))
    rep.update(draws(spec.randomize, spec.seed, rr * n + ri))
    return rep, replicate_keys(spec.seed, rr, ri)


def survival_penalised(stat, survival, penalty: float = 1.0):
    """A statistic over the surviving replicates made a cost: ``stat x (1 + penalty x fraction
    failed)`` (the ``mean`` and ``median`` objectives; arrays or scalars)."""
    return stat * (1.0 + penalty * (1.0 - survival))


def replicate_objective(costs: np.ndarray, alive: np.ndarray, objective: str = "mean",
                        quantile: float = 0.75, penalty: float = 1.0) -> np.ndarray:
    """One cost per sample from its replicates' costs ``(k, n)`` (``alive``: not failed).

    ``mean`` / ``median``: the statistic over the surviving rollouts with a finite cost, times
    ``1 + penalty * (1 - survival)`` (inf without one); ``quantile``: the ``quantile`` of all n
    costs with failed rollouts at +inf (so it is inf once more than ``1 - quantile`` of them
    fail: the survival penalty is built in).
    """
    c = np.asarray(costs, np.float64)
    ok = np.asarray(alive, bool) & np.isfinite(c)
    if objective == "quantile":
        return np.quantile(np.where(ok, c, np.inf), quantile, axis=-1, method="inverted_cdf")
    n_ok = ok.sum(-1)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a row without survivors: inf below
        if objective == "median":
            stat = np.nanmedian(np.where(ok, c, np.nan), axis=-1)
        else:
            stat = np.where(ok, c, 0.0).sum(-1) / n_ok
    surv = np.asarray(alive, bool).mean(-1)
    return np.where(n_ok > 0, survival_penalised(stat, surv, penalty), np.inf)


def reduce_samples(mets: dict, k: int, spec: Spec, metric_specs) -> dict:
    """Per-sample metrics from ``k * n`` replicate rollouts: the optimised metric becomes the
    objective (:func:`replicate_objective`); other floats their mean over the survivors;
    flags the fraction of the rollouts with the flag set."""
    n = spec.n_replicates
    o = spec.optimize
    alive = (np.asarray(mets["failed"]).reshape(k, n) == 0) if "failed" in mets else np.ones((k, n), bool)
    kinds = {m.name: m.kind for m in metric_specs}
    out = {}
    for name, v in mets.items():
        a = np.asarray(v, np.float64).reshape(k, n)
        if name == o.metric:
            out[name] = replicate_objective(a, alive, o.objective, o.quantile, o.survival_penalty)
        elif kinds.get(name) == "flag":
            out[name] = a.mean(-1)
        else:
            ok = alive & np.isfinite(a)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[name] = np.where(ok.any(-1), np.where(ok, a, 0.0).sum(-1) / ok.sum(-1),
                                     np.nan)
    return out


def candidate_costs(costs: np.ndarray, repeats: int) -> np.ndarray:
    """Each archive row's candidate cost: with Nelder-Mead's ``repeats`` trials per candidate
    (consecutive rows), the mean of its trials (inf if one is), so that a run's best is the
    candidate the method itself ranks best, not its luckiest single trial; the costs as they
    are for ``repeats = 1`` (or rows not in whole candidates)."""
    c = np.asarray(costs, np.float64)
    if repeats <= 1 or c.size % repeats:
        return c
    blocks = c.reshape(-1, repeats)
    mean = np.where(np.all(np.isfinite(blocks), 1), blocks.mean(1), np.inf)
    return np.repeat(mean, repeats)


def reeval_seed(seed: int, stage: int = 0) -> int:
    """The seed of the re-evaluation rollouts: a stream no sample of the run used (``stage`` 1:
    the report stream after a selection among several candidates, ``[optimize] select``)."""
    words = [int(seed), 0x5EED] + ([int(stage)] if stage else [])
    return int(np.random.SeedSequence(words).generate_state(1)[0] % 2**31)


def top_rows(costs: np.ndarray, X: np.ndarray, k: int) -> list[int]:
    """The rows of the ``k`` lowest finite costs with distinct parameters (a CMA-ES archive can
    hold one point twice), lowest first; fewer where fewer are finite."""
    c = np.asarray(costs, dtype=np.float64)
    out: list[int] = []
    for r in np.argsort(np.where(np.isfinite(c), c, np.inf), kind="stable"):
        if not np.isfinite(c[r]) or len(out) == k:
            break
        if not any(np.array_equal(X[r], X[q]) for q in out):
            out.append(int(r))
    return out


def _reevaluate(spec: Spec, bev, jobs, names, per_device: int, counters, seed: int):
    """Evaluate each ``(point, run index, slot, x)`` of ``jobs`` on ``[optimize] reevaluate``
    fresh rollouts of stream ``seed`` (one batch for all); returns ``(reduced, survival,
    score)``: per job the reductions of :func:`gaitjax.stats.reduce_replicates`, the surviving
    fraction and the selection score, mean x (1 + survival_penalty x fraction failed)."""
    from gaitjax import stats
    from gaitjax.rollout import rollout_keys
    from gaitjax.sweep.grid import draws

    R = spec.optimize.reevaluate
    K = spec.optimize.instances
    S = spec.optimize.select
    m = len(jobs)
    base_names = list(jobs[0][0].base)
    flat = {name: np.concatenate([np.full(R, pt.base[name]) for pt, *_ in jobs])
            for name in base_names}
    for j, name in enumerate(names):
        flat[name] = np.repeat([x[j] for *_, x in jobs], R)
    # fresh rollouts numbered by (point, run, candidate slot, rollout): with one candidate a run
    # (select = 1) the numbering of the files written before selection existed
    runs = np.concatenate([((pt.index * K + i) * S + slot) * R + np.arange(R)
                           for pt, i, slot, _ in jobs])
    flat.update(draws(spec.randomize, seed, runs))
    done = bev.evaluate(bev.rows(flat, rollout_keys(seed, runs)), per_device)
    counters["reevaluated"] += m * R
    counters["evaluated"] += done.evaluated
    cost = np.asarray(done.metrics[spec.optimize.metric], np.float64).reshape(m, R)
    alive = (np.asarray(done.metrics["failed"]).reshape(m, R) == 0
             if "failed" in done.metrics else np.ones((m, R), bool))
    ok = alive & np.isfinite(cost)
    level = spec.replicates.level if spec.replicates is not None else 0.95
    resamples = spec.replicates.resamples if spec.replicates is not None else 2000
    red = stats.reduce_replicates(np.where(ok, cost, 0.0), ok, resamples=resamples, seed=seed,
                                  level=level)
    survival = alive.mean(axis=1)
    score = survival_penalised(red["mean"], survival, spec.optimize.survival_penalty)
    return red, survival, np.where(np.isfinite(score), score, np.inf)


def reevaluate_best(spec: Spec, bev, finished, names, per_device: int, counters) -> None:
    """Re-evaluate each independent run's best sample (for Nelder-Mead the best candidate by its
    trials' mean, :func:`candidate_costs`) on ``[optimize] reevaluate`` fresh rollouts (one
    batch for every run of every point) and fill ``pr.runs``; each point reports the run whose
    best re-evaluates lowest (``pr.x``, ``pr.reeval``), never a lucky draw.

    With ``[optimize] select = k > 1`` a run's best is chosen, not assumed: its ``k`` best
    distinct samples are re-evaluated (one stream), the lowest score (mean x (1 +
    survival_penalty x fraction failed)) is the run's best, and that one is re-evaluated again
    on rollouts of another stream for the interval reported, so that the report is not the
    lowest of ``k`` noisy re-evaluations.

    ``finished``: ``[(point, its runs [(instance, RunResult)], PointResult)]``.
    """
    R = spec.optimize.reevaluate
    S = spec.optimize.select
    cands = []  # (point, pr, instance, run) for every run with a finite sample
    pools = []  # per entry of cands: [(row's x, its cost, its metrics)] of its top S samples
    for pt, mine, pr in finished:
        for i, _ in mine:
            segs = pt.of_run(i)
            if not segs:
                continue
            X = np.concatenate([sg[2] for sg in segs])
            c = np.concatenate([sg[3] for sg in segs])
            c = candidate_costs(c, spec.optimize.repeats if spec.optimize.method == "nelder-mead" else 1)
            rows = top_rows(c, X, S if R > 0 else 1)
            pool = [(X[r], float(c[r]), {k: np.concatenate([sg[4][k] for sg in segs])[r]
                                         for k in segs[0][4]}) for r in rows]
            if pool:
                x, cost, mets = pool[0]
            else:
                x, cost, mets = np.full(len(names), np.nan), math.inf, {}
            pr.runs.append({"x": x, "cost": cost, "reeval": {}, "metrics": mets})
            if pool:
                cands.append((pt, pr, i, pr.runs[-1]))
                pools.append(pool)
    if not cands or R <= 0:
        return
    keys = ("mean", "mean_lo", "mean_hi", "median", "median_lo", "median_hi")
    if S > 1:  # the selection: every candidate of every run on the first stream
        jobs = [(pt, i, slot, x) for (pt, _, i, _), pool in zip(cands, pools)
                for slot, (x, _, _) in enumerate(pool)]
        _, _, score = _reevaluate(spec, bev, jobs, names, per_device, counters, reeval_seed(spec.seed))
        at = 0
        for (pt, pr, i, run), pool in zip(cands, pools):
            slot = int(np.argmin(score[at:at + len(pool)]))
            at += len(pool)
            run["x"], run["cost"], run["metrics"] = pool[slot][0], pool[slot][1], pool[slot][2]
            run["selected_from"] = len(pool)
    # the report: each run's (chosen) best on fresh rollouts
    jobs = [(pt, i, 0, run["x"]) for pt, _, i, run in cands]
    red, survival, score = _reevaluate(spec, bev, jobs, names, per_device, counters,
                                       reeval_seed(spec.seed, stage=1 if S > 1 else 0))
    best: dict[int, tuple[float, int]] = {}
    for j, (pt, pr, i, run) in enumerate(cands):
        run["reeval"] = {"n": float(R), "survival": float(survival[j]),
                         **{k: float(red[k][j]) for k in keys}}
        if pt.index not in best or score[j] < best[pt.index][0]:
            best[pt.index] = (float(score[j]), j)
    for pidx, (_, j) in best.items():
        pt, pr, i, run = cands[j]
        pr.x, pr.cost, pr.reeval = np.asarray(run["x"]), float(run["cost"]), dict(run["reeval"])
        if run["metrics"]:
            pr.metrics = dict(run["metrics"])


#: how a failed rollout (cost inf) is ranked for the optimiser: after every finite cost, and
#: among failed ones by how long the robot stayed upright, then by how far it went, so that a
#: search started in a region of falls is led towards gaits that stand (the archive and the
#: results keep the true cost, inf)
FAIL_RANK = 1e12


def ranking_costs(costs: np.ndarray, mets: dict, duration: float) -> np.ndarray:
    """The costs the optimiser ranks: ``costs`` where finite, else ``FAIL_RANK`` plus a
    penalty in [0, 2] for the share of the horizon spent fallen and the lack of progress."""
    costs = np.asarray(costs, dtype=np.float64)
    bad = ~np.isfinite(costs)
    if not bad.any():
        return costs
    up = np.nan_to_num(np.asarray(mets.get("time_upright", np.zeros_like(costs)), float), nan=0.0)
    dist = np.nan_to_num(np.asarray(mets.get("distance", np.zeros_like(costs)), float), nan=-1.0)
    pen = (1.0 - np.clip(up / duration, 0.0, 1.0)) + 0.5 * (1.0 - np.tanh(np.clip(dist, -5, 5)))
    return np.where(bad, FAIL_RANK * (1.0 + 0.1 * pen), costs)


def _true_history(h, costs: np.ndarray):
    """The driver's history with best / median / best_so_far recomputed from the true costs
    (the driver saw the ranking costs)."""
    ends = np.asarray(h.evals, dtype=np.int64)
    starts = np.concatenate([[0], ends[:-1]])
    best, med = [], []
    for a, b in zip(starts, ends):
        c = costs[a:b]
        best.append(float(np.min(c)) if c.size else math.inf)
        med.append(float(np.median(c)) if c.size else math.inf)
    best = np.array(best)
    return h._replace(best=best, median=np.array(med), best_so_far=np.minimum.accumulate(best))


def _best_row(costs: np.ndarray):
    c = np.asarray(costs, dtype=np.float64)
    if not np.isfinite(c).any():
        return None
    return int(np.argmin(np.where(np.isfinite(c), c, np.inf)))


def archive_columns(pt: _Point, mine) -> dict[str, np.ndarray]:
    """Generation, restart and run index of each of the point's rows (the runs' rows
    interleave, one segment per round)."""
    nrow = pt.row - pt.row0
    cols = {k: np.full(nrow, -1, np.int32) for k in ("generation", "restart", "instance")}
    for i, r in mine:
        idx = np.concatenate([np.arange(sg[1], sg[1] + len(sg[2])) for sg in pt.of_run(i)]
                             + [np.zeros(0, np.int64)]) - pt.row0
        cols["generation"][idx] = r.archive.generation
        cols["restart"][idx] = r.archive.restart
        cols["instance"][idx] = i
    return cols


def history_columns(pt: _Point, mine) -> dict[str, np.ndarray]:
    """One row per generation of every run of the point, in evaluation order; ``evals`` counts
    the point's rollouts (all runs) up to that generation, ``best_so_far`` is the point's."""
    parts = []
    for i, r in mine:
        segs = pt.of_run(i)
        costs = np.concatenate([sg[3] for sg in segs] + [np.zeros(0)])
        evals = np.array([sg[1] + len(sg[2]) - pt.row0 for sg in segs], dtype=np.int64)
        parts.append((i, _true_history(r.history, costs), evals))
    inst = np.concatenate([np.full(len(h.evals), i) for i, h, _ in parts])
    evals = np.concatenate([e for _, _, e in parts])
    order = np.lexsort((inst, evals))
    cat = {k: np.concatenate([np.asarray(getattr(h, k)) for _, h, _ in parts])[order]
           for k in ("restart", "generation", "popsize", "best", "median", "sigma", "mean")}
    cols = {"evals": evals[order], "instance": inst[order]}
    cols |= {k: cat[k].astype(np.int64) for k in ("restart", "generation", "popsize")}
    cols |= {"best": cat["best"], "median": cat["median"],
             "best_so_far": np.minimum.accumulate(cat["best"]), "sigma": cat["sigma"],
             "mean": cat["mean"]}
    return cols
