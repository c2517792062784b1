"""Results of one sweep in one HDF5 file, written chunk by chunk, readable as netCDF4.

Layout (netCDF4-compatible HDF5, written with h5py; ``xarray.open_dataset(path)`` opens it with
the axes as dimensions in grid order)::

    /<axis>           1-D coordinate of each axis, named by its dotted parameter name
                      (``ellipse.period``), an HDF5 dimension scale. float64 values in the
                      parameter's unit, or for a choice axis its labels (UTF-8 strings) with the
                      numbers in attr ``choice_values``. Attrs: units, long_name, and
                      display_scale / display_units when the ParamSpec has a display.
    /<metric>         one per MetricSpec, shape = grid shape, dims attached to the axis scales.
                      kind "float": float32, NaN until computed; kind "flag": int8, -1 until
                      computed. Attrs: units, description, lower_is_better (0/1), kind; flags
                      also carry CF flag_values / flag_meanings.
    /done             int8 over the same dims: 1 where the rollout's metrics are written.
    / (root attrs)    gaitjax_format, spec_text, spec_hash, spec_content (JSON), name,
                      description, robot, gait, seed, duration (s), settle (s), versions (JSON),
                      created (ISO 8601 UTC), complete (0/1), history (one line per event),
                      axis_names and metric_names (JSON lists); the CF globals Conventions,
                      title and source (:func:`gaitjax.store.netcdf.describe`).

Dotted names work as HDF5 dataset names, netCDF dimension names and xarray variable names, so
they are used unchanged. A sweep without axes stores every dataset as a scalar (shape ``()``),
which xarray shows as a 0-d variable.

Robustness: every dataset's storage is allocated (and filled) when the file is created, so later
writes change only raw data, never HDF5 metadata, and a disk that is too small is found before any
compute is spent (the free space is also checked first, for a clear message). :meth:`SweepStore.write`
writes the metrics, flushes, then marks the rollouts done and flushes again; a process killed at
any point leaves a readable file in which every rollout marked done has its metrics. A new file is
built under a temporary name and renamed into place, so an interrupted creation never leaves a
half-made file; the leftovers of creations killed on the way (``.NAME.tmp-PID`` of processes
that no longer exist) are removed when the next file is created in that directory
(:mod:`gaitjax.store.tmpfiles`). A complete file is opened read-only: resuming it changes nothing. A file whose
done mask disagrees with its metrics (a rollout marked done but never written) is refused as
damaged.

Run attributes (root, rewritten by each run of the sweep; see :meth:`SweepStore.note_run`):
chunk (rollouts per batched evaluation), chunk_per_device, n_devices, device_kind,
bytes_per_rollout (XLA's memory analysis of the compiled chunk, per device, -1 if unknown) and
chunk_limit (what chose the chunk: grid, cap, memory, --chunk, stored, split) and deterministic
(1 where XLA's deterministic ops were on: ``gaitjax --deterministic``).

Replicates (a spec with ``[replicates] n``): every metric and ``done`` gain a trailing
``replicate`` dimension (a dimension scale ``/replicate`` = 0..n-1), so the file keeps every
replicate's metrics. Each ``[randomize]`` parameter is a variable of the same shape holding its
draw for every rollout (written at creation: the draws depend only on the spec). When the last
rollout is written, :meth:`SweepStore.finish` writes the per-cell reductions over the grid
dims (:mod:`gaitjax.stats`): ``survival`` (fraction of replicates not failed) and, for each
float metric ``m``, ``m.n`` (replicates that survived with a finite value), ``m.mean``,
``m.median``, ``m.std`` and the bootstrap intervals ``m.mean_lo``, ``m.mean_hi``,
``m.median_lo``, ``m.median_hi`` (the resample count, seed, level and method are root attrs
``bootstrap_*`` / ``ci_*``). A failed replicate counts against survival, never in a mean; a
cost metric of a cell without survivors is +inf. Root attrs ``replicates`` (n, 0 for a
single-draw file), ``randomized_names`` (JSON) and ``reduced`` (0/1). Files without
``[replicates]`` keep the single-draw layout above, unchanged.

Reading (:func:`read_results`, also while a sweep writes the file) is in
:mod:`gaitjax.store.sweep_read`.
"""

