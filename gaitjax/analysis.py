"""Reading a results file the way the seed reads its heat maps: low-cost regions and their gaits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitjax.store.panels import load_results, panels_of


@dataclass
class Region:
    """A connected region of low cost in one 2-D panel."""

    panel: dict
    size: int  #: number of grid cells
    value: float  #: the region's minimum
    point: dict  #: axis name -> coordinate of the minimum
    gait: str  #: footfall pattern at the minimum (ellipse gaits), or ""
    lo: float | None = None  #: replicated files: the interval of the minimum's value
    hi: float | None = None
    survival: float | None = None  #: replicated files: the minimum cell's survival
    plausible: int = 0  #: replicated files: cells of the region whose interval reaches the
    #: minimum's (not distinguishable from the best at the file's confidence level)


def connected_regions(mask: np.ndarray, wrap_y: bool = False) -> list[np.ndarray]:
    """4-connected components of a 2-D boolean mask (optionally periodic along axis 1), each a
    boolean mask of the shape of ``mask``, in the order of their first cell (C order).

    ``scipy.ndimage.label`` labels the plane; with ``wrap_y``, labels that touch across the seam
    (column 0 and the last column of a row) are merged as the connected components
    (``scipy.sparse.csgraph``) of the graph of those contacts.
    """
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    mask = np.asarray(mask, dtype=bool)
    labels, n = ndimage.label(mask)  # the default structure: 4-connectivity
    if n == 0:
        return []
    if wrap_y and mask.shape[1] > 1:
        a, b = labels[:, 0], labels[:, -1]
        touch = (a > 0) & (b > 0)
        graph = coo_matrix((np.ones(int(touch.sum())), (a[touch] - 1, b[touch] - 1)), shape=(n, n))
        _, merged = connected_components(graph, directed=False)
        labels = np.where(labels > 0, merged[labels - 1] + 1, 0)
    ids, first = np.unique(labels.ravel(), return_index=True)
    order = [int(i) for i in ids[np.argsort(first)] if i > 0]
    return [labels == i for i in order]


def cell_gait(point: dict, attrs: dict) -> str:
    """The gait a cell of an ellipse-gait file commands (:func:`gaitjax.gaits.ellipse.gait_name`),
    from its ``point`` (axis -> value or label) and the file's attributes (the spec's ``[fixed]``
    symmetry where it is not an axis); "" for other gaits or without a lag."""
    if attrs.get("gait") != "ellipse" or "ellipse.lag" not in point:
        return ""
    from gaitjax.gaits.ellipse import SYMMETRY, gait_name

    sym = point.get("ellipse.symmetry", attrs.get("spec_content", {}).get("fixed", {}).get(
        "ellipse.symmetry", 1.0))
    sym = SYMMETRY.get(sym, sym)
    return gait_name(float(sym), point["ellipse.lag"])


def low_cost_regions(path, metric: str = "cot", factor: float = 2.0, x: str | None = None,
                     y: str | None = None, min_size: int = 1, stat: str | None = None,
                     min_survival: float = 0.5) -> list[Region]:
    """Regions where ``metric`` is within ``factor`` of its panel minimum, best first per panel.

    The two numeric axes with the most points are x and y (as in the heat maps); any other axis
    makes panels. An axis whose values span [0, 2 pi) (a phase) is treated as periodic. Failed
    cells never belong to a region. In a replicated file a cell is its ``stat`` (mean by
    default) over its surviving replicates and belongs to a region only when at least
    ``min_survival`` of them survived; each region's minimum carries its interval and survival,
    and ``plausible`` counts the region's cells whose interval reaches down to the minimum's
    upper end (cells the replicates cannot tell from the best).
    """
    from gaitjax.errors import UserError

    if not factor > 0:
        raise UserError(f"--factor must be > 0 (cells within factor x the minimum), got {factor:g}")
    d = load_results(path, metric, stat, min_survival)
    names = [a.name for a in d.axes]
    axes = {a.name: a.coords for a in d.axes}
    numeric = [a.name for a in d.axes if not a.is_choice]
    if x is None or y is None:
        if len(numeric) < 2:
            have = {0: "none", 1: f"one ({numeric[0]})"}[len(numeric)]
            raise UserError(f"{d.path}: regions need two numeric axes and the sweep has {have}; "
                            f"draw it with 'gaitjax plot {d.path}'")
        ranked = sorted(numeric, key=lambda n: -len(axes[n]))
        x, y = x or ranked[0], y or [n for n in ranked if n != (x or ranked[0])][0]
    xi, yi = names.index(x), names.index(y)
    others = [i for i in range(len(names)) if i not in (xi, yi)]
    yv = np.asarray(axes[y], dtype=float)
    wrap = len(yv) > 2 and yv[0] == 0 and abs(yv[-1] + (yv[1] - yv[0]) - 2 * np.pi) < 1e-6
    attrs = d.attrs
    regions = []
    elig = d.eligible()

    def cut(a, combo):
        sel: list = [slice(None)] * len(names)
        for i, k in zip(others, combo):
            sel[i] = k
        g = a[tuple(sel)]
        return g.T if xi > yi else g  # rows x, columns y

    for panel, combo in panels_of(d, others):
        grid = cut(d.values, combo)
        finite = np.isfinite(grid) & cut(elig, combo)
        if not finite.any():
            continue
        best = grid[finite].min()
        for comp in connected_regions(finite & (grid <= factor * best), wrap_y=wrap):
            if comp.sum() < min_size:
                continue
            masked = np.where(comp, grid, np.inf)
            i, j = np.unravel_index(np.argmin(masked), masked.shape)
            point = dict(panel, **{x: float(axes[x][i]), y: float(axes[y][j])})
            gait = cell_gait(point, attrs)
            lo = hi = surv = None
            plausible = 0
            if d.lo is not None:
                lo_g, hi_g = cut(d.lo, combo), cut(d.hi, combo)
                lo, hi = float(lo_g[i, j]), float(hi_g[i, j])
                surv = float(cut(d.survival, combo)[i, j])
                plausible = int(np.sum(comp & (lo_g <= hi))) if np.isfinite(hi) else 0
            regions.append(Region(panel, int(comp.sum()), float(masked[i, j]), point, gait,
                                  lo, hi, surv, plausible))
    regions.sort(key=lambda r: (tuple(str(v) for v in r.panel.values()), r.value))
    return regions
