"""Heat maps of a sweep's results, like the cost-of-transport figures of the Minitaur study.

:func:`plot_heatmaps` draws one metric of a results file (see :mod:`gaitjax.store.sweep`):

* two axes span each heat map (x and y); every other axis gives one panel per value (per
  combination of values with several), side by side on a shared colour scale;
* a file with one plottable axis gives a line plot (bars for a choice axis), one series per
  combination of the other axes;
* rollouts that failed (flag metric ``failed`` = 1), that finished with a non-finite value
  (e.g. CoT = inf without forward progress) and that are not computed yet (``done`` = 0) are
  drawn in distinct styles explained in a legend;
* the best cell of each panel (minimum, or maximum for a metric with ``lower_is_better`` = 0;
  failed cells excluded) gets a star and a note; :func:`panel_minima` returns the same numbers.

A replicated file (``[replicates]``) shows ``stat`` of each cell over its surviving replicates
(``mean``, ``median``, ``std``, ``survival`` or ``ci``, the width of the interval of the mean):
cells whose survival is below ``min_survival`` are hatched (and never starred; a line plot
rings those points instead), the 50 % survival contour is drawn, and each panel's best cell is
given with its confidence interval.

Only the object-oriented matplotlib API is used (``Figure`` + Agg canvas): no pyplot, no global
state, so it is safe in notebooks and headless.
"""

from __future__ import annotations

import math
import os

import numpy as np
from matplotlib import colors as mcolors
from matplotlib import ticker as mticker
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from gaitjax.errors import UserError
from gaitjax.store.panels import (CAT_FAILED, CAT_NONFINITE, CAT_OK, CAT_PENDING, FAILED_METRIC,
                                  PanelMin, Results, best_cells, choose_axes, load_results,
                                  panel_minima, panels_of)  # panel_minima: public here too
from gaitjax.sweep.grid import resolve_axis_name

#: Perceptually uniform colormap of the metric values.
CMAP = "viridis"
#: Fill of failed rollouts, of finished rollouts with a non-finite value, and hatch of pending.
FAILED_COLOR = "#d62728"
NONFINITE_COLOR = "#c9c9c9"
PENDING_HATCH = "////"
PENDING_HATCH_COLOR = "#9a9a9a"
#: Hatch over cells whose survival is below the threshold, and the survival contour's colour.
LOW_SURVIVAL_HATCH = "xx"
#: the marker of a line plot's points below the survival threshold (a heat map hatches them)
LOW_SURVIVAL_MARKER = dict(marker="o", ms=9, mfc="white", mew=1.5)
SURVIVAL_CONTOUR_COLOR = "#ff7f0e"
#: Automatic log colour scale when the finite values span more than this factor.
LOG_SPAN = 20.0
#: Most panels one figure draws.
MAX_PANELS = 24

# ----------------------------------------------------------------------------------------------
# Drawing


def _norm(d: Results, log: bool | None):
    ok = d.category == CAT_OK
    if not ok.any():
        return None
    finite = d.values[ok]
    lo, hi = float(finite.min()), float(finite.max())
    if log is None:
        log = lo > 0 and hi / lo > LOG_SPAN
    if log:
        if lo <= 0:
            raise UserError(f"{d.path}: log scale needs positive values; {d.metric} has "
                            f"minimum {lo:g}")
        return mcolors.LogNorm(vmin=lo, vmax=hi if hi > lo else lo * 1.01)
    if hi == lo:
        pad = 0.5 * abs(lo) if lo else 0.5
        lo, hi = lo - pad, hi + pad
    return mcolors.Normalize(vmin=lo, vmax=hi)


def _best_note(d: Results, pm: PanelMin, shown: list[int], cat: np.ndarray) -> str:
    """``"min 11.5 at period 0.33 s, lag 0.9 π rad"`` over the axes ``shown``; ``cat`` holds
    the categories of the panel's cells, to say why a panel has no best cell."""
    word = "min" if d.lower_is_better else "max"
    if pm.value is None:
        if (cat == CAT_PENDING).all():
            return "not computed yet"
        return f"no valid {d.metric} (all failed or not finite)"
    at = ", ".join(f"{d.axes[i].short} {d.axes[i].fmt(pm.index[i])}" for i in shown)
    if pm.survival is not None:  # replicated: two lines, the value and where it is
        return f"{word} {pm.value:.3g}{pm.interval()}, survival {pm.survival:.0%}\nat {at}"
    return f"{word} {pm.value:.3g}{pm.interval()} at {at}"