from __future__ import annotations

import json
import os
import shutil
from datetime import datetime, timezone
from typing import Mapping, Sequence

import h5py
import numpy as np

from gaitjax.errors import UserError
from gaitjax.params import MetricSpec
from gaitjax.store import netcdf, tmpfiles
from gaitjax.store.sweep_read import (DONE, FORMAT, REPLICATE, InUse, attr_value, header,
                                      in_use, is_lock_error, read_header, read_results, reason,
                                      str_attr)
from gaitjax.sweep.spec import Spec, diff_specs, holds_results_of

_STR = h5py.string_dtype("utf-8")
_FILL = {"float": (np.float32, np.float32(np.nan)), "flag": (np.int8, np.int8(-1))}
#: root attributes describing how the last run computed the sweep (see SweepStore.note_run)
RUN_ATTRS = ("chunk", "chunk_per_device", "n_devices", "device_kind", "bytes_per_rollout",
             "chunk_limit", "deterministic")
#: space kept free beyond the estimated size of a new file (HDF5 metadata, attributes, history)
DISK_MARGIN = 1 << 20

#: Test hook: called inside :meth:`SweepStore.write` after the metrics are flushed and before the
#: rollouts are marked done (``gaitjax.runner`` sets it from ``GAITJAX_TEST_KILL``).
between_flushes = None


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# ----------------------------------------------------------------------------------------------
# Creating a file


