"""``gaitjax optimize``: tune a spec's free parameters with CMA-ES or Nelder-Mead.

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

The results file (HDF5, ``gaitjax_kind = "optimize"``):

- ``archive/``: ``x`` (N, n) free-parameter values in their units, ``cost`` (N,), ``generation``,
  ``restart``, ``point`` (N,), ``done`` (N,) int8 and ``metrics/<name>`` (N,); N is preallocated
  (``capacity`` attribute) and rows are written in evaluation order;
- ``history/``: one row per generation: ``point``, ``restart``, ``generation``, ``evals``,
  ``best``, ``median``, ``best_so_far``, ``sigma``, ``mean`` (G, n), ``done``;
- ``best/``: per outer point ``x`` (P, n), ``cost``, ``evals``, ``stop`` (JSON), ``done`` and
  ``metrics/<name>``: the best gait of each optimisation;
- ``points/<param>``: the outer grid's values (P,), and attributes: the spec text and its
  content hash, versions, free parameter names, units and bounds, method, metric.

Like a sweep, the file is written as the optimisation goes (each generation's rows flushed, then
marked done) and is never left unreadable by a killed process: storage is preallocated, so
writes change raw data only. Interrupted (SIGINT/SIGTERM after the generation in flight, or a
kill), the same command resumes it: the optimiser is deterministic given the spec's seed, so it
is replayed from the stored costs without simulating again (the replayed samples are checked
against the stored ones) until it reaches the first generation not stored.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass, field

import h5py
import numpy as np

from gaitjax.errors import UserError
from gaitjax.sweep.spec import Spec

KIND = "optimize"


@dataclass
class PointResult:
    """The outcome of one optimisation (one outer grid point)."""

    index: int
    label: str
    x: np.ndarray
    cost: float
    evals: int
    generations: int
    stop: tuple[str, ...]
    metrics: dict = field(default_factory=dict)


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


# ---------------------------------------------------------------------------------------------
# the results file
# ---------------------------------------------------------------------------------------------
def _metrics(spec: Spec):
    """What each rollout of the spec's robot returns (a robot's own rollout may add metrics)."""
    from gaitjax.rollout import metrics_for

    return metrics_for(spec.robot)


def _create(path: str, spec: Spec, cap: int, versions: dict) -> None:
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        what = "is not a directory" if os.path.exists(parent) else "does not exist"
        raise UserError(f"{path}: directory {parent} {what}")
    if not os.access(parent, os.W_OK):
        raise UserError(f"{path}: directory {parent} is not writable")
    pts = outer_points(spec)
    P, n = len(pts), len(spec.free)
    N = cap * P
    tmp = os.path.join(parent, f".{os.path.basename(path)}.tmp-{os.getpid()}")
    try:
        with h5py.File(tmp, "w", track_order=True) as f:
            a = f.attrs
            a["gaitjax_kind"] = KIND
            a["spec"] = spec.text
            a["spec_name"] = spec.name
            a["spec_hash"] = spec.content_hash()
            a["spec_content"] = spec.content_json()
            a["versions"] = json.dumps(versions, sort_keys=True)
            a["robot"], a["gait"] = spec.robot, spec.gait
            a["method"], a["metric"] = spec.optimize.method, spec.optimize.metric
            a["free"] = json.dumps(list(spec.free_names))
            a["free_units"] = json.dumps([f.spec.unit for f in spec.free])
            a["free_low"] = np.array([f.low for f in spec.free])
            a["free_high"] = np.array([f.high for f in spec.free])
            a["capacity"] = np.int64(cap)
            a["seed"] = np.int64(spec.seed)
            a["instances"] = np.int64(spec.optimize.instances)
            a["complete"] = np.int8(0)
            a["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
            pg = f.create_group("points")
            pg.create_dataset("label", data=np.array([lab for lab, _ in pts], dtype=h5py.string_dtype()))
            for ax in spec.axes:
                d = pg.create_dataset(ax.param, data=np.array([v[ax.param] for _, v in pts]))
                d.attrs["units"] = ax.spec.unit
                if ax.labels is not None:
                    d.attrs["labels"] = json.dumps(list(ax.labels))
            ag = f.create_group("archive")
            ag.create_dataset("x", shape=(N, n), dtype="f8", fillvalue=np.nan)
            ag.create_dataset("cost", shape=(N,), dtype="f8", fillvalue=np.inf)
            for k in ("generation", "restart", "point", "instance"):
                ag.create_dataset(k, shape=(N,), dtype="i4", fillvalue=-1)
            ag.create_dataset("done", shape=(N,), dtype="i1", fillvalue=0)
            am = ag.create_group("metrics")
            for m in _metrics(spec):
                fill = 0 if m.kind == "bool" else np.nan
                am.create_dataset(m.name, shape=(N,), dtype="i1" if m.kind == "bool" else "f8",
                                  fillvalue=fill).attrs["units"] = m.unit
            hg = f.create_group("history")
            for k in ("point", "instance", "restart", "generation", "evals", "popsize"):
                hg.create_dataset(k, shape=(N,), dtype="i8", fillvalue=-1)
            for k in ("best", "median", "best_so_far", "sigma"):
                hg.create_dataset(k, shape=(N,), dtype="f8", fillvalue=np.nan)
            hg.create_dataset("mean", shape=(N, n), dtype="f8", fillvalue=np.nan)
            hg.create_dataset("done", shape=(N,), dtype="i1", fillvalue=0)
            bg = f.create_group("best")
            bg.create_dataset("x", shape=(P, n), dtype="f8", fillvalue=np.nan)
            bg.create_dataset("cost", shape=(P,), dtype="f8", fillvalue=np.inf)
            bg.create_dataset("evals", shape=(P,), dtype="i8", fillvalue=0)
            bg.create_dataset("generations", shape=(P,), dtype="i8", fillvalue=0)
            bg.create_dataset("stop", shape=(P,), dtype=h5py.string_dtype(), fillvalue="")
            bg.create_dataset("done", shape=(P,), dtype="i1", fillvalue=0)
            bm = bg.create_group("metrics")
            for m in _metrics(spec):
                bm.create_dataset(m.name, shape=(P,), dtype="i1" if m.kind == "bool" else "f8",
                                  fillvalue=0 if m.kind == "bool" else np.nan)
        os.replace(tmp, path)
    except OSError as e:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise UserError(f"{path}: cannot create results file ({' '.join(str(e).split())})") from None


def _open(path: str, spec: Spec, cap: int, versions: dict, overwrite: bool) -> h5py.File:
    """Open (creating if needed) the results file for writing; refuse another spec's file."""
    if os.path.isdir(path):
        raise UserError(f"{path}: is a directory")
    if os.path.exists(path) and not overwrite:
        try:
            f = h5py.File(path, "r")
        except OSError as e:
            raise UserError(f"{path}: not a readable HDF5 file ({' '.join(str(e).split())[:120]});"
                            " it was left untouched (--overwrite replaces it)") from None
        with f:
            kind = f.attrs.get("gaitjax_kind")
            if kind != KIND:
                raise UserError(f"{path}: is not a gaitjax optimisation file; it was left untouched"
                                " (--overwrite replaces it)")
            if f.attrs.get("spec_hash") != spec.content_hash():
                from gaitjax.sweep.spec import diff_specs

                try:
                    keys = diff_specs(json.loads(f.attrs["spec_content"]), spec.content())
                except Exception:  # noqa: BLE001
                    keys = []
                raise UserError(f"{path}: was written by a different spec"
                                f"{' (differs in ' + ', '.join(keys) + ')' if keys else ''};"
                                " use --overwrite to replace it or another -o")
            if int(f.attrs.get("capacity", -1)) != cap:
                raise UserError(f"{path}: layout differs from this version's; use --overwrite")
    elif os.path.exists(path) and overwrite:
        os.remove(path)
    if not os.path.exists(path):
        _create(path, spec, cap, versions)
    try:
        return h5py.File(path, "r+")
    except OSError as e:
        raise UserError(f"{path}: cannot open for writing ({' '.join(str(e).split())[:120]})") from None


