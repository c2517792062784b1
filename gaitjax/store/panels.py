"""Results as panels: the model a sweep file is plotted, explored and analysed through.

A sweep's metric over its grid (:func:`load_results`, a :class:`Results`) is drawn as panels:
two axes span each panel (x and y; one for a line plot, :func:`choose_axes`), every other axis
gives one panel per value (:func:`panels_of`). Each cell has a category (``CAT_*``): computed
and finite, failed (flag metric ``failed`` = 1), finished with a non-finite value, or not
computed yet. :func:`best_cells` / :func:`panel_minima` give each panel's best valid cell.
:mod:`gaitjax.plot` (heat maps), :mod:`gaitjax.interactive` (clickable heat maps) and
:mod:`gaitjax.analysis` (low-cost regions) share it.
"""

from __future__ import annotations

import itertools
import os
import re
from dataclasses import dataclass

import numpy as np

from gaitjax.errors import UserError
from gaitjax.store import STATS
from gaitjax.store.sweep import DONE, read_results
from gaitjax.store.sweep_read import read_cell_stats
from gaitjax.sweep.grid import resolve_axis_name

#: Name of the flag metric marking failed rollouts.
FAILED_METRIC = "failed"
#: cell categories: computed and finite, failed, finished but not finite, not computed
CAT_OK, CAT_FAILED, CAT_NONFINITE, CAT_PENDING = 0, 1, 2, 3


@dataclass(frozen=True)
class PanelMin:
    """The best cell of one panel (or one series of a line plot).

    Attributes:
      panel: coordinates of the panel axes, ``{axis: value or label}`` (empty for one panel).
      value: the best finite metric value, or ``None`` when the panel has none.
      index: its grid index, one int per axis in file order, or ``None``.
      point: coordinates of every axis at that cell (raw units; labels for choice axes).
      lower_is_better: whether "best" is the minimum.
    """

    panel: dict
    value: float | None
    index: tuple[int, ...] | None
    point: dict
    lower_is_better: bool
    lo: float | None = None  #: interval of the value (replicated files), else None
    hi: float | None = None
    survival: float | None = None  #: survival fraction of the cell (replicated files)

    def interval(self) -> str:
        """`` [lo, hi]`` (3 significant digits), or "" without an interval."""
        if self.lo is None or self.hi is None or not np.isfinite([self.lo, self.hi]).all():
            return ""
        return f" [{self.lo:.3g}, {self.hi:.3g}]"


# ----------------------------------------------------------------------------------------------
# Loading and arranging


@dataclass(frozen=True)
class AxisView:
    """How one axis is drawn: positions, cell edges, labels (all in display units)."""

    name: str
    short: str  # leaf name when unique, for notes
    coords: np.ndarray  # file values (float64) or labels (str)
    is_choice: bool
    scale: float
    unit: str  # display unit ("" for dimensionless)

    @property
    def size(self) -> int:
        return len(self.coords)

    @property
    def order(self) -> np.ndarray:
        """Permutation putting the axis in increasing display order."""
        return np.arange(self.size) if self.is_choice else np.argsort(self.coords, kind="stable")

    @property
    def positions(self) -> np.ndarray:
        """Display position of each point, in increasing order (after :attr:`order`)."""
        if self.is_choice:
            return np.arange(self.size, dtype=float)
        return np.asarray(self.coords, dtype=float)[self.order] / self.scale

    @property
    def edges(self) -> np.ndarray:
        """Cell edges, shape ``(size + 1,)``: midpoints, half a spacing beyond the ends."""
        p = self.positions
        if p.size == 1:
            return np.array([p[0] - 0.5, p[0] + 0.5])
        mid = 0.5 * (p[1:] + p[:-1])
        return np.concatenate([[p[0] - (mid[0] - p[0])], mid, [p[-1] + (p[-1] - mid[-1])]])

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    def fmt(self, i: int) -> str:
        """Coordinate ``i`` (file order) as text, in display units."""
        if self.is_choice:
            return str(self.coords[i])
        v = float(self.coords[i]) / self.scale
        return f"{v:.3g} {self.unit}".rstrip()


def pretty_unit(u: str) -> str:
    u = (u or "").strip()
    return "" if u in ("", "1") else re.sub(r"\bpi\b", "π", u)