def _new_dataset(f: h5py.File, name: str, shape: tuple[int, ...], dtype, fill) -> h5py.Dataset:
    """A contiguous dataset whose storage is allocated and filled with ``fill`` right now."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return f.create_dataset(name, shape=shape, dtype=dtype, fillvalue=fill, dcpl=dcpl)


#: per-cell reductions of a float metric ``m`` in a replicated file: datasets ``m.<name>``
CELL_STATS = ("n", "mean", "median", "std", "mean_lo", "mean_hi", "median_lo", "median_hi")
#: fraction of a cell's replicates that did not fail
SURVIVAL = "survival"


def reduction_names(metrics: Sequence[MetricSpec]) -> list[str]:
    """Names of the reduction datasets of a replicated file, in layout order."""
    return [SURVIVAL] + [f"{m.name}.{k}" for m in metrics if m.kind == "float" for k in CELL_STATS]


def _write_layout(f: h5py.File, spec: Spec, metrics: Sequence[MetricSpec],
                  versions: Mapping) -> None:
    shape = spec.run_shape
    scales = []
    for ax in spec.axes:
        ps = ax.spec
        if ax.labels is not None:
            d = f.create_dataset(ax.param, data=np.array(ax.labels, dtype=object), dtype=_STR)
            d.attrs["choice_values"] = np.asarray(ax.values, dtype=np.float64)
        else:
            d = f.create_dataset(ax.param, data=np.asarray(ax.values, dtype=np.float64))
        d.make_scale(ax.param)
        d.attrs["units"] = ps.unit
        d.attrs["long_name"] = ps.doc or ps.name
        if ps.display is not None:
            d.attrs["display_scale"] = float(ps.display[0])
            d.attrs["display_units"] = str(ps.display[1])
        scales.append(d)
    if spec.replicated:
        d = f.create_dataset(REPLICATE, data=np.arange(spec.n_replicates, dtype=np.int64))
        d.make_scale(REPLICATE)
        d.attrs["units"] = "1"
        d.attrs["long_name"] = "replicate: an independent rollout of the same cell"
        scales.append(d)

    def attach(d: h5py.Dataset, grid_only: bool = False):
        for k, s in enumerate(scales[:len(spec.axes)] if grid_only else scales):
            d.dims[k].attach_scale(s)

    for m in metrics:
        dtype, fill = _FILL[m.kind]
        d = _new_dataset(f, m.name, shape, dtype, fill)
        attach(d)
        d.attrs["units"] = m.unit
        d.attrs["description"] = m.doc
        d.attrs["lower_is_better"] = np.int8(bool(m.lower_is_better))
        d.attrs["kind"] = m.kind
        if spec.replicated:  # (single-draw files keep their layout)
            d.attrs["cost"] = np.int8(bool(m.cost))
        if m.kind == "flag":
            d.attrs["flag_values"] = np.array([-1, 0, 1], dtype=np.int8)
            d.attrs["flag_meanings"] = "not_computed false true"
    d = _new_dataset(f, DONE, shape, np.int8, np.int8(0))
    attach(d)
    d.attrs["units"] = "1"
    d.attrs["description"] = "1 where the rollout's metrics have been written"
    d.attrs["flag_values"] = np.array([0, 1], dtype=np.int8)
    d.attrs["flag_meanings"] = "pending done"
    if spec.randomize:
        from gaitjax.sweep.grid import randomized

        draws = randomized(spec)
        for r in spec.randomize:
            d = f.create_dataset(r.param, data=draws[r.param].reshape(shape))
            attach(d)
            d.attrs["units"] = r.spec.unit if r.spec is not None else "1"
            d.attrs["long_name"] = f"{r.param}, drawn per rollout: {r.describe()}"
    if spec.replicated:
        _write_reduction_layout(f, spec, metrics, attach)

    created = _now()
    a = f.attrs
    a["gaitjax_format"] = np.int32(FORMAT)
    a["name"] = spec.name
    a["description"] = spec.description
    a["robot"] = spec.robot
    a["gait"] = spec.gait
    a["seed"] = np.int64(spec.seed)
    a["duration"] = np.float64(spec.duration)
    a["settle"] = np.float64(spec.settle)
    a["spec_text"] = spec.text
    a["spec_hash"] = spec.content_hash()
    a["spec_content"] = spec.content_json()
    a["axis_names"] = json.dumps(list(spec.axis_names))
    a["metric_names"] = json.dumps([m.name for m in metrics])
    a["versions"] = json.dumps(dict(versions), sort_keys=True)
    a["created"] = created
    a["complete"] = np.int8(0)
    a["history"] = f"{created} created: {spec.n_runs} rollouts, shape {list(shape)}"
    a["replicates"] = np.int64(spec.n_replicates if spec.replicated else 0)
    if spec.randomize:
        a["randomized_names"] = json.dumps(list(spec.randomized_names))
    netcdf.describe(f, f"gaitjax sweep {spec.name}: {spec.robot} / {spec.gait}", versions)


def _write_reduction_layout(f: h5py.File, spec: Spec, metrics: Sequence[MetricSpec], attach):
    """Preallocate the per-cell reductions (NaN until :meth:`SweepStore.finish`)."""
    from gaitjax import stats

    d = _new_dataset(f, SURVIVAL, spec.shape, np.float32, np.float32(np.nan))
    attach(d, grid_only=True)
    d.attrs["units"] = "1"
    d.attrs["description"] = "fraction of the cell's replicates that did not fail"
    d.attrs["lower_is_better"] = np.int8(0)
    d.attrs["kind"] = "float"
    level = spec.replicates.level
    for m in metrics:
        if m.kind != "float":
            continue
        for k in CELL_STATS:
            d = _new_dataset(f, f"{m.name}.{k}", spec.shape, np.float32, np.float32(np.nan))
            attach(d, grid_only=True)
            d.attrs["units"] = "1" if k == "n" else m.unit
            d.attrs["description"] = _stat_doc(m.name, k, level)
            d.attrs["lower_is_better"] = np.int8(bool(m.lower_is_better))
            d.attrs["kind"] = "float"
            d.attrs["cell_methods"] = f"{REPLICATE}: {_CF_METHOD.get(k, 'point')}"
    info = stats.bootstrap_info(spec.replicates.resamples, spec.seed, level)
    for k, v in info.items():
        f.attrs[k] = v
    f.attrs["reduced"] = np.int8(0)


_CF_METHOD = {"mean": "mean", "median": "median", "std": "standard_deviation", "n": "sum"}


def _stat_doc(metric: str, k: str, level: float) -> str:
    pct = f"{100 * level:g} %"
    return {"n": f"replicates that survived with a finite {metric}",
            "mean": f"mean of {metric} over the surviving replicates",
            "median": f"median of {metric} over the surviving replicates",
            "std": f"standard deviation (ddof 1) of {metric} over the surviving replicates",
            "mean_lo": f"lower end of the bootstrap {pct} confidence interval of the mean",
            "mean_hi": f"upper end of the bootstrap {pct} confidence interval of the mean",
            "median_lo": f"lower end of the bootstrap {pct} confidence interval of the median",
            "median_hi": f"upper end of the bootstrap {pct} confidence interval of the median",
            }[k]


def reduce_cells(metrics: Sequence[MetricSpec], data: Mapping[str, np.ndarray],
                 done: np.ndarray, *, resamples: int, seed: int, level: float) -> dict:
    """The per-cell reductions (:func:`reduction_names`) of replicated metrics ``data``
    (arrays of shape grid + (n,)); replicates not done count as not surviving."""
    from gaitjax import stats

    failed = np.asarray(data["failed"]) != 0 if "failed" in data else np.zeros(done.shape, bool)
    alive = np.asarray(done, bool) & ~failed
    out = {SURVIVAL: alive.sum(axis=-1) / max(1, done.shape[-1])}
    for m in metrics:
        if m.kind != "float":
            continue
        v = np.asarray(data[m.name], np.float64)
        ok = alive & np.isfinite(v)
        r = stats.reduce_replicates(np.where(ok, v, 0.0), ok, resamples=resamples, seed=seed,
                                    level=level)
        for k in CELL_STATS:
            a = np.asarray(r["n_ok" if k == "n" else k], np.float64)
            if m.cost and k != "n" and k != "std":  # no survivor: the cost of a failure
                a = np.where(r["n_ok"] == 0, np.inf, a)
            out[f"{m.name}.{k}"] = a
    return out


def estimated_size(spec: Spec, metrics: Sequence[MetricSpec]) -> int:
    """Bytes of the results file of ``spec``: its preallocated datasets plus the axes."""
    per = 1 + sum(np.dtype(_FILL[m.kind][0]).itemsize for m in metrics)  # + the done mask
    per += 8 * len(spec.randomize)
    axes = sum(8 * ax.size + sum(len(str(x)) + 16 for x in (ax.labels or ())) for ax in spec.axes)
    cells = 4 * len(reduction_names(metrics)) * spec.size if spec.replicated else 0
    return int(spec.n_runs * per + cells + axes + 64 * 1024)


def _mib(n: int) -> str:
    return f"{n / (1 << 20):.1f} MiB"


def _check_space(path: str, parent: str, need: int) -> None:
    try:
        usage = shutil.disk_usage(parent)
    except OSError:
        return  # unknown: the allocation at creation tells
    free = usage.free
    if usage.total > 0 and free < need + DISK_MARGIN:  # pseudo file systems report total 0
        raise UserError(f"{path}: not enough disk space in {parent}: the results file needs about "
                        f"{_mib(need)}, {_mib(free)} free")


def _create(path: str, spec: Spec, metrics: Sequence[MetricSpec], versions: Mapping) -> None:
    """Build the file under a temporary name in the same directory, then rename it to ``path``.

    All storage is allocated here, so a disk too small for the sweep fails now, before compute.
    """
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        what = "is not a directory" if os.path.exists(parent) else "does not exist"
        raise UserError(f"{path}: directory {parent} {what}")
    _check_space(path, parent, estimated_size(spec, metrics))
    try:
        with tmpfiles.creating(path) as tmp:
            with h5py.File(tmp, "w", track_order=True) as f:
                _write_layout(f, spec, metrics, versions)
    except OSError as e:
        raise UserError(f"{path}: cannot create results file in {parent} ({reason(e)})") from None


# ----------------------------------------------------------------------------------------------
# Writing runs of rollouts


def range_slabs(start: int, stop: int, shape: Sequence[int]) -> list[tuple[tuple, tuple[int, ...]]]:
    """Split the flat C-order range ``[start, stop)`` of a grid into rectangular hyperslabs.

    Returns ``[(index, slab_shape), ...]`` in flat order: ``index`` is a tuple of ints and slices
    for ``dataset[index]``; ``slab_shape`` its shape (product = number of points). A range
    yields at most ``2 * len(shape) - 1`` slabs: partial rows along the last axis, and whole
    blocks of rows in between. A grid without axes (``shape == ()``) has the single slab ``()``.
    """
    shape = tuple(int(n) for n in shape)
    if not shape:
        return [((), ())] if start < stop else []
    out: list[tuple[tuple, tuple[int, ...]]] = []
    _slabs(int(start), int(stop), shape, (), out)
    return out


def _slabs(start: int, stop: int, shape: tuple[int, ...], prefix: tuple, out: list) -> None:
    if start >= stop:
        return
    if len(shape) == 1:
        out.append((prefix + (slice(start, stop),), (stop - start,)))
        return
    inner = int(np.prod(shape[1:]))
    i0, r0 = divmod(start, inner)
    if r0:  # partial block of axis 0 at the head
        head_stop = min(stop, (i0 + 1) * inner)
        _slabs(r0, head_stop - i0 * inner, shape[1:], prefix + (i0,), out)
        start, i0 = head_stop, i0 + 1
        if start >= stop:
            return
    i1 = stop // inner
    if i1 > i0:  # whole blocks
        out.append((prefix + (slice(i0, i1),) + tuple(slice(0, n) for n in shape[1:]),
                    (i1 - i0,) + shape[1:]))
    _slabs(0, stop - i1 * inner, shape[1:], prefix + (i1,), out)  # partial block at the tail


class SweepStore:
    """An open results file being filled. Create with :func:`open_store`.

    Attributes:
      path: the file.
      shape: shape of the stored rollouts (``spec.run_shape``: the grid, plus the replicate
        dimension when replicated).
      metrics: the MetricSpecs, in dataset order.
      resumed: whether the file existed (same spec) when opened.
      versions: the ``versions`` dict recorded when the file was created.
      read_only: the file is complete and was opened read-only (nothing is written to it).
    """

    def __init__(self, path: str, spec: Spec, metrics: Sequence[MetricSpec], resumed: bool,
                 versions: Mapping, read_only: bool = False):
        self.path = path
        self.shape = spec.run_shape
        self.size = spec.n_runs
        self.spec = spec
        self.metrics = tuple(metrics)
        self.resumed = resumed
        self.read_only = read_only
        try:
            self._f = h5py.File(path, "r" if read_only else "r+")
        except OSError as e:
            if is_lock_error(e):
                raise in_use(path) from None
            raise UserError(f"{path}: cannot open for writing ({reason(e)})") from None
        try:
            done = np.asarray(self._f[DONE][()])
            self._done = done.astype(bool).reshape(self.shape)
            if resumed:
                self._check_consistent(done)
            self.versions = json.loads(str_attr(self._f.attrs.get("versions", "{}")))
            if resumed and not self.complete:
                note = (" with other versions " + json.dumps(dict(versions), sort_keys=True)
                        if dict(versions) != self.versions else "")
                self._log(f"resumed{note}: {self.n_done}/{self.size} rollouts done")
                self._f.flush()
        except BaseException:
            self._f.close()
            raise

    def _check_consistent(self, done: np.ndarray) -> None:
        """Refuse a file whose done mask disagrees with its data (damage, not a kill)."""
        def damaged(what: str):
            raise UserError(f"{self.path}: damaged results file ({what}); it was left untouched; "
                            "rerun with --overwrite to start over")

        if not np.isin(done, (0, 1)).all():
            damaged("the done mask holds values other than 0 and 1")
        flags = [m.name for m in self.metrics if m.kind == "flag"]
        if flags and self._done.any():
            v = np.asarray(self._f[flags[0]][()]).reshape(self.shape)
            bad = int(np.count_nonzero(self._done & (v == _FILL["flag"][1])))
            if bad:
                damaged(f"{bad} rollouts marked done have no {flags[0]!r} value")

    # -- state ---------------------------------------------------------------------------------

    @property
    def n_done(self) -> int:
        """Number of rollouts whose metrics are written."""
        return int(self._done.sum())

    @property
    def complete(self) -> bool:
        """Whether :meth:`finish` has marked the sweep complete."""
        return bool(int(self._f.attrs["complete"]))

    def missing(self) -> np.ndarray:
        """Flat C-order indices (int64, ascending) of the rollouts not yet done."""
        return np.flatnonzero(~self._done.reshape(-1)).astype(np.int64)

    def done_mask(self) -> np.ndarray:
        """Copy of the done mask, bool, shape ``self.shape``."""
        return self._done.copy()

    def read(self, name: str) -> np.ndarray:
        """The whole dataset ``name`` (a metric or ``"done"``), grid-shaped."""
        return np.asarray(self._f[name][()])

    @property
    def run_info(self) -> dict:
        """The run attributes (:data:`RUN_ATTRS`) stored by the last run, as Python values."""
        return {k: attr_value(self._f.attrs[k]) for k in RUN_ATTRS if k in self._f.attrs}

    def note_run(self, info: Mapping, event: str | None = None) -> None:
        """Store how this run computes the sweep (keys of :data:`RUN_ATTRS`) and log ``event``.

        Nothing is flushed here: the next :meth:`write` flushes it with the chunk it writes.
        """
        unknown = set(info) - set(RUN_ATTRS)
        if unknown:
            raise ValueError(f"unknown run attributes {sorted(unknown)}")
        for k, v in info.items():
            self._f.attrs[k] = v if isinstance(v, str) else np.int64(v)
        if event:
            self._log(event)

    # -- writing -------------------------------------------------------------------------------

    def write(self, flat_indices, results: Mapping[str, np.ndarray]) -> None:
        """Write the metrics of some rollouts, mark them done and flush.

        Args:
          flat_indices: int array, shape ``(n,)``: distinct flat C-order indices.
          results: metric name -> array of shape ``(n,)`` (one entry per MetricSpec, no
            extras); flag metrics must hold 0/1 (bool or numbers).

        Rewriting a rollout that is already done overwrites its values. Indices are sorted and
        split into runs of consecutive indices; each run is written as at most
        ``2 * ndim - 1`` hyperslabs, so a contiguous chunk costs a few HDF5 writes per metric.
        """
        idx = np.asarray(flat_indices)
        if idx.ndim != 1 or not (idx.size == 0 or np.issubdtype(idx.dtype, np.integer)):
            raise ValueError(f"flat_indices must be a 1-D integer array, got {idx.dtype} "
                             f"{idx.shape}")
        names = [m.name for m in self.metrics]
        if set(results) != set(names):
            raise ValueError(f"results must have exactly the metrics {names}, got "
                             f"{sorted(results)}")
        if idx.size == 0:
            return
        idx = idx.astype(np.int64)
        if idx.min() < 0 or idx.max() >= self.size:
            raise ValueError(f"flat indices must lie in [0, {self.size}), got "
                             f"{idx.min()}..{idx.max()}")
        order = np.argsort(idx, kind="stable")
        sidx = idx[order]
        if np.any(np.diff(sidx) == 0):
            raise ValueError("flat_indices contains repeated indices")

        arrays = {}
        for m in self.metrics:
            a = np.asarray(results[m.name])
            if a.shape != idx.shape:
                raise ValueError(f"metric {m.name!r}: shape {a.shape}, expected {idx.shape}")
            if m.kind == "flag":
                if not np.isin(a, (0, 1)).all():
                    raise ValueError(f"flag metric {m.name!r} must hold only 0/1")
                a = a.astype(np.int8)
            else:
                a = a.astype(np.float32)
            arrays[m.name] = a[order]

        # Runs of consecutive indices -> (slab index, slab shape, offset into sorted data).
        breaks = np.flatnonzero(np.diff(sidx) != 1) + 1
        starts = np.concatenate([[0], breaks])
        stops = np.concatenate([breaks, [sidx.size]])
        plan = []
        for s, e in zip(starts.tolist(), stops.tolist()):
            off = s
            for index, shp in range_slabs(int(sidx[s]), int(sidx[e - 1]) + 1, self.shape):
                n = int(np.prod(shp))
                plan.append((index, shp, off, n))
                off += n

        try:
            for m in self.metrics:
                d, a = self._f[m.name], arrays[m.name]
                for index, shp, off, n in plan:
                    d[index] = a[off:off + n].reshape(shp)
            self._f.flush()  # metrics reach the file before they are marked done
            if between_flushes is not None:
                between_flushes()
            d = self._f[DONE]
            for index, shp, _, _ in plan:
                d[index] = np.ones(shp, dtype=np.int8)
            self._f.flush()
        except OSError as e:  # disk full, I/O error, file gone: stop, keep what is marked done
            raise UserError(f"{self.path}: cannot write results ({reason(e)}); the "
                            f"{self.n_done} rollouts marked done are kept, rerun the same "
                            "command to compute the rest") from None
        self._done.reshape(-1)[sidx] = True

    def finish(self) -> None:
        """Mark the sweep complete (every rollout must be done) and flush."""
        left = self.size - self.n_done
        if left:
            raise ValueError(f"{self.path}: cannot mark complete, {left} rollouts not done")
        if self.spec.replicated and not int(self._f.attrs.get("reduced", 0)) and not self.read_only:
            self._write_reductions()
        if not self.complete:
            self._f.attrs["complete"] = np.int8(1)
            self._log("complete")
            self._f.flush()

    def _write_reductions(self) -> None:
        """Compute and store the per-cell reductions of a replicated sweep (every rollout done)."""
        rep = self.spec.replicates
        data = {m.name: self.read(m.name) for m in self.metrics}
        red = reduce_cells(self.metrics, data, self._done, resamples=rep.resamples,
                           seed=self.spec.seed, level=rep.level)
        try:
            for k, v in red.items():
                self._f[k][...] = np.asarray(v, np.float32).reshape(self._f[k].shape)
            self._f.attrs["reduced"] = np.int8(1)
            self._log(f"reduced: {self.spec.n_replicates} replicates per cell, bootstrap "
                      f"{rep.resamples} resamples, {100 * rep.level:g} % intervals")
            self._f.flush()
        except OSError as e:
            raise UserError(f"{self.path}: cannot write the per-cell reductions ({reason(e)}); "
                            "every rollout is kept, rerun the same command to retry") from None

    def _log(self, event: str) -> None:
        hist = str_attr(self._f.attrs.get("history", ""))
        self._f.attrs["history"] = (hist + "\n" if hist else "") + f"{_now()} {event}"

    def close(self) -> None:
        """Close the file (idempotent). A failure to close (a full disk) loses nothing that
        :meth:`write` flushed, so it is not raised again over the error that caused it."""
        if self._f.id.valid:
            try:
                self._f.close()
            except OSError:
                pass

    def __enter__(self) -> "SweepStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"SweepStore({self.path!r}, shape={self.shape}, done={self.n_done}/{self.size}"
                f"{', complete' if self._f.id.valid and self.complete else ''})")


def peek(path) -> dict | None:
    """What a run of the sweep would find in ``path``, read without changing anything:
    ``{"spec_hash", "content", "complete", "done", "total", "run"}`` (``content``: the stored
    spec's :meth:`~gaitjax.sweep.spec.Spec.content`; ``run``: the stored
    :data:`RUN_ATTRS`), or None where there is no readable sweep file (:func:`open_store` then
    creates it, or says why not)."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        return None
    try:
        with h5py.File(path, "r") as f:
            head = header(f, path)
            done = np.asarray(f[DONE][()])
            run = {k: attr_value(f.attrs[k]) for k in RUN_ATTRS if k in f.attrs}
    except (OSError, UserError):
        return None
    return {"spec_hash": head.spec_hash, "content": head.content, "complete": head.complete,
            "done": int(np.count_nonzero(done == 1)), "total": int(done.size), "run": run}