def is_optimization_file(path: str) -> bool:
    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("gaitjax_kind") == KIND
    except OSError:
        return False


# ---------------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------------
def run_optimize(spec: Spec, out: str, *, overwrite: bool = False, progress: bool = True,
                 verbose: bool = False, versions: dict | None = None) -> OptimizeReport:
    """Optimise ``spec``'s free parameters at every outer grid point; write ``out`` (HDF5).

    An existing file of the same spec is resumed (replayed from its stored costs) or, when
    complete, left alone; one of another spec is refused unless ``overwrite``.
    """
    import jax

    from gaitjax.batch import BatchEvaluator
    from gaitjax.optim import Termination, cmaes_steps, nelder_mead_steps, run_together
    from gaitjax.rollout import get_evaluator, rollout_keys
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
    f = _open(out, spec, cap, versions or _versions(), overwrite)
    pts = outer_points(spec)
    names = list(spec.free_names)
    lo = np.array([fr.low for fr in spec.free])
    hi = np.array([fr.high for fr in spec.free])
    x0 = np.array([fr.init for fr in spec.free])
    span = hi - lo
    try:
        if int(f.attrs["complete"]):
            res = _read_points(f, pts)
            return OptimizeReport(out, o.method, o.metric, res, 0, 0, 0, 0, False,
                                  time.perf_counter() - t_start, already_complete=True)
        ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
        A = f["archive"]
        done_rows = np.asarray(A["done"][:], bool)
        stored_x = np.asarray(A["x"][:])
        stored_cost = np.asarray(A["cost"][:])
        stored_metrics = {name: np.asarray(A["metrics"][name][:]) for name in A["metrics"]}
        H = f["history"]
        hist_row = int(np.asarray(H["done"][:], bool).sum())
        best_done = np.asarray(f["best"]["done"][:], bool)

        counters = {"computed": 0, "replayed": 0, "evaluated": 0}
        results: list = [None] * len(pts)  # every point gets its PointResult below
        interrupted = False
        bar = None
        if progress and not verbose:
            from tqdm.auto import tqdm

            bar = tqdm(total=o.max_evals * len(pts), unit="rollout", desc=spec.name,
                       file=sys.stderr, dynamic_ncols=True)
        K = o.instances
        budgets = [o.max_evals // K + (1 if i < o.max_evals % K else 0) for i in range(K)]
        with StopFlag("the generation in flight") as stop:
            # every point not finished by an earlier run, each with its K independent runs
            live: list[_Point] = []
            stored = _read_points(f, pts) if best_done.any() else []
            for p, (label, point_vals) in enumerate(pts):
                if best_done[p]:  # finished by an earlier run of this command
                    results[p] = stored[p]
                    if bar is not None:
                        bar.update(min(o.max_evals, results[p].evals))
                    continue
                live.append(_Point(p, label, {**spec.fixed, **point_vals}, p * cap))
            jobs: list[tuple[_Point, int]] = [(pt, i) for pt in live for i in range(K)]
            # one compiled batch for every round: the first round's rows (all runs' first
            # populations), at most the device's cap; larger rounds are cut into batches
            batch = max(1, min(cap_per_device(jax.default_backend()),
                               int(math.ceil(max(1, len(jobs)) * gen0 / 8) * 8)))
            bev = BatchEvaluator(ev)
            per_device = [max(1, math.ceil(batch / bev.n_devices))]  # halved on out-of-memory

            def make_callback(pt: _Point, i: int):
                def callback(info):
                    pt.gen += 1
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
                    done = bev.evaluate(bev.rows(flat, rollout_keys(spec.seed, rows)),
                                        per_device[0])
                    mets_all, per_device[0] = done.metrics, done.per_device
                    counters["computed"] += len(Xs)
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
                        _write_rows(f, r, X, costs, pt.index, mets)
                    pt.add(i, r, X, costs, mets)
                    if bar is not None:
                        bar.update(k)
                    out_costs.append(ranking_costs(costs, mets, spec.duration))
                return out_costs

            runs = run_together(steps, evaluate)
            for pt in live:
                mine = [(i, runs[j]) for j, (q, i) in enumerate(jobs) if q is pt]
                nrow = pt.row - pt.row0
                if sum(len(r.archive.costs) for _, r in mine) != nrow:
                    raise RuntimeError(f"archive rows of {pt.label!r} do not match the runs")
                _write_archive_meta(f, pt, mine)
                pr = pt.result(mine, list(stored_metrics))
                results[pt.index] = pr
                if stop.stop and any("callback" in r.stop for _, r in mine):
                    interrupted = True  # rows are stored; history and best come with the resume
                    continue
                hist_row = _write_history(f, hist_row, pt, mine)
                _write_best(f, pt.index, pr)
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
                              time.perf_counter() - t_start)
    finally:
        f.close()


