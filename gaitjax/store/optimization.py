"""The results file of ``gaitjax optimize``: layout, writing as the optimisation goes, reading.

netCDF-4 (HDF5 dimension scales, written with h5py, ``gaitjax_kind = "optimize"``); the root
holds the attributes and each group opens with ``xarray.open_dataset(path, group=NAME)``, no
``phony_dims`` needed:

- ``archive/``: over ``row`` (N, preallocated: ``capacity`` attribute rows a point) and
  ``free`` (the free parameters' names): ``x`` (row, free) in their units, ``cost``,
  ``generation``, ``restart``, ``point``, ``instance``, ``done`` (int8); ``archive/metrics/``
  every metric over its own ``row``. Rows are written in evaluation order;
- ``history/``: one row per generation (``row``, ``free``): ``point``, ``instance``,
  ``restart``, ``generation``, ``evals``, ``popsize``, ``best``, ``median``, ``best_so_far``,
  ``sigma``, ``mean`` (row, free), ``done``;
- ``best/``: per outer point (``point``, ``free``): ``x``, ``cost``, ``evals``,
  ``generations``, ``stop`` (JSON), ``done``; ``best/metrics/`` over its own ``point``;
- ``points/``: the outer grid (``point``): ``label`` and one variable per axis (choice labels
  in attribute ``labels``);
- root attributes: the spec text and its content hash, versions, free parameter names, units
  and bounds, method, metric, capacity, seed, instances, complete; the CF globals Conventions,
  title, source and history (:func:`gaitjax.store.netcdf.describe`).

Every group opens with ``xarray.open_dataset(path, group=NAME)`` and the whole file with
``xarray.open_datatree(path)``, without options: each variable lies on named dimensions, the
free parameters' dotted names are the coordinate ``free`` of ``x`` and ``mean``.

Kill safety as in a sweep file: storage is preallocated, so writes change raw data only; each
write flushes its data, then marks it done and flushes again.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from gaitjax.errors import UserError
from gaitjax.store import netcdf, tmpfiles
from gaitjax.sweep.spec import Spec, diff_specs, holds_results_of

#: the ``gaitjax_kind`` root attribute of an optimisation file
KIND = "optimize"


@dataclass
class PointResult:
    """The outcome of one optimisation (one outer grid point)."""

    index: int
    label: str
    x: np.ndarray  #: (n,) the best sample, in the free parameters' units
    cost: float  #: its cost (inf: no finite sample)
    evals: int
    generations: int
    stop: tuple[str, ...]
    metrics: dict = field(default_factory=dict)
    #: the best sample re-evaluated on fresh rollouts (:data:`REEVAL`), empty when not done
    reeval: dict = field(default_factory=dict)
    #: each independent run's best: ``{"x", "cost", "reeval": {...}}`` (``instances`` of them)
    runs: list = field(default_factory=list)


#: what the re-evaluation of each point's best stores, ``best/reeval_<key>``
REEVAL = ("n", "survival", "mean", "mean_lo", "mean_hi", "median", "median_lo", "median_hi")


def _metrics(spec: Spec):
    """What each rollout of the spec's robot returns (a robot's own rollout may add metrics)."""
    from gaitjax.registry import metrics_for

    return metrics_for(spec.robot)


def _metric_unit(spec: Spec) -> str:
    return next((m.unit for m in _metrics(spec) if m.name == spec.optimize.metric), "1")


def estimated_size(spec: Spec, n_points: int, cap: int) -> int:
    """Bytes of the optimisation file of ``spec``: ``n_points`` outer points of ``cap`` archive
    (and history) rows each, as :func:`_create` lays them out."""
    n, n_met = len(spec.free), len(_metrics(spec))
    archive = 8 * n + 8 + 4 * 4 + 1 + 8 * n_met + 8 * 2  # x, cost, ints, done, metrics, rows
    history = 8 * 6 + 8 * 4 + 8 * n + 1 + 8  # ints, floats, mean, done, row
    best = 8 * (n + 4 + 2 * len(REEVAL) + n_met) + 64  # per point (and per run, roughly)
    K = spec.optimize.instances if spec.optimize is not None else 1
    return int(n_points * (cap * (archive + history) + best * (1 + K)) + 64 * 1024)


def _create(path: str, spec: Spec, points, cap: int, versions: dict) -> None:
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        what = "is not a directory" if os.path.exists(parent) else "does not exist"
        raise UserError(f"{path}: directory {parent} {what}")
    if not os.access(parent, os.W_OK):
        raise UserError(f"{path}: directory {parent} is not writable")
    P, n = len(points), len(spec.free)
    N = cap * P
    free_names = np.array(list(spec.free_names), dtype=object)
    try:
        with tmpfiles.creating(path) as tmp, netcdf.open_file(tmp, "w", track_order=True) as f:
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
            netcdf.describe(f, f"gaitjax optimisation {spec.name}: {spec.optimize.method} of "
                            f"{', '.join(spec.free_names)} minimising {spec.optimize.metric}, "
                            f"{spec.robot} / {spec.gait}", versions,
                            history=f"created: {P} outer point(s), {cap} archive rows a point")

            def scales(g, rows_name, n_rows, row_doc):
                r = netcdf.scale(g, rows_name, np.arange(n_rows, dtype=np.int64), long_name=row_doc)
                return r, netcdf.scale(g, "free", free_names,
                                       long_name="free parameter (dotted name)")

            pg = f.create_group("points")
            pp = netcdf.scale(pg, "point", np.arange(P, dtype=np.int64), long_name="outer grid point")
            netcdf.variable(pg, "label", np.array([lab for lab, _ in points], dtype=object), (pp,))
            for ax in spec.axes:
                netcdf.variable(pg, ax.param, np.array([v[ax.param] for _, v in points]), (pp,),
                                units=ax.spec.unit,
                                labels=json.dumps(list(ax.labels)) if ax.labels is not None else None)
            ag = f.create_group("archive")
            row, fr = scales(ag, "row", N, "archive row (evaluation order within a point)")
            netcdf.empty(ag, "x", (N, n), "f8", np.nan, (row, fr))
            netcdf.empty(ag, "cost", (N,), "f8", np.inf, (row,))
            for k in ("generation", "restart", "point", "instance"):
                netcdf.empty(ag, k, (N,), "i4", -1, (row,))
            netcdf.empty(ag, "done", (N,), "i1", 0, (row,))
            am = ag.create_group("metrics")
            mrow = netcdf.scale(am, "row", np.arange(N, dtype=np.int64), long_name="archive row")
            for m in _metrics(spec):
                flag = m.kind == "bool"
                netcdf.empty(am, m.name, (N,), "i1" if flag else "f8", 0 if flag else np.nan,
                             (mrow,), units=m.unit)
            hg = f.create_group("history")
            hrow, hfr = scales(hg, "row", N, "one generation of one run")
            for k in ("point", "instance", "restart", "generation", "evals", "popsize"):
                netcdf.empty(hg, k, (N,), "i8", -1, (hrow,))
            for k in ("best", "median", "best_so_far", "sigma"):
                netcdf.empty(hg, k, (N,), "f8", np.nan, (hrow,))
            netcdf.empty(hg, "mean", (N, n), "f8", np.nan, (hrow, hfr))
            netcdf.empty(hg, "done", (N,), "i1", 0, (hrow,))
            bg = f.create_group("best")
            bp, bfr = scales(bg, "point", P, "outer grid point")
            netcdf.empty(bg, "x", (P, n), "f8", np.nan, (bp, bfr))
            netcdf.empty(bg, "cost", (P,), "f8", np.inf, (bp,))
            netcdf.empty(bg, "evals", (P,), "i8", 0, (bp,))
            netcdf.empty(bg, "generations", (P,), "i8", 0, (bp,))
            netcdf.empty(bg, "stop", (P,), netcdf.string_dtype(), "", (bp,))
            netcdf.empty(bg, "done", (P,), "i1", 0, (bp,))
            for k in REEVAL:  # the best re-evaluated on fresh rollouts
                netcdf.empty(bg, f"reeval_{k}", (P,), "f8", np.nan, (bp,),
                             units="1" if k in ("n", "survival") else _metric_unit(spec))
            # each independent run's best, and it re-evaluated (how reliable one run is)
            K = spec.optimize.instances
            ri = netcdf.scale(bg, "instance", np.arange(K, dtype=np.int64),
                              long_name="independent run of the point")
            netcdf.empty(bg, "run_x", (P, K, n), "f8", np.nan, (bp, ri, bfr))
            netcdf.empty(bg, "run_cost", (P, K), "f8", np.inf, (bp, ri))
            for k in REEVAL:
                netcdf.empty(bg, f"run_reeval_{k}", (P, K), "f8", np.nan, (bp, ri),
                             units="1" if k in ("n", "survival") else _metric_unit(spec))
            bm = bg.create_group("metrics")
            mp = netcdf.scale(bm, "point", np.arange(P, dtype=np.int64), long_name="outer grid point")
            for m in _metrics(spec):
                flag = m.kind == "bool"
                netcdf.empty(bm, m.name, (P,), "i1" if flag else "f8", 0 if flag else np.nan, (mp,),
                             units=m.unit)
    except OSError as e:
        raise UserError(f"{path}: cannot create results file ({' '.join(str(e).split())})") from None


def check_existing(path: str, spec: Spec, cap: int, overwrite: bool) -> bool:
    """Whether ``path`` holds this spec's optimisation to resume (read only: nothing changes);
    False where a file is to be created (none there, or ``overwrite``).

    Raises:
      UserError: a directory; without ``overwrite``, a file that is not a readable
        optimisation file, or one of another spec or layout.
    """
    if os.path.isdir(path):
        raise UserError(f"{path}: is a directory")
    if not os.path.exists(path) or overwrite:
        return False
    try:
        f = netcdf.open_file(path, "r")
    except OSError as e:
        raise UserError(f"{path}: not a readable HDF5 file ({' '.join(str(e).split())[:120]});"
                        " it was left untouched (--overwrite replaces it)") from None
    with f:
        kind = f.attrs.get("gaitjax_kind")
        if kind != KIND:
            raise UserError(f"{path}: is not a gaitjax optimisation file; it was left untouched"
                            " (--overwrite replaces it)")
        try:
            stored = json.loads(f.attrs["spec_content"])
        except Exception:  # noqa: BLE001
            stored = None
        if not holds_results_of(f.attrs.get("spec_hash"), stored, spec):
            try:
                keys = diff_specs(stored, spec.content())
            except Exception:  # noqa: BLE001
                keys = []
            raise UserError(f"{path}: was written by a different spec"
                            f"{' (differs in ' + ', '.join(keys) + ')' if keys else ''};"
                            " use --overwrite to replace it or another -o")
        if int(f.attrs.get("capacity", -1)) != cap:
            raise UserError(f"{path}: layout differs from this version's; use --overwrite")
    return True


def open_optimization(path: str, spec: Spec, points, cap: int, versions: dict,
                      overwrite: bool):
    """The results file of ``spec`` opened for writing (an ``h5py.File``), created if needed
    (``points``: the outer grid, ``(label, {axis: value})`` each; ``cap``: archive rows a
    point); another spec's file, or not an optimisation file, is refused unless ``overwrite``."""
    tmpfiles.refuse_spec(path, spec.path)
    resume = check_existing(path, spec, cap, overwrite)
    if not resume and os.path.exists(path) and overwrite:
        os.remove(path)
    if not os.path.exists(path):
        _create(path, spec, points, cap, versions)
    try:
        return netcdf.open_file(path, "r+")
    except OSError as e:
        raise UserError(f"{path}: cannot open for writing ({' '.join(str(e).split())[:120]})") from None