def _legend_handles(d: Results, present: set[int], style: str, star: bool) -> list:
    """Legend entries for the categories present. ``style``: "cells" or "markers"."""
    h = []
    fail = (f"failed ({FAILED_METRIC} = 1)" if d.survival is None
            else "failed: no replicate survived")
    nonfin = f"{d.metric} not finite (e.g. no forward progress)"
    pend = "not computed yet"
    if style == "cells":
        if CAT_FAILED in present:
            h.append(Patch(facecolor=FAILED_COLOR, edgecolor="none", label=fail))
        if CAT_NONFINITE in present:
            h.append(Patch(facecolor=NONFINITE_COLOR, edgecolor="none", label=nonfin))
        if CAT_PENDING in present:
            h.append(Patch(facecolor="white", edgecolor=PENDING_HATCH_COLOR,
                           hatch=PENDING_HATCH, label=pend))
    else:
        for cat, label in ((CAT_FAILED, fail), (CAT_NONFINITE, nonfin), (CAT_PENDING, pend)):
            if cat in present:
                h.append(Line2D([], [], ls="none", **_MARKERS[cat], label=label))
    low = d.survival is not None and d.stat != "survival" and bool((d.survival < d.min_survival).any())
    if low and style == "markers":
        h.append(Line2D([], [], ls="none", **LOW_SURVIVAL_MARKER, mec="black",
                        label=f"survival < {d.min_survival:.0%} (mean of its survivors)"))
    if d.survival is not None and style == "cells":
        if low:
            h.append(Patch(facecolor="none", edgecolor="black", hatch=LOW_SURVIVAL_HATCH,
                           label=f"survival < {d.min_survival:.0%}"))
        if (d.survival < 0.5).any() and (d.survival >= 0.5).any():
            h.append(Line2D([], [], color=SURVIVAL_CONTOUR_COLOR, lw=1.8,
                            label="50 % survival boundary"))
    word = "minimum" if d.lower_is_better else "maximum"
    if star and d.survival is not None:
        word += f" (survival \u2265 {d.min_survival:.0%}, {100 * d.level:g} % CI)"
    if star:
        h.append(Line2D([], [], ls="none", marker="*", ms=13, mfc="white", mec="black",
                    label=f"{word} of each {'panel' if style == 'cells' else 'series'}"))
    return h


_MARKERS = {
    CAT_FAILED: dict(marker="X", ms=8, mfc=FAILED_COLOR, mec=FAILED_COLOR),
    CAT_NONFINITE: dict(marker="v", ms=7, mfc=NONFINITE_COLOR, mec="#555555"),
    CAT_PENDING: dict(marker="o", ms=7, mfc="white", mec=PENDING_HATCH_COLOR),
}


def _title(d: Results, title: str | None) -> str:
    if title is not None:
        return title
    a = d.attrs
    name = a.get("name", os.path.basename(d.path))
    robot = str(a.get("robot"))
    if robot.endswith(".toml"):  # a robot description file: its name, not the whole path
        robot = os.path.basename(robot)
    t = f"{name}: {d.label} ({robot}, {a.get('gait')})"
    n_done, size = int(d.category.size - (d.category == CAT_PENDING).sum()), d.category.size
    if n_done < size:
        t += f" \u2014 partial: {n_done}/{size} rollouts done"
    return t


def _metric_label(d: Results) -> str:
    return f"{d.label} [{d.metric_unit}]" if d.metric_unit else d.label


def make_figure(path, metric: str = "cot", x: str | None = None, y: str | None = None,
                log: bool | None = None, title: str | None = None, stat: str | None = None,
                min_survival: float = 0.5) -> tuple[Figure, list[PanelMin]]:
    """Build the figure :func:`plot_heatmaps` saves; also return the panel minima.

    Arguments as for :func:`plot_heatmaps`. The star of each panel is a ``Line2D`` with gid
    ``"panel-min"`` at the cell centre in display units (coordinate / display_scale; choice
    axes at positions 0, 1, ...).
    """
    d = load_results(path, metric, stat, min_survival)
    xi, yi, others = choose_axes(d, x, y)
    minima = best_cells(d, others)
    if len(minima) > MAX_PANELS and yi is not None:
        raise UserError(f"{d.path}: {len(minima)} panels (axes "
                        f"{', '.join(d.axes[i].name for i in others)}); at most {MAX_PANELS}: "
                        "choose x and y among the larger axes")
    norm = _norm(d, log)
    if yi is None:
        fig = _line_figure(d, xi, others, minima, norm)
    else:
        fig = _heatmap_figure(d, xi, yi, others, minima, norm)
    fig.suptitle(_title(d, title))
    return fig, minima