def _say_point(pr: PointResult, names, metric) -> None:
    xs = ", ".join(f"{n}={v:.4g}" for n, v in zip(names, pr.x))
    print(f"gaitjax: {pr.label}: best {metric} {pr.cost:.4g} at {xs} after {pr.evals} rollouts,"
          f" {pr.generations} generations (stop: {', '.join(pr.stop) or '-'})", file=sys.stderr,
          flush=True)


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


def _write_rows(f, r: int, X, costs, p: int, mets: dict) -> None:
    """Write one generation's rows, flush, then mark them done and flush (kill-safe order)."""
    k = len(X)
    A = f["archive"]
    A["x"][r:r + k] = X
    A["cost"][r:r + k] = costs
    A["point"][r:r + k] = p
    for name in A["metrics"]:
        if name in mets:
            A["metrics"][name][r:r + k] = np.asarray(mets[name]).astype(A["metrics"][name].dtype)
    f.flush()
    A["done"][r:r + k] = 1
    f.flush()


def _write_archive_meta(f, pt: "_Point", mine) -> None:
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
    A = f["archive"]
    for k, v in cols.items():
        if k in A:  # files of an older version have no "instance"
            A[k][pt.row0:pt.row] = v
    f.flush()


def _write_history(f, row: int, pt: "_Point", mine) -> int:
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
    best = cat["best"]
    G = len(order)
    H = f["history"]
    s = slice(row, row + G)
    H["point"][s] = pt.index
    H["evals"][s] = evals[order]
    if "instance" in H:
        H["instance"][s] = inst[order]
    for k in ("restart", "generation", "popsize"):
        H[k][s] = cat[k].astype(np.int64)
    H["best"][s] = best
    H["median"][s] = cat["median"]
    H["best_so_far"][s] = np.minimum.accumulate(best)
    H["sigma"][s] = cat["sigma"]
    H["mean"][s] = cat["mean"]
    f.flush()
    H["done"][s] = 1
    f.flush()
    return row + G