@dataclass(frozen=True)
class Results:
    """One metric of a sweep file over its grid, ready to be cut into panels."""

    path: str
    attrs: dict  #: the file's attributes (:func:`gaitjax.store.sweep.read_results`)
    axes: list[AxisView]  #: in file (grid) order
    values: np.ndarray  #: float64, grid shape (NaN where not computed)
    category: np.ndarray  #: int8, grid shape: ``CAT_*``
    metric: str
    metric_unit: str  #: display unit ("" for dimensionless)
    lower_is_better: bool
    replicates: int = 0  #: replicates per cell (0: a single-draw file)
    stat: str = ""  #: what ``values`` holds for a replicated file (one of :data:`STATS`)
    survival: np.ndarray | None = None  #: float64, grid shape: fraction of replicates alive
    lo: np.ndarray | None = None  #: interval of the statistic (mean or median), grid shape
    hi: np.ndarray | None = None
    level: float = 0.0  #: confidence level of ``lo``/``hi``
    #: the best cell of a panel is sought among cells where at least this fraction survived
    min_survival: float = 0.5

    def eligible(self) -> np.ndarray:
        """Cells a minimum may be: computed, finite and (replicated) surviving enough."""
        ok = self.category == CAT_OK
        if self.survival is not None and self.stat != "survival":
            ok &= self.survival >= self.min_survival
        return ok

    @property
    def label(self) -> str:
        """What the values are, for titles: ``cot``, ``cot (mean of 8)``, ``survival``."""
        if not self.replicates:
            return self.metric
        if self.stat == "survival":
            return f"survival of {self.replicates}"
        if self.stat == "ci":
            return f"{self.metric} {100 * self.level:g} % CI width of the mean ({self.replicates})"
        return f"{self.metric} ({self.stat} of {self.replicates})"

    def panel(self, others: list[int], combo: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(values, category) of one panel: the grid with axis ``others[j]`` at index
        ``combo[j]``; the remaining (x, y) axes keep file order."""
        sel: list = [slice(None)] * len(self.axes)
        for i, k in zip(others, combo):
            sel[i] = k
        return self.values[tuple(sel)], self.category[tuple(sel)]


def load_results(path, metric: str, stat: str | None = None,
                 min_survival: float = 0.5) -> Results:
    """:func:`_load_results`, with the survival a cell needs to be a panel's best."""
    import dataclasses

    if not 0.0 <= float(min_survival) <= 1.0:
        raise UserError(f"--min-survival must lie in [0, 1], got {min_survival:g}")
    return dataclasses.replace(_load_results(path, metric, stat), min_survival=float(min_survival))


def _load_results(path, metric: str, stat: str | None = None) -> Results:
    """``metric`` of the sweep file ``path`` as :class:`Results` (UserError: no axes, unknown
    metric, unknown stat).

    For a replicated file the cells hold ``stat`` (default ``mean``) over the surviving
    replicates (:data:`STATS`), with the survival fraction and the interval of the mean (or
    median) alongside; a cell without survivors is failed, one with a replicate still pending
    is pending. The stored reductions are used when the sweep is finished, else they are
    computed from the replicates (the same function, seed and resample count). For a
    single-draw file ``stat`` may be ``mean`` or ``median`` (the one draw) or ``survival``
    (1 - failed).
    """
    path = os.fspath(path)
    if stat is not None and stat not in STATS:
        raise UserError(f"unknown --stat {stat!r} (valid: {', '.join(STATS)})")
    axes, data, attrs = read_results(path)
    names = list(axes)
    metrics = attrs["metric_names"]
    if metric not in metrics:
        raise UserError(f"{path}: unknown metric {metric!r} (valid: {', '.join(metrics)})")
    if not names:
        raise UserError(f"{path}: the sweep has no axes, nothing to plot")
    var = attrs["variables"]
    leaves = [n.split(".", 1)[-1] for n in names]
    views = []
    for n, leaf in zip(names, leaves):
        a = var[n]
        is_choice = axes[n].dtype.kind in "US"
        scale = float(a.get("display_scale", 1.0)) if not is_choice else 1.0
        unit = a.get("display_units", a.get("units", "")) if not is_choice else ""
        views.append(AxisView(name=n, short=leaf if leaves.count(leaf) == 1 else n,
                               coords=axes[n], is_choice=is_choice, scale=scale,
                               unit=pretty_unit(str(unit))))
    n_rep = int(attrs.get("replicates", 0) or 0)
    unit = pretty_unit(var[metric].get("units", ""))
    lower = bool(var[metric].get("lower_is_better", 1))
    if n_rep:
        return _replicated(path, attrs, views, data, var, metric, stat or "mean", n_rep, unit,
                           lower)
    if stat in ("std", "ci"):
        raise UserError(f"{path}: --stat {stat} needs replicates; this file holds one draw per "
                        "cell (add [replicates] n = ... to the spec)")
    raw = data[metric]
    values = raw.astype(np.float64)
    if var[metric].get("kind") == "flag":
        values[raw < 0] = np.nan
    done = data[DONE]
    cat = np.full(values.shape, CAT_OK, dtype=np.int8)
    if stat == "survival":
        alive = (data[FAILED_METRIC] == 0) if FAILED_METRIC in data else np.ones(done.shape, bool)
        values = alive.astype(np.float64)
        unit, lower = "", False
    else:
        cat[~np.isfinite(values)] = CAT_NONFINITE
        if FAILED_METRIC in data and metric != FAILED_METRIC:
            cat[data[FAILED_METRIC] == 1] = CAT_FAILED
    cat[~done] = CAT_PENDING
    return Results(path=path, attrs=attrs, axes=views, values=values, category=cat, metric=metric,
                   metric_unit=unit, lower_is_better=lower,
                   stat=stat or "", survival=None)


def _replicated(path, attrs, views, data, var, metric, stat, n_rep, unit, lower) -> Results:
    """:func:`load_results` of a replicated file: reductions over the replicate axis."""
    from gaitjax.store.sweep import reduce_cells

    done_all = data[DONE].all(axis=-1)
    level = float(attrs.get("ci_level", 0.95))
    is_flag = var[metric].get("kind") == "flag"
    if is_flag:  # a flag: the fraction of (done) replicates where it is set
        raw = data[metric].astype(np.float64)
        got = data[DONE] & (raw >= 0)
        frac = np.where(got, raw, 0).sum(-1) / np.maximum(got.sum(-1), 1)
        alive = data[DONE] & ((data[FAILED_METRIC] == 0) if FAILED_METRIC in data else True)
        red = {"survival": alive.sum(-1) / n_rep, "mean": frac, "median": frac,
               "n": got.sum(-1).astype(np.float64)}
    else:
        red = read_cell_stats(path, metric)
        if red is None:  # not finished: the same reductions, computed now
            from gaitjax.params import MetricSpec

            m = MetricSpec(metric, var[metric].get("units", "1"), "", cost=_is_cost(var[metric]))
            cells = reduce_cells([m], {metric: data[metric],
                                       **({FAILED_METRIC: data[FAILED_METRIC]}
                                          if FAILED_METRIC in data else {})}, data[DONE],
                                 resamples=int(attrs.get("bootstrap_resamples", 2000)),
                                 seed=int(attrs.get("bootstrap_seed", attrs.get("seed", 0))),
                                 level=level)
            red = {k.split(".", 1)[1] if "." in k else k: np.asarray(v, np.float64)
                   for k, v in cells.items()}
    if is_flag and stat in ("std", "ci"):
        raise UserError(f"{path}: --stat {stat} applies to float metrics; {metric!r} is a flag")
    survival = np.asarray(red["survival"], np.float64)
    lo = hi = None
    if stat == "survival":
        values, unit, lower = survival.copy(), "", False
    elif stat == "ci":
        values = np.asarray(red["mean_hi"] - red["mean_lo"], np.float64)
        lower = True
    else:
        values = np.asarray(red[stat], np.float64)
    if not is_flag and stat in ("mean", "median", "ci"):
        key = "median" if stat == "median" else "mean"
        lo, hi = red[f"{key}_lo"], red[f"{key}_hi"]
    cat = np.full(values.shape, CAT_OK, dtype=np.int8)
    if stat != "survival":
        cat[~np.isfinite(values)] = CAT_NONFINITE
        if metric != FAILED_METRIC:
            cat[survival <= 0] = CAT_FAILED
    cat[~done_all] = CAT_PENDING
    return Results(path=path, attrs=attrs, axes=views, values=values, category=cat,
                   metric=metric, metric_unit=unit, lower_is_better=lower, replicates=n_rep,
                   stat=stat, survival=survival, lo=lo, hi=hi, level=level)


def _is_cost(attrs: dict) -> bool:
    """Whether a metric variable is a cost (+inf for a failure): its ``cost`` attribute."""
    return bool(int(attrs.get("cost", 0)))


def choose_axes(d: Results, x: str | None, y: str | None) -> tuple[int, int | None, list[int]]:
    """Positions (in file order) of the x axis, the y axis (None: 1-D plot) and the others."""
    names = [a.name for a in d.axes]
    xi = names.index(resolve_axis_name(x, names)) if x is not None else None
    yi = names.index(resolve_axis_name(y, names)) if y is not None else None
    if xi is not None and xi == yi:
        raise UserError(f"x and y are the same axis {names[xi]!r}")
    # Candidates for an automatic choice: numeric axes with >= 2 points, largest first.
    cands = sorted((i for i, a in enumerate(d.axes) if not a.is_choice and a.size >= 2
                    and i not in (xi, yi)), key=lambda i: (-d.axes[i].size, i))
    if xi is None and yi is None:
        if len(cands) >= 2:
            xi, yi = sorted(cands[:2])  # the two largest, in file order
        elif cands:
            xi = cands[0]
        else:  # only choice or single-point axes: a bar plot over the largest
            xi = max(range(len(names)), key=lambda i: (d.axes[i].size, -i))
    elif xi is None:
        if cands:
            xi = cands[0]
        else:
            xi, yi = yi, None
    elif yi is None and cands:
        yi = cands[0]
    others = [i for i in range(len(names)) if i not in (xi, yi)]
    return xi, yi, others


def panels_of(d: Results, others: list[int]) -> list[tuple[dict, tuple]]:
    """``[(panel coords, index tuple over `others`), ...]`` for every combination."""
    out = []
    for combo in itertools.product(*(range(d.axes[i].size) for i in others)):
        coords = {d.axes[i].name: coord(d.axes[i], k) for i, k in zip(others, combo)}
        out.append((coords, combo))
    return out


def coord(a: AxisView, k: int):
    return str(a.coords[k]) if a.is_choice else float(a.coords[k])


def best_cells(d: Results, others: list[int]) -> list[PanelMin]:
    """Best valid cell of each panel (combination of the ``others`` axes), in C order; in a
    replicated file only cells with survival >= ``d.min_survival`` compete, and each minimum
    carries its interval and survival."""
    out = []
    elig = d.eligible()
    for coords, combo in panels_of(d, others):
        vals, _ = d.panel(others, combo)
        sel: list = [slice(None)] * len(d.axes)
        for i, k in zip(others, combo):
            sel[i] = k
        ok = elig[tuple(sel)]
        free = [i for i in range(len(d.axes)) if i not in others]  # xi, yi in file order
        if not ok.any():
            out.append(PanelMin(coords, None, None, {}, d.lower_is_better))
            continue
        masked = np.where(ok, vals, np.inf if d.lower_is_better else -np.inf)
        j = int(np.argmin(masked) if d.lower_is_better else np.argmax(masked))
        sub = np.unravel_index(j, vals.shape)
        index = [0] * len(d.axes)
        for i, k in zip(others, combo):
            index[i] = k
        for i, k in zip(free, sub):
            index[i] = int(k)
        point = {a.name: coord(a, index[n]) for n, a in enumerate(d.axes)}
        ix = tuple(index)
        lo = float(d.lo[ix]) if d.lo is not None else None
        hi = float(d.hi[ix]) if d.hi is not None else None
        surv = float(d.survival[ix]) if d.survival is not None else None
        out.append(PanelMin(coords, float(vals[sub]), ix, point, d.lower_is_better, lo, hi,
                            surv))
    return out


def panel_minima(path, metric: str = "cot", x: str | None = None,
                 y: str | None = None, stat: str | None = None,
                 min_survival: float = 0.5) -> list[PanelMin]:
    """The best cell of every panel that :func:`plot_heatmaps` draws with the same arguments.

    Cells that failed, are not finite or not computed are skipped. Panels come in C order over
    the panel axes (file order). For a 1-D plot, each series is one entry.
    """
    d = load_results(path, metric, stat, min_survival)
    _, _, others = choose_axes(d, x, y)
    return best_cells(d, others)


__all__ = ["STATS", "AxisView", "CAT_FAILED", "CAT_NONFINITE", "CAT_OK", "CAT_PENDING", "FAILED_METRIC",
           "PanelMin", "Results", "best_cells", "choose_axes", "coord", "load_results",
           "panel_minima", "panels_of", "pretty_unit"]