def _heatmap_figure(d: Results, xi: int, yi: int, others: list[int], minima: list[PanelMin],
                    norm) -> Figure:
    ax_x, ax_y = d.axes[xi], d.axes[yi]
    n = len(minima)
    ncols = min(n, 4)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(0.8 + 4.3 * ncols + 1.0, 1.2 + 3.9 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    # Arrange the data as (others..., y, x) with both plotted axes in increasing order.
    perm = [*others, yi, xi]
    vals = np.transpose(d.values, perm)[..., ax_y.order, :][..., ax_x.order]
    cat = np.transpose(d.category, perm)[..., ax_y.order, :][..., ax_x.order]
    surv = (None if d.survival is None
            else np.transpose(d.survival, perm)[..., ax_y.order, :][..., ax_x.order])
    inv_x, inv_y = np.argsort(ax_x.order), np.argsort(ax_y.order)
    cat_cmap = mcolors.ListedColormap([FAILED_COLOR, NONFINITE_COLOR])
    cat_norm = mcolors.Normalize(vmin=CAT_FAILED - 0.5, vmax=CAT_NONFINITE + 0.5)
    mesh = None
    for k, (pm, (coords, combo)) in enumerate(zip(minima, panels_of(d, others))):
        ax = axs[k // ncols][k % ncols]
        v, c = vals[combo], cat[combo]
        ax.patch.set_facecolor("white")
        ax.patch.set_hatch(PENDING_HATCH)
        if hasattr(ax.patch, "set_hatchcolor"):  # matplotlib >= 3.10; else rc hatch.color
            ax.patch.set_hatchcolor(PENDING_HATCH_COLOR)
        if norm is not None:
            mesh = ax.pcolormesh(ax_x.edges, ax_y.edges, np.ma.masked_where(c != CAT_OK, v),
                                 cmap=CMAP, norm=norm, shading="flat", rasterized=True)
        bad = np.ma.masked_where((c != CAT_FAILED) & (c != CAT_NONFINITE), c)
        if bad.count():
            ax.pcolormesh(ax_x.edges, ax_y.edges, bad, cmap=cat_cmap, norm=cat_norm,
                          shading="flat", rasterized=True)
        if surv is not None:
            _survival_marks(ax, d, ax_x, ax_y, surv[combo], c)
        if pm.index is not None:
            px = ax_x.positions[inv_x[pm.index[xi]]]
            py = ax_y.positions[inv_y[pm.index[yi]]]
            ax.plot([px], [py], ls="none", marker="*", ms=15, mfc="white", mec="black",
                    mew=1.0, gid="panel-min", zorder=5)
        head = ", ".join(f"{name} = {_fmt_coord(d, name, val)}" for name, val in coords.items())
        note = _best_note(d, pm, sorted((xi, yi)), c)
        ax.set_title(f"{head}\n{note}" if head else note, fontsize=10)
        ax.set_xlim(ax_x.edges[0], ax_x.edges[-1])
        ax.set_ylim(ax_y.edges[0], ax_y.edges[-1])
        for axis, view in ((ax.xaxis, ax_x), (ax.yaxis, ax_y)):
            if view.is_choice:
                axis.set_ticks(view.positions, [str(s) for s in view.coords])
        if k // ncols == nrows - 1 or k + ncols >= n:
            ax.set_xlabel(ax_x.label)
            ax.tick_params(labelbottom=True)
        if k % ncols == 0:
            ax.set_ylabel(ax_y.label)
    for k in range(n, nrows * ncols):  # unused slots of the last row
        axs[k // ncols][k % ncols].set_visible(False)
    if mesh is not None:
        cb = fig.colorbar(mesh, ax=axs.ravel().tolist(), shrink=0.9, pad=0.02)
        cb.set_label(_metric_label(d))
        if isinstance(norm, mcolors.LogNorm):
            _log_ticks(cb.ax.yaxis)
    present = set(np.unique(d.category).tolist())
    star = any(m.index is not None for m in minima)
    fig.legend(handles=_legend_handles(d, present, "cells", star), loc="outside lower center",
               ncols=2 if d.survival is not None else 4, frameon=False, fontsize=9)
    return fig


def _survival_marks(ax, d: Results, ax_x, ax_y, surv: np.ndarray, cat: np.ndarray) -> None:
    """Hatch the computed cells with survival below the threshold; draw the 50 % contour."""
    if d.stat != "survival":
        low = (cat != CAT_PENDING) & (cat != CAT_FAILED) & (surv < d.min_survival)
        for j, i in zip(*np.nonzero(low)):
            x0, x1 = ax_x.edges[i], ax_x.edges[i + 1]
            y0, y1 = ax_y.edges[j], ax_y.edges[j + 1]
            ax.add_patch(_hatch_rect(x0, y0, x1 - x0, y1 - y0))
    segs = survival_edges(surv, cat != CAT_PENDING, ax_x.edges, ax_y.edges)
    if segs:
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segs, colors=SURVIVAL_CONTOUR_COLOR, linewidths=1.8,
                                         zorder=4, gid="survival-50"))


def survival_edges(surv: np.ndarray, known: np.ndarray, xe: np.ndarray, ye: np.ndarray,
                   level: float = 0.5) -> list:
    """The ``level`` survival contour of a grid of cells (rows y, columns x), along cell edges:
    every edge between two computed cells on either side of ``level``. Cell edges, not an
    interpolated contour, because a cell is one parameter point."""
    hi = (surv >= level) & known
    lo = (surv < level) & known
    segs = []
    jj, ii = np.nonzero((hi[:, 1:] & lo[:, :-1]) | (lo[:, 1:] & hi[:, :-1]))  # vertical edges
    segs += [[(xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1])] for j, i in zip(jj, ii)]
    jj, ii = np.nonzero((hi[1:, :] & lo[:-1, :]) | (lo[1:, :] & hi[:-1, :]))  # horizontal edges
    segs += [[(xe[i], ye[j + 1]), (xe[i + 1], ye[j + 1])] for j, i in zip(jj, ii)]
    return segs