def open_store(path, spec: Spec, metrics: Sequence[MetricSpec], versions: Mapping,
               overwrite: bool = False) -> SweepStore:
    """Open the results file of ``spec`` for writing: create it, or reopen it to resume.

    Args:
      path: the HDF5 file. Its directory must exist and be writable.
      spec: the sweep.
      metrics: what each rollout produces; names must be distinct and differ from the axis
        names and from ``"done"``.
      versions: JSON-able dict (package versions, git revision, ...) recorded at creation.
      overwrite: replace an existing file at ``path`` (of another spec, unreadable, or the same
        spec: the sweep starts over). A directory, or a file locked by a running sweep, is
        never replaced.

    Returns:
      A :class:`SweepStore`; ``store.resumed`` tells whether earlier results were kept. A
      complete file of the same spec is opened read-only (``store.read_only``): left alone.

    Raises:
      UserError: missing/unwritable directory, or too little free space for a new file;
        existing file of a different spec (names the differing keys); existing file that is not
        a readable gaitjax results file, is damaged, or was written with other metrics; file in
        use by another process.
    """
    path = os.fspath(path)
    metrics = tuple(metrics)
    names = [m.name for m in metrics]
    if len(set(names)) != len(names):
        raise ValueError(f"metric names must be distinct, got {names}")
    clash = {DONE, REPLICATE, *spec.axis_names, *spec.randomized_names} & set(names)
    if clash:
        raise ValueError(f"metric names {sorted(clash)} clash with 'done' or an axis name")
    for m in metrics:
        if m.kind not in _FILL:
            raise ValueError(f"metric {m.name!r}: unknown kind {m.kind!r} (float or flag)")

    tmpfiles.refuse_spec(path, spec.path)
    head = check_existing(path, spec, names, overwrite)
    if head is not None:
        return SweepStore(path, spec, metrics, resumed=True, versions=versions,
                          read_only=head.complete)
    _create(path, spec, metrics, versions)
    return SweepStore(path, spec, metrics, resumed=False, versions=versions)