def is_optimization_file(path: str) -> bool:
    try:
        with netcdf.open_file(path, "r") as f:
            return f.attrs.get("gaitjax_kind") == KIND
    except (OSError, RuntimeError, KeyError, ValueError, TypeError):
        return False


@dataclass
class Stored:
    """What an earlier run left in an open file, for a resume by replay."""

    done: np.ndarray  #: bool (N,): archive rows written
    x: np.ndarray  #: (N, n)
    cost: np.ndarray  #: (N,)
    metrics: dict[str, np.ndarray]  #: (N,) each
    history_rows: int  #: history rows written
    best_done: np.ndarray  #: bool (P,)
    complete: bool


def read_stored(f) -> Stored:
    A = f["archive"]
    return Stored(np.asarray(A["done"][:], bool), np.asarray(A["x"][:]), np.asarray(A["cost"][:]),
                  {name: np.asarray(A["metrics"][name][:]) for name in A["metrics"]
                   if name != "row"},
                  int(np.asarray(f["history"]["done"][:], bool).sum()),
                  np.asarray(f["best"]["done"][:], bool), bool(int(f.attrs["complete"])))


def write_rows(f, r: int, X, costs, p: int, mets: dict) -> None:
    """Write one generation's rows ``r..r+k`` of point ``p``, flush, then mark them done and
    flush (kill-safe order)."""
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