def _hatch_rect(x, y, w, h):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, facecolor="none", edgecolor="black", lw=0.0,
                     hatch=LOW_SURVIVAL_HATCH, zorder=3)


def _log_ticks(axis) -> None:
    """Label a log axis at 1, 2, 5 x 10^k with plain numbers (not only at powers of ten)."""
    axis.set_major_locator(mticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(mticker.NullFormatter())


def _fmt_coord(d: Results, name: str, val) -> str:
    a = next(v for v in d.axes if v.name == name)
    if a.is_choice:
        return str(val)
    return f"{float(val) / a.scale:.3g} {a.unit}".rstrip()


def _line_figure(d: Results, xi: int, others: list[int], minima: list[PanelMin], norm) -> Figure:
    """Metric against one axis: lines (bars for a choice axis), one series per combination of
    the other axes; rollouts without a value are marked in a strip below, one row per series."""
    ax_x = d.axes[xi]
    perm = [*others, xi]
    order = ax_x.order
    inv = np.argsort(order)
    pos = ax_x.positions
    vals = np.transpose(d.values, perm)[..., order]
    cat = np.transpose(d.category, perm)[..., order]
    surv = None if d.survival is None else np.transpose(d.survival, perm)[..., order]
    los = None if d.lo is None else np.transpose(d.lo, perm)[..., order]
    his = None if d.hi is None else np.transpose(d.hi, perm)[..., order]
    panels = panels_of(d, others)
    nser = len(panels)
    marked = bool((cat != CAT_OK).any())

    fig = Figure(figsize=(8.0, 5.2 + (0.25 * nser if marked else 0.0)), layout="constrained")
    FigureCanvasAgg(fig)
    if marked:
        ax, strip = fig.subplots(2, 1, sharex=True,
                                 height_ratios=[6.0, 0.6 + 0.35 * nser])
    else:
        ax, strip = fig.subplots(), None
    width = 0.8 / nser
    names, notes = [], []
    for s, (pm, (coords, combo)) in enumerate(zip(minima, panels)):
        v, c = vals[combo], cat[combo]
        label = ", ".join(f"{name} = {_fmt_coord(d, name, val)}"
                          for name, val in coords.items()) or d.metric
        names.append(", ".join(_fmt_coord(d, name, val) for name, val in coords.items()))
        notes.append((f"{label}: " if coords else "") + _best_note(d, pm, [xi], c))
        color = f"C{s % 10}"
        good = np.where(c == CAT_OK, v, np.nan)
        if ax_x.is_choice:
            xs = pos + (s - (nser - 1) / 2) * width
            ax.bar(xs, np.nan_to_num(good, nan=0.0), width=width * 0.95, color=color,
                   label=label)
        else:
            xs = pos
            ax.plot(xs, good, marker="o", ms=4, color=color, label=label)
        if los is not None and d.stat in ("mean", "median"):  # the interval of each cell
            lo_, hi_ = (np.where(c == CAT_OK, a[combo], np.nan) for a in (los, his))
            if ax_x.is_choice:
                ax.errorbar(xs, good, yerr=[good - lo_, hi_ - good], ls="none", color="black",
                            capsize=3, lw=1)
            else:
                ax.fill_between(xs, lo_, hi_, color=color, alpha=0.2, lw=0)
        if d.survival is not None and d.stat != "survival":  # kept, but shown as weak
            low = (c == CAT_OK) & (surv[combo] < d.min_survival)
            if low.any():
                ax.plot(xs[low], good[low], ls="none", **LOW_SURVIVAL_MARKER, mec=color,
                        gid="low-survival", zorder=4)
        if strip is not None:
            for cat_id, style in _MARKERS.items():
                sel = c == cat_id
                if sel.any():
                    strip.plot(xs[sel], np.full(sel.sum(), s), ls="none", **style)
        if pm.index is not None:
            ax.plot([xs[inv[pm.index[xi]]]], [pm.value], ls="none", marker="*", ms=15,
                    mfc="white", mec="black", gid="panel-min", zorder=5)
    if isinstance(norm, mcolors.LogNorm):
        ax.set_yscale("log")
        _log_ticks(ax.yaxis)
    last = strip if strip is not None else ax
    if ax_x.is_choice:
        last.set_xticks(pos, [str(s) for s in ax_x.coords])
    last.set_xlabel(ax_x.label)
    ax.set_ylabel(_metric_label(d))
    ax.grid(True, alpha=0.3)
    if strip is not None:
        strip.set_ylim(nser - 0.5, -0.5)
        strip.set_yticks(range(nser), names if nser > 1 else ["no value"], fontsize=8)
        strip.grid(True, axis="x", alpha=0.3)
    ax.set_title("\n".join(notes[:6]) + ("\n..." if len(notes) > 6 else ""), fontsize=9)
    present = set(np.unique(d.category).tolist())
    series = ax.get_legend_handles_labels()[0] if nser > 1 else []
    star = any(m.index is not None for m in minima)
    fig.legend(handles=series + _legend_handles(d, present, "markers", star),
               loc="outside lower center", ncols=2, frameon=False, fontsize=9)
    return fig


def plot_heatmaps(path, out_png, metric: str = "cot", x: str | None = None,
                  y: str | None = None, log: bool | None = None,
                  title: str | None = None, stat: str | None = None,
                  min_survival: float = 0.5) -> str:
    """Draw ``metric`` of the results file ``path`` and save it as a PNG.

    Args:
      path: results file written by :mod:`gaitjax.store.sweep`.
      out_png: output file (its directory must exist).
      metric: metric dataset to draw.
      x, y: axes spanning each heat map (dotted name or unique leaf, e.g. ``"period"``).
        Default: the two numeric axes with the most points, in file order. If only one axis can
        be drawn, a line plot (bar plot for a choice axis) of the metric against it.
      log: force a log (True) or linear (False) colour scale; default: log when all finite
        values are positive and span more than a factor of 20.
      title: figure title; default: sweep name, metric, robot and gait (and progress if the
        sweep is partial).
      stat: for a replicated file, what a cell shows (``mean`` by default, ``median``,
        ``std``, ``survival``, ``ci``); see :func:`gaitjax.store.panels.load_results`.
      min_survival: replicated files: cells below this survival are hatched and not starred.

    Returns:
      ``out_png`` as a string.

    Raises:
      UserError: unreadable file, unknown metric or axis, no axes ("nothing to plot"), log
        scale requested for non-positive values, too many panels, unwritable output.
    """
    fig, _ = make_figure(path, metric=metric, x=x, y=y, log=log, title=title, stat=stat,
                         min_survival=min_survival)
    return save_png(fig, out_png)


def save_png(fig: Figure, out_png) -> str:
    """Save ``fig`` as a PNG (UserError naming the file if it cannot be written)."""
    out = os.fspath(out_png)
    try:
        fig.savefig(out, dpi=130)
    except OSError as e:
        raise UserError(f"{out}: cannot write plot ({e.strerror or e})") from None
    return out


# ----------------------------------------------------------------------------------------------
# Samples of an optimisation (gaitjax optimize), alone or over a heat map of the same axes

def _free_display(d):
    """(scale, unit) per free parameter of an optimisation (OptimizationData), from the
    registry."""
    from gaitjax.registry import REGISTRY

    try:
        ps = REGISTRY.param_set(d.attrs["robot"], d.attrs["gait"])
        out = []
        for name, unit in zip(d.free, d.units):
            disp = ps[name].display if name in ps else None
            out.append((disp[0], disp[1]) if disp else (1.0, unit))
        return out
    except Exception:  # noqa: BLE001 - unknown robot of an older version: plain units
        return [(1.0, u) for u in d.units]


def make_samples_figure(path, heatmap=None, x: str | None = None, y: str | None = None,
                        log: bool | None = None) -> Figure:
    """Every sample of an optimisation file (colour: generation), each optimisation's best
    (white diamond), failed samples as red crosses; over the heat map of the sweep ``heatmap``
    (same metric, one panel per outer point) when given, like the Minitaur seed's sampled CoT.
    """
    from gaitjax.store.optimization import load_optimization, match_point

    d = load_optimization(os.fspath(path))
    if not d.free:
        raise UserError(f"{path}: no free parameters")
    names = list(d.free)
    xn = resolve_axis_name(x, names) if x else names[0]
    yn = resolve_axis_name(y, names) if y else (next((n for n in names if n != xn), None))
    jx = names.index(xn)
    jy = names.index(yn) if yn is not None else None
    disp = _free_display(d)
    gen_norm = None
    if heatmap is not None:
        fig, minima = make_figure(heatmap, metric=d.metric, x=xn, y=yn, log=log)
        gd = load_results(os.fspath(heatmap), d.metric)
        gx, gy, others = choose_axes(gd, xn, yn)
        if gd.axes[gx].name != xn or (yn is not None and gd.axes[gy].name != yn):
            raise UserError(f"{heatmap}: its axes do not include the free parameters "
                            f"{', '.join(n for n in (xn, yn) if n)} of {path}")
        sx = gd.axes[gx].scale
        sy = gd.axes[gy].scale if gy is not None else 1.0
        panels = [(fig.axes[k], match_point(d, coords)) for k, (coords, _) in
                  enumerate(panels_of(gd, others))]
    else:
        n = len(d.labels)
        ncols = min(n, 4)
        nrows = math.ceil(n / ncols)
        fig = Figure(figsize=(0.8 + 4.3 * ncols + 1.0, 1.2 + 3.9 * nrows), layout="constrained")
        FigureCanvasAgg(fig)
        axs = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
        sx, sy = disp[jx][0], (disp[jy][0] if jy is not None else 1.0)
        panels = []
        for p in range(n):
            ax = axs[p // ncols][p % ncols]
            ax.set_title(d.labels[p], fontsize=10)
            ax.set_xlabel(f"{xn} [{disp[jx][1]}]" if disp[jx][1] else xn)
            if jy is not None:
                ax.set_ylabel(f"{yn} [{disp[jy][1]}]" if disp[jy][1] else yn)
                ax.set_xlim(d.low[jx] / sx, d.high[jx] / sx)
                ax.set_ylim(d.low[jy] / sy, d.high[jy] / sy)
            else:
                ax.set_ylabel(d.metric)
            panels.append((ax, p))
        for k in range(n, nrows * ncols):
            axs[k // ncols][k % ncols].set_visible(False)
    # failed samples: red on a plain panel, black over a heat map (whose failed cells are red)
    fail_color = "black" if heatmap is not None else FAILED_COLOR
    gmax = max(1, int(d.generation.max()) if d.generation.size else 1)
    gen_norm = mcolors.Normalize(vmin=0, vmax=gmax)
    sc = None
    for ax, p in panels:
        if p is None:
            continue
        sel = d.point == p
        X, c, g = d.x[sel], d.cost[sel], d.generation[sel]
        ok = np.isfinite(c)
        if jy is not None:
            xs, ys = X[:, jx] / sx, X[:, jy] / sy
        else:
            xs, ys = X[:, jx] / sx, np.where(ok, c, np.nan)
        sc = ax.scatter(xs[ok], ys[ok], c=g[ok], cmap="plasma", norm=gen_norm, s=9,
                        edgecolors="black", linewidths=0.3, zorder=6, gid="samples")
        if jy is not None and (~ok).any():
            ax.scatter(xs[~ok], ys[~ok], marker="x", s=10, c=fail_color, linewidths=0.8,
                       zorder=6, gid="failed-samples")
        if d.best_done[p] and np.isfinite(d.best_cost[p]):
            bx = d.best_x[p][jx] / sx
            by = d.best_x[p][jy] / sy if jy is not None else d.best_cost[p]
            ax.plot([bx], [by], ls="none", marker="D", ms=8, mfc="white", mec="black", mew=1.2,
                    zorder=7, gid="opt-best")
            if heatmap is None:
                ax.set_title(f"{d.labels[p]}\nbest {d.metric} {d.best_cost[p]:.3g} after "
                             f"{int(sel.sum())} rollouts", fontsize=10)
    if sc is not None:
        cb = fig.colorbar(sc, ax=[a for a, _ in panels], shrink=0.9, pad=0.01,
                          location="left" if heatmap is not None else "right")
        cb.set_label(f"{d.method} generation")
        cb.ax.yaxis.set_major_locator(mticker.MaxNLocator(integer=True))
    handles = [Line2D([], [], ls="none", marker="o", ms=5, mfc="#f0a030", mec="black",
                      label=f"{d.method} samples ({len(d.cost)}"
                            f"{' in all panels' if len(panels) > 1 else ''})"),
               Line2D([], [], ls="none", marker="D", ms=7, mfc="white", mec="black",
                      label="optimiser best")]
    if (~np.isfinite(d.cost)).any():
        handles.append(Line2D([], [], ls="none", marker="x", color=fail_color,
                              label="failed sample"))
    for old in list(fig.legends):  # the heat map's own legend: merged into one
        handles = list(old.legend_handles) + handles
        for h, t in zip(old.legend_handles, old.get_texts()):
            h.set_label(t.get_text())
        old.remove()
    leg = fig.legend(handles=handles, loc="outside lower center", ncols=4, frameon=False,
                     fontsize=9)
    leg.set_gid("samples-legend")
    if heatmap is None:
        fig.suptitle(f"{os.path.basename(os.fspath(path))}: {d.method} samples, {d.metric}")
    return fig


def plot_samples(path, out_png, heatmap=None, x: str | None = None, y: str | None = None) -> str:
    """Save :func:`make_samples_figure` as a PNG; returns its path."""
    return save_png(make_samples_figure(path, heatmap=heatmap, x=x, y=y), out_png)


# ----------------------------------------------------------------------------------------------
# Where a map's minimum lies: the bootstrap confidence region and the cloud of resampled minima

REGION_COLOR = "#e31a1c"


#: The minimum-location figure colours values from the least to this multiple of it (linear;
#: larger values at the top colour): the landscape near the sweet spot, not the failures' decades.
NEAR_MIN_SPAN = 3.0


def near_minimum_norm(finite: np.ndarray):
    """``(norm, clipped)`` for values ``finite`` (the shown, finite cells): linear from the least
    value to ``NEAR_MIN_SPAN`` times it where the least is positive (``clipped``: some values lie
    above), else linear over the whole range; ``(None, False)`` without values."""
    if not finite.size:
        return None, False
    lo, hi = float(finite.min()), float(finite.max())
    if lo > 0 and hi > NEAR_MIN_SPAN * lo:
        return mcolors.Normalize(lo, NEAR_MIN_SPAN * lo), True
    return mcolors.Normalize(lo, hi if hi > lo else lo + 1.0), False


def minimum_regions_figure(path, plane) -> Figure:
    """Each panel's mean map of a replicated file (cells below the survival threshold masked)
    with the confidence region of its minimum's location outlined (gid ``"argmin-region"``) and
    the resamples' minima as dots whose area grows with their count (gid ``"argmin-cloud"``);
    ``plane`` is :func:`gaitjax.studies.rhex.plane_uncertainty`'s result for ``path``."""
    d = load_results(path, plane["metric"], "mean", plane["min_survival"])
    names = [a.name for a in d.axes]
    xi, yi = names.index(plane["x"]), names.index(plane["y"])
    ax_x, ax_y = d.axes[xi], d.axes[yi]
    others = [i for i in range(len(names)) if i not in (xi, yi)]
    panels = panels_of(d, others)
    elig = d.eligible()
    n = len(panels)
    fig = Figure(figsize=(0.8 + 4.3 * n + 1.0, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(1, n, squeeze=False, sharex=True, sharey=True)[0]
    shown = np.where(elig, d.values, np.nan)
    finite = shown[np.isfinite(shown)]
    norm, clipped = near_minimum_norm(finite)
    mesh = None
    xs, ys = ax_x.positions, ax_y.positions
    for ax, (coords, combo), (_label, r) in zip(axs, panels, plane["panels"]):
        sel: list = [slice(None)] * len(names)
        for i, k in zip(others, combo):
            sel[i] = k
        grid = shown[tuple(sel)]
        grid = grid if xi < yi else grid.T  # (x, y)
        grid = grid[ax_x.order][:, ax_y.order]
        if norm is not None:
            mesh = ax.pcolormesh(ax_x.edges, ax_y.edges, np.ma.masked_invalid(grid.T), cmap=CMAP, norm=norm,
                                 shading="flat", rasterized=True)
        region = np.asarray(r["region"], float)[ax_x.order][:, ax_y.order]
        segs = survival_edges(region.T, np.ones(region.T.shape, bool), ax_x.edges, ax_y.edges)
        # the region's outer boundary too: cells of the region on the map's edge
        from matplotlib.collections import LineCollection

        pad = np.pad(region.T, 1)
        xe = np.concatenate([[ax_x.edges[0]], ax_x.edges, [ax_x.edges[-1]]])
        ye = np.concatenate([[ax_y.edges[0]], ax_y.edges, [ax_y.edges[-1]]])
        segs = [s for s in survival_edges(pad, np.ones(pad.shape, bool), xe, ye)] or segs
        if segs:
            ax.add_collection(LineCollection(segs, colors=REGION_COLOR, linewidths=2.0, zorder=5,
                                             gid="argmin-region"))
        counts = np.asarray(r["counts"], float)[ax_x.order][:, ax_y.order]
        ii, jj = np.nonzero(counts)
        if ii.size:
            ax.scatter(xs[ii], ys[jj], s=4 + 200 * counts[ii, jj] / counts.max(), facecolor="white",
                       edgecolor="black", linewidths=0.6, zorder=6, gid="argmin-cloud")
        head = ", ".join(f"{k} = {v}" for k, v in coords.items())
        ax.set_title(f"{head}\n{100 * plane['level']:g} % region: {r['region_size']} cells", fontsize=10)
        ax.set_xlim(ax_x.edges[0], ax_x.edges[-1])
        ax.set_ylim(ax_y.edges[0], ax_y.edges[-1])
        ax.set_xlabel(ax_x.label)
    axs[0].set_ylabel(ax_y.label)
    if mesh is not None:
        cb = fig.colorbar(mesh, ax=list(axs), shrink=0.9, pad=0.02, extend="max" if clipped else "neither")
        top = f"; above {norm.vmax:.3g} the top colour" if clipped else ""
        cb.set_label(f"{d.metric} (mean of {d.replicates}; survival < {d.min_survival:g} blank{top})")
    fig.legend(handles=[Line2D([], [], color=REGION_COLOR, lw=2, label=f"cells holding {100 * plane['level']:g} % "
                               "of the resampled minima (the bootstrap region; narrower than a true "
                               f"{100 * plane['level']:g} % set, (C5))"),
                        Line2D([], [], ls="none", marker="o", mfc="white", mec="black",
                               label=f"minima of {plane['resamples']} bootstrap resamples (area: count)")],
               loc="outside lower center", ncols=2, frameon=False, fontsize=9)
    sep = plane.get("separation")
    title = f"{os.path.basename(str(path))}: where the least mean {d.metric} lies"
    if sep is not None:
        title += (f"; claim supported at {sep['alpha']:g}: {'yes' if sep['supported'] else 'no'} "
                  f"(p = {sep['p'][0]:.3g}, {sep['p'][1]:.3g})")
    fig.suptitle(title)
    return fig


def plot_minimum_regions(path, out_png, plane) -> str:
    """Save :func:`minimum_regions_figure` as a PNG."""
    return save_png(minimum_regions_figure(path, plane), out_png)