def check_existing(path, spec: Spec, metric_names: Sequence[str], overwrite: bool = False):
    """What :func:`open_store` finds at ``path``, read without changing anything: the
    :class:`~gaitjax.store.sweep_read.Header` of a file of the same spec to resume, or None
    where a file is to be created (none there, or ``overwrite``).

    Raises:
      UserError: a directory; a file in use; without ``overwrite``, a file of another spec or
        other metrics, or one that is not a readable gaitjax results file.
    """
    path = os.fspath(path)
    names = list(metric_names)
    if os.path.isdir(path):
        raise UserError(f"{path}: is a directory, not a results file")
    if not os.path.lexists(path):
        return None
    try:
        head = read_header(path)
    except InUse:
        raise
    except UserError:
        if not overwrite:
            raise
        return None
    if overwrite:
        return None
    if not holds_results_of(head.spec_hash, head.content, spec):
        keys = diff_specs(head.content, spec.content()) or ["spec_hash"]
        raise UserError(f"{path}: holds results of a different spec (differs in: "
                        f"{', '.join(keys)}); choose another output file or overwrite it")
    if head.metric_names != names:
        raise UserError(f"{path}: holds metrics {', '.join(head.metric_names)} but this "
                        f"evaluation computes {', '.join(names)}; choose another output "
                        "file or overwrite it")
    return head


def check_space(path, spec: Spec, metrics: Sequence[MetricSpec]) -> None:
    """Refuse (UserError) a new results file the disk has no room for."""
    parent = os.path.dirname(os.path.abspath(os.fspath(path)))
    if os.path.isdir(parent):
        _check_space(os.fspath(path), parent, estimated_size(spec, metrics))


__all__ = ["CELL_STATS", "DONE", "FORMAT", "REPLICATE", "RUN_ATTRS", "SURVIVAL", "SweepStore",
           "check_existing", "check_space", "estimated_size", "open_store", "peek", "range_slabs", "read_results", "reduce_cells",
           "reduction_names"]