def write_columns(f, row0: int, cols: dict[str, np.ndarray]) -> None:
    """Archive columns (``generation``, ``restart``, ``instance``) of rows ``row0..``."""
    A = f["archive"]
    for k, v in cols.items():
        if k in A:  # files of an older version have no "instance"
            A[k][row0:row0 + len(v)] = v
    f.flush()


def write_history(f, row: int, point: int, cols: dict[str, np.ndarray]) -> int:
    """History rows ``row..row+G`` of outer point ``point`` (``cols``: ``evals``, ``instance``,
    ``restart``, ``generation``, ``popsize``, ``best``, ``median``, ``best_so_far``, ``sigma``
    (G,), ``mean`` (G, n)), flushed, then marked done. Returns the next free row."""
    G = len(cols["evals"])
    H = f["history"]
    s = slice(row, row + G)
    H["point"][s] = point
    for k, v in cols.items():
        if k in H:  # files of an older version have no "instance"
            H[k][s] = v
    f.flush()
    H["done"][s] = 1
    f.flush()
    return row + G


def write_best(f, p: int, pr: PointResult) -> None:
    B = f["best"]
    B["x"][p] = pr.x
    B["cost"][p] = pr.cost
    B["evals"][p] = pr.evals
    B["generations"][p] = pr.generations
    B["stop"][p] = json.dumps(list(pr.stop))
    for k, v in pr.metrics.items():
        B["metrics"][k][p] = np.asarray(v).astype(B["metrics"][k].dtype)
    for k, v in pr.reeval.items():
        if f"reeval_{k}" in B:  # files of an older version have none
            B[f"reeval_{k}"][p] = float(v)
    for i, run in enumerate(pr.runs):
        if "run_x" not in B or i >= B["run_x"].shape[1]:
            break
        B["run_x"][p, i] = run["x"]
        B["run_cost"][p, i] = run["cost"]
        for k in REEVAL:
            if k in run.get("reeval", {}):
                B[f"run_reeval_{k}"][p, i] = float(run["reeval"][k])
    f.flush()
    B["done"][p] = 1
    f.flush()


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def read_best(f, labels) -> list[PointResult]:
    """Every point's stored :class:`PointResult` (``labels``: the points' labels, in order)."""
    B = f["best"]
    out = []
    for p, label in enumerate(labels):
        out.append(PointResult(p, label, np.asarray(B["x"][p]), float(B["cost"][p]),
                               int(B["evals"][p]), int(B["generations"][p]),
                               tuple(json.loads(_text(B["stop"][p]) or "[]")),
                               {k: B["metrics"][k][p] for k in B["metrics"] if k != "point"},
                               {k: float(B[f"reeval_{k}"][p]) for k in REEVAL
                                if f"reeval_{k}" in B and np.isfinite(B[f"reeval_n"][p])}))
    return out


