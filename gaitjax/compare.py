"""Comparing two replicated maps cell by cell: ``gaitjax compare A.h5 B.h5 [--metric cot]``.

Two sweep files over the same grid (same axes, same coordinates; e.g. feedforward against
feedback, one model against another, the CPU against the GPU, seed 0 against seed 1), each with
``[replicates]``. For every cell, over the replicates that survived with a finite value
(:func:`gaitjax.stats.compare_maps`):

* ``diff`` = statistic(B) - statistic(A) (the mean by default, or the median) and its bootstrap
  interval;
* a two-sided **permutation test** of that difference (the replicates of both maps pooled and
  reassigned), its p-value, and Benjamini-Hochberg q-values over all testable cells (on by
  default: a map of thousands of cells tested at 5 % would otherwise call 5 % of identical
  cells different);
* the survival fractions and a Fisher exact test of their difference;
* whether the two cells' own intervals overlap.

The verdict of each cell is *B lower* (significantly), *B higher*, *indistinguishable*, or
*untestable* (fewer than two survivors on a side). :func:`compare_files` returns the per-cell
arrays and a summary; :func:`compare_figure` draws the difference with the indistinguishable
cells greyed out and the verdicts.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from gaitjax.errors import UserError
from gaitjax.store.panels import FAILED_METRIC, choose_axes, load_results, panels_of
from gaitjax.store.sweep import DONE, read_results


#: verdict of a cell with fewer than two survivors on a side, and its colour in the figure
UNTESTABLE = -2
UNTESTABLE_COLOR = "#bdbdbd"


@dataclass
class Comparison:
    """Two maps compared (:func:`compare_files`)."""

    a: str
    b: str
    metric: str
    stat: str
    cells: dict  #: per-cell arrays of :func:`gaitjax.stats.compare_maps`, grid-shaped
    summary: dict  #: :func:`gaitjax.stats.summarize_comparison`
    level: float
    fdr: bool
    replicates: tuple[int, int]

    def lines(self) -> list[str]:
        """The summary as text, one fact a line."""
        s = self.summary
        t = max(1, int(s["testable"]))
        word = "q" if self.fdr else "p"
        alpha = 1 - self.level
        out = [
            f"{self.metric} ({self.stat} over surviving replicates): B = {self.b} minus "
            f"A = {self.a}, {self.replicates[0]} vs {self.replicates[1]} replicates per cell",
            f"cells: {int(s['cells'])}, testable (>= 2 survivors in both): {int(s['testable'])}",
            f"B significantly lower: {int(s['better'])} ({s['better'] / t:.1%}), higher: "
            f"{int(s['worse'])} ({s['worse'] / t:.1%}), indistinguishable: "
            f"{int(s['indistinguishable'])} ({s['agree_fraction']:.1%}) "
            f"[permutation test, {word} < {alpha:g}"
            f"{', Benjamini-Hochberg' if self.fdr else ''}]",
            f"intervals overlap ({100 * self.level:g} % CI of the {self.stat}): "
            f"{s['overlap_fraction']:.1%} of testable cells",
            f"survival agrees (Fisher exact p >= {alpha:g}): {int(s['survival_agree'])} of "
            f"{int(s['cells'])} cells",
        ]
        return out


def _replicates(path: str, metric: str):
    axes, data, attrs = read_results(path)
    n = int(attrs.get("replicates", 0) or 0)
    if not n:
        raise UserError(f"{path}: holds one draw per cell; comparing maps needs replicates "
                        "(add [replicates] n = ... to the spec)")
    if metric not in attrs["metric_names"]:
        raise UserError(f"{path}: unknown metric {metric!r} (valid: "
                        f"{', '.join(attrs['metric_names'])})")
    if attrs["variables"][metric].get("kind") == "flag":
        raise UserError(f"{path}: {metric!r} is a flag; compare a float metric (or its "
                        "survival, always reported)")
    v = np.asarray(data[metric], np.float64)
    alive = data[DONE] & ((data[FAILED_METRIC] == 0) if FAILED_METRIC in data else True)
    return axes, v, alive, attrs, n


def _same_grid(pa: str, pb: str, ax_a: dict, ax_b: dict) -> None:
    if list(ax_a) != list(ax_b):
        raise UserError(f"{pb}: its axes ({', '.join(ax_b) or 'none'}) differ from those of {pa} "
                        f"({', '.join(ax_a) or 'none'}); compare maps of the same grid")
    for name in ax_a:
        x, y = ax_a[name], ax_b[name]
        same = (x.shape == y.shape and (np.array_equal(x, y) if x.dtype.kind in "US"
                                         else np.allclose(x, y, rtol=1e-9, atol=1e-12)))
        if not same:
            raise UserError(f"{pb}: axis {name} has other values than in {pa}; compare maps of "
                            "the same grid")


def compare_files(a, b, metric: str = "cot", *, stat: str = "mean", level: float = 0.95,
                  resamples: int = 2000, seed: int = 0, fdr: bool = True) -> Comparison:
    """Compare ``metric`` of two replicated sweep files cell by cell (see the module).

    Raises:
      UserError: a file that is not a replicated sweep, another grid, an unknown or flag
        metric, a bad statistic or level.
    """
    from gaitjax import stats

    a, b = os.fspath(a), os.fspath(b)
    if stat not in ("mean", "median"):
        raise UserError(f"unknown --stat {stat!r} for compare (valid: mean, median)")
    if not 0 < level < 1:
        raise UserError(f"--level must lie in (0, 1), got {level:g}")
    ax_a, va, alive_a, _, na = _replicates(a, metric)
    ax_b, vb, alive_b, _, nb = _replicates(b, metric)
    _same_grid(a, b, ax_a, ax_b)
    ok_a, ok_b = alive_a & np.isfinite(va), alive_b & np.isfinite(vb)
    cells = stats.compare_maps(np.where(ok_a, va, 0.0), ok_a, np.where(ok_b, vb, 0.0), ok_b,
                               stat=stat, resamples=resamples, seed=seed, level=level, fdr=fdr)
    # survival counts every replicate that did not fail (a finite value is not required)
    cells["survival_a"] = alive_a.mean(-1)
    cells["survival_b"] = alive_b.mean(-1)
    cells["survival_p"] = stats.fisher_exact_p(alive_a.sum(-1), na, alive_b.sum(-1), nb)
    summary = stats.summarize_comparison(cells)
    return Comparison(a, b, metric, stat, cells, summary, level, fdr, (na, nb))


def diff_scale(diff, q: float = 98.0) -> tuple[float, float]:
    """(span, largest) of the finite |B - A|: the colour range of the comparison figure is
    +-span, the q-th percentile, so that the bulk of the differences sets it, not the largest
    (a few near-standstill cells with CoT in the 10^5 would wash out all the others); larger
    differences are drawn at the ends of the scale (the colour bar's arrows)."""
    a = np.abs(np.asarray(diff, np.float64))
    a = a[np.isfinite(a)]
    if a.size == 0:
        return 1.0, 1.0
    return float(np.percentile(a, q)), float(a.max())


def diff_norm(diff, heavy: float = 20.0, span: float | None = None):
    """The colour normalisation of the comparison figure: linear over +-span (:func:`diff_scale`)
    when the differences are of one size; symmetric-logarithmic, linear within +-the median
    |B - A| and logarithmic out to +-span, when span exceeds ``heavy`` times that median (a CoT
    map near the edge of stability, where a few cells differ by thousands and most by tenths:
    on a linear scale of +-span those would all look alike). ``span``: :func:`diff_scale`'s, where
    the caller has it. Returns (norm, "linear" | "symlog")."""
    from matplotlib import colors as mcolors

    if span is None:
        span, _ = diff_scale(diff)
    a = np.abs(np.asarray(diff, np.float64))
    a = a[np.isfinite(a) & (a > 0)]
    mid = float(np.median(a)) if a.size else 0.0
    if span > 0 and mid > 0 and span > heavy * mid:
        return mcolors.SymLogNorm(linthresh=mid, linscale=1.0, vmin=-span, vmax=span, base=10), "symlog"
    return mcolors.TwoSlopeNorm(vcenter=0.0, vmin=-span or -1.0, vmax=span or 1.0), "linear"


#: the least distance (a fraction of the colour bar) of a symmetric-log tick from the 0 tick
SYMLOG_TICK_GAP = 0.08


def symlog_ticks(norm) -> list[float]:
    """Colour-bar ticks of a symmetric-log :func:`diff_norm`: 0 and the decades +-10^k out to
    the span, leaving out those nearer 0 on the bar than ``SYMLOG_TICK_GAP`` (the decades about
    the linear threshold sit beside 0 there, their labels over 0's)."""
    import math

    lo = math.floor(math.log10(norm.linthresh))
    hi = math.floor(math.log10(norm.vmax) + 1e-9)
    pos = [10.0 ** k for k in range(lo, hi + 1)]
    pos = [v for v in pos if abs(float(norm(v)) - 0.5) >= SYMLOG_TICK_GAP]
    return [-v for v in reversed(pos)] + [0.0] + pos


def compare_figure(c: Comparison, x: str | None = None, y: str | None = None):
    """Difference B - A per panel, indistinguishable cells greyed, verdicts outlined."""
    import math

    from matplotlib import colors as mcolors
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    d = load_results(c.a, c.metric)
    xi, yi, others = choose_axes(d, x, y)
    diff = np.asarray(c.cells["diff"], np.float64)
    verdict = np.asarray(c.cells["verdict"])
    fin = np.isfinite(diff)
    span, full = diff_scale(diff)
    norm, scale = diff_norm(diff, span=span)
    panels = panels_of(d, others)
    n = len(panels)
    ncols = min(n, 4)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(1.8 + 4.3 * ncols, 1.6 + 3.9 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(nrows, ncols, squeeze=False)
    mesh = None
    for k, (coords, combo) in enumerate(panels):
        ax = axs[k // ncols][k % ncols]
        sel: list = [slice(None)] * len(d.axes)
        for i, kk in zip(others, combo):
            sel[i] = kk
        dv, vv = diff[tuple(sel)], verdict[tuple(sel)]
        ax_x = d.axes[xi]
        if yi is None:  # one axis: bars of the difference with its interval
            lo = np.asarray(c.cells["diff_lo"])[tuple(sel)][ax_x.order]
            hi = np.asarray(c.cells["diff_hi"])[tuple(sel)][ax_x.order]
            v = dv[ax_x.order]
            colors = ["#2ca02c" if t == -1 else "#d62728" if t == 1 else "#9a9a9a"
                      for t in vv[ax_x.order]]
            ax.bar(ax_x.positions, np.nan_to_num(v), color=colors, width=0.8 * np.min(
                np.diff(ax_x.positions), initial=1.0))
            ax.errorbar(ax_x.positions, v, yerr=[v - lo, hi - v], ls="none", color="black")
            ax.axhline(0, color="black", lw=0.8)
            ax.set_xlabel(ax_x.label)
            ax.set_ylabel(f"{c.metric} B - A")
        else:
            ax_y = d.axes[yi]
            order = [ax_y.order, ax_x.order] if yi < xi else [ax_x.order, ax_y.order]
            grid = dv[np.ix_(*order)]
            ver = vv[np.ix_(*order)]
            if xi < yi:
                grid, ver = grid.T, ver.T
            shown = np.ma.masked_where((ver != -1) & (ver != 1), grid)
            ax.pcolormesh(ax_x.edges, ax_y.edges, np.ma.masked_invalid(grid), cmap="RdBu_r",
                          norm=norm, alpha=0.25, shading="flat", rasterized=True)
            mesh = ax.pcolormesh(ax_x.edges, ax_y.edges, shown, cmap="RdBu_r", norm=norm,
                                 shading="flat", rasterized=True)
            untestable = np.ma.masked_where(ver != UNTESTABLE, np.zeros(ver.shape))
            if untestable.count():
                ax.pcolormesh(ax_x.edges, ax_y.edges, untestable,
                              cmap=mcolors.ListedColormap([UNTESTABLE_COLOR]), shading="flat",
                              rasterized=True)
            ax.set_xlabel(ax_x.label)
            ax.set_ylabel(ax_y.label)
            for axis, view in ((ax.xaxis, ax_x), (ax.yaxis, ax_y)):
                if view.is_choice:
                    axis.set_ticks(view.positions, [str(s) for s in view.coords])
        head = ", ".join(f"{k2} = {v2}" for k2, v2 in coords.items())
        lower, higher = int((vv == -1).sum()), int((vv == 1).sum())
        same, unt = int((vv == 0).sum()), int((vv == UNTESTABLE).sum())
        ax.set_title((head + "\n" if head else "") + f"B lower in {lower}, higher in {higher},\n"
                     f"indistinguishable in {same}; {unt} untestable", fontsize=10)
    for k in range(n, nrows * ncols):
        axs[k // ncols][k % ncols].set_visible(False)
    if mesh is not None:
        cb = fig.colorbar(mesh, ax=axs.ravel().tolist(), shrink=0.9,
                          extend="both" if full > span else "neither")
        if scale == "symlog":
            cb.set_ticks(symlog_ticks(mesh.norm))
        cb.set_label(f"{c.metric} {c.stat}: B - A" + (" (symmetric log)" if scale == "symlog" else ""))
        fig.legend(handles=[Patch(facecolor="#dddddd", label="indistinguishable (faded)"),
                            Patch(facecolor=UNTESTABLE_COLOR,
                                  label="untestable (< 2 survivors in A or B)"),
                            Patch(facecolor="#3b6fb6", label="B significantly lower"),
                            Patch(facecolor="#c8423b", label="B significantly higher")],
                   loc="outside lower center", ncols=4, frameon=False, fontsize=9)
    fig.suptitle(f"{os.path.basename(c.b)} - {os.path.basename(c.a)}: {c.metric} "
                 f"({c.stat}, {100 * c.level:g} % level)")
    return fig


__all__ = ["Comparison", "compare_figure", "compare_files", "diff_norm", "diff_scale", "symlog_ticks"]