def _write_best(f, p: int, pr: PointResult) -> None:
    B = f["best"]
    B["x"][p] = pr.x
    B["cost"][p] = pr.cost
    B["evals"][p] = pr.evals
    B["generations"][p] = pr.generations
    B["stop"][p] = json.dumps(list(pr.stop))
    for k, v in pr.metrics.items():
        B["metrics"][k][p] = np.asarray(v).astype(B["metrics"][k].dtype)
    f.flush()
    B["done"][p] = 1
    f.flush()


def _read_points(f, pts) -> list[PointResult]:
    B = f["best"]
    out = []
    for p, (label, _) in enumerate(pts):
        out.append(PointResult(p, label, np.asarray(B["x"][p]), float(B["cost"][p]),
                               int(B["evals"][p]), int(B["generations"][p]),
                               tuple(json.loads(B["stop"][p] or "[]")),
                               {k: B["metrics"][k][p] for k in B["metrics"]}))
    return out


# ---------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------
@dataclass
class OptimizationData:
    """An optimisation file read back (numpy)."""

    path: str
    method: str
    metric: str
    free: list[str]
    units: list[str]
    low: np.ndarray
    high: np.ndarray
    labels: list[str]
    point_values: dict[str, np.ndarray]
    point_coords: list[dict]  #: per point {axis: choice label or float}
    x: np.ndarray  #: (N, n) every stored sample (done rows only, evaluation order)
    cost: np.ndarray
    generation: np.ndarray
    restart: np.ndarray
    point: np.ndarray
    instance: np.ndarray  #: the independent run of its point each sample belongs to
    metrics: dict[str, np.ndarray]
    best_x: np.ndarray
    best_cost: np.ndarray
    best_evals: np.ndarray
    best_done: np.ndarray
    history: dict[str, np.ndarray]
    complete: bool