# ---- reading ---------------------------------------------------------------------------------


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
    attrs: dict = field(default_factory=dict)  #: spec_name, robot, gait, versions, instances


def load_optimization(path: str) -> OptimizationData:
    """Read an optimisation results file (UserError if it is not one)."""
    try:
        f = netcdf.open_file(path, "r")
    except FileNotFoundError:
        raise UserError(f"{path}: file not found") from None
    except OSError as e:
        raise UserError(f"{path}: not a readable HDF5 file ({' '.join(str(e).split())[:120]})") from None
    with f:
        if f.attrs.get("gaitjax_kind") != KIND:
            raise UserError(f"{path}: is not a gaitjax optimisation file")
        try:
            return _load_optimization(f, path)
        except (KeyError, ValueError, TypeError, RuntimeError, OSError) as e:
            raise UserError(f"{path}: damaged optimisation file "
                            f"({' '.join(str(e).split())[:120]})") from None


def _load_optimization(f, path: str) -> OptimizationData:
    A = f["archive"]
    done = np.asarray(A["done"][:], bool)
    H = f["history"]
    hd = np.asarray(H["done"][:], bool)
    P = f["points"]
    pv = {k: np.asarray(P[k][:]) for k in P if k not in ("label", "point")}
    labs = {k: json.loads(P[k].attrs["labels"]) for k in pv if "labels" in P[k].attrs}
    robot, gait = _text(f.attrs["robot"]), _text(f.attrs["gait"])
    coords = []
    for i in range(len(P["label"])):
        coords.append({k: (label_of(robot, gait, k, float(v[i]), labs[k]) if k in labs
                           else float(v[i])) for k, v in pv.items()})
    attrs = {k: _text(f.attrs.get(k, "?")) for k in ("spec_name", "robot", "gait")}
    attrs["versions"] = _text(f.attrs.get("versions", "{}"))
    attrs["instances"] = int(f.attrs.get("instances", 1))
    return OptimizationData(
        path=path, method=str(f.attrs["method"]), metric=str(f.attrs["metric"]),
        free=json.loads(f.attrs["free"]), units=json.loads(f.attrs["free_units"]),
        low=np.asarray(f.attrs["free_low"]), high=np.asarray(f.attrs["free_high"]),
        labels=[_text(s) for s in P["label"][:]],
        point_values=pv, point_coords=coords,
        x=np.asarray(A["x"][:])[done], cost=np.asarray(A["cost"][:])[done],
        generation=np.asarray(A["generation"][:])[done],
        restart=np.asarray(A["restart"][:])[done], point=np.asarray(A["point"][:])[done],
        instance=(np.asarray(A["instance"][:])[done] if "instance" in A
                  else np.zeros(int(done.sum()), np.int32)),
        metrics={k: np.asarray(A["metrics"][k][:])[done] for k in A["metrics"] if k != "row"},
        best_x=np.asarray(f["best"]["x"][:]), best_cost=np.asarray(f["best"]["cost"][:]),
        best_evals=np.asarray(f["best"]["evals"][:]),
        best_done=np.asarray(f["best"]["done"][:], bool),
        history={k: np.asarray(H[k][:])[hd] for k in H if k not in ("done", "row", "free")},
        complete=bool(int(f.attrs["complete"])), attrs=attrs)


def label_of(robot: str, gait: str, param: str, value: float, labels: list[str]) -> str:
    """The choice label of ``value`` on axis ``param`` (labels were stored in axis order)."""
    from gaitjax.registry import REGISTRY

    try:
        ps = REGISTRY.param_set(robot, gait)[param]
        for lab in labels:
            if float(ps.to_number(lab)) == value:
                return lab
    except Exception:  # noqa: BLE001 - a file of an older registry: fall back on the number
        pass
    return f"{value:g}"


def match_point(d: OptimizationData, coords: dict) -> int | None:
    """The optimisation point whose outer coordinates equal ``coords`` (a heat-map panel's)."""
    for p, c in enumerate(d.point_coords):
        if all(k in coords and (c[k] == coords[k] if isinstance(c[k], str)
                                else math.isclose(c[k], float(coords[k]), rel_tol=1e-9, abs_tol=1e-12))
               for k in c):
            return p
    return None


__all__ = ["KIND", "OptimizationData", "check_existing", "estimated_size", "PointResult", "Stored", "is_optimization_file",
           "label_of", "load_optimization", "match_point", "open_optimization", "read_best",
           "read_stored", "write_best", "write_columns", "write_history", "write_rows"]