def load_optimization(path: str) -> OptimizationData:
    """Read an optimisation results file (UserError if it is not one)."""
    try:
        f = h5py.File(path, "r")
    except FileNotFoundError:
        raise UserError(f"{path}: file not found") from None
    except OSError as e:
        raise UserError(f"{path}: not a readable HDF5 file ({' '.join(str(e).split())[:120]})") from None
    with f:
        if f.attrs.get("gaitjax_kind") != KIND:
            raise UserError(f"{path}: is not a gaitjax optimisation file")
        A = f["archive"]
        done = np.asarray(A["done"][:], bool)
        H = f["history"]
        hd = np.asarray(H["done"][:], bool)
        P = f["points"]
        pv = {k: np.asarray(P[k][:]) for k in P if k != "label"}
        labs = {k: json.loads(P[k].attrs["labels"]) for k in pv if "labels" in P[k].attrs}
        npts = len(P["label"])
        coords = []
        for i in range(npts):
            c = {}
            for k, v in pv.items():
                if k in labs:  # choice values are 0, 1, ... in label order? map by value
                    c[k] = _label_of(f, k, float(v[i]), labs[k])
                else:
                    c[k] = float(v[i])
            coords.append(c)
        return OptimizationData(
            path=path, method=str(f.attrs["method"]), metric=str(f.attrs["metric"]),
            free=json.loads(f.attrs["free"]), units=json.loads(f.attrs["free_units"]),
            low=np.asarray(f.attrs["free_low"]), high=np.asarray(f.attrs["free_high"]),
            labels=[s.decode() if isinstance(s, bytes) else str(s) for s in P["label"][:]],
            point_values=pv, point_coords=coords,
            x=np.asarray(A["x"][:])[done], cost=np.asarray(A["cost"][:])[done],
            generation=np.asarray(A["generation"][:])[done],
            restart=np.asarray(A["restart"][:])[done], point=np.asarray(A["point"][:])[done],
            instance=(np.asarray(A["instance"][:])[done] if "instance" in A
                      else np.zeros(int(done.sum()), np.int32)),
            metrics={k: np.asarray(A["metrics"][k][:])[done] for k in A["metrics"]},
            best_x=np.asarray(f["best"]["x"][:]), best_cost=np.asarray(f["best"]["cost"][:]),
            best_evals=np.asarray(f["best"]["evals"][:]),
            best_done=np.asarray(f["best"]["done"][:], bool),
            history={k: np.asarray(H[k][:])[hd] for k in H if k != "done"},
            complete=bool(int(f.attrs["complete"])))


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


def _label_of(f, param: str, value: float, labels: list[str]) -> str:
    """The choice label of ``value`` on axis ``param`` (labels were stored in axis order)."""
    from gaitjax.registry import REGISTRY

    try:
        ps = REGISTRY.param_set(str(f.attrs["robot"]), str(f.attrs["gait"]))[param]
        for lab in labels:
            if float(ps.to_number(lab)) == value:
                return lab
    except Exception:  # noqa: BLE001 - a file of an older registry: fall back on the number
        pass
    return f"{value:g}"


def info_lines(path: str) -> list[str]:
    """What ``gaitjax info`` prints for an optimisation file."""
    d = load_optimization(path)
    with h5py.File(path, "r") as f:
        name, robot, gait = (str(f.attrs.get(k, "?")) for k in ("spec_name", "robot", "gait"))
        versions = f.attrs.get("versions", "{}")
        runs = int(f.attrs.get("instances", 1))
    lines = [f"{path}: optimisation {name} ({robot} / {gait}), {d.method} minimising {d.metric}"
             + (f", {runs} independent runs a point" if runs > 1 else ""),
             "  free: " + ", ".join(f"{n} in [{lo:g}, {hi:g}]{' ' + u if u else ''}"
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
        v = json.loads(versions)
        lines.append("  versions: " + ", ".join(f"{k} {v[k]}" for k in
                                                 ("gaitjax", "jax", "mujoco", "mujoco-mjx") if k in v))
    except ValueError:
        pass
    return lines


def match_point(d: OptimizationData, coords: dict) -> int | None:
    """The optimisation point whose outer coordinates equal ``coords`` (a heat-map panel's)."""
    for p, c in enumerate(d.point_coords):
        if all(k in coords and (c[k] == coords[k] if isinstance(c[k], str)
                                else math.isclose(c[k], float(coords[k]), rel_tol=1e-9, abs_tol=1e-12))
               for k in c):
            return p
    return None


def compare_with_grid(opt_path: str, grid_path: str) -> list[str]:
    """Lines comparing each optimisation with the best cell of the matching grid panel."""
    from gaitjax.plot import panel_minima

    d = load_optimization(opt_path)
    x = d.free[0] if d.free else None
    y = d.free[1] if len(d.free) > 1 else None
    minima = panel_minima(grid_path, metric=d.metric, x=x, y=y)
    from gaitjax.sweep.store import read_results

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
