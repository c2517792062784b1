"""A clickable heat map for notebooks: pick a cell, see its metrics and its footfall diagram.

    from gaitjax.interactive import heatmap_widget
    heatmap_widget("minitaur_cpu.h5")          # in Jupyter: the panels, then click a cell

Built on plotly's ``FigureWidget`` (with ``anywidget``) and ipywidgets (the ``notebooks``
extra). The data come from the same HDF5 file the CLI writes; a click records the rollout of
that cell from the spec stored in the file (one compile the first time) and draws its footfall
diagram (:mod:`gaitjax.viz`). :func:`cell_report` is the same without widgets.
"""

from __future__ import annotations

import io
import math

import numpy as np

from gaitjax.errors import UserError


def cell_report(path, index: tuple[int, ...], diagram: bool = True):
    """Metrics (dict) of the grid cell ``index`` (one int per axis, file order) of the results
    file ``path`` and, with ``diagram``, the footfall diagram Figure of its rollout (or None when
    the robot has no foot sites)."""
    from gaitjax.registry import REGISTRY
    from gaitjax.sweep.spec import parse_spec
    from gaitjax.store.sweep import read_results

    axes, data, attrs = read_results(path)
    names = list(axes)
    if len(index) != len(names):
        raise UserError(f"{path}: a cell needs {len(names)} indices ({', '.join(names)})")
    for k, (n, i) in enumerate(zip(names, index)):
        if not 0 <= int(i) < len(axes[n]):
            raise UserError(f"{path}: index {i} out of range for axis {n} ({len(axes[n])} points)")
    idx = tuple(int(i) for i in index)
    at = {n: (str(axes[n][i]) if axes[n].dtype.kind in "US" else float(axes[n][i]))
          for n, i in zip(names, idx)}
    # a replicated file: each metric is the list of the cell's replicates, with their mean
    # and survival (gaitjax.store.panels.load_results gives the intervals)
    metrics = {m: (np.asarray(v[idx]).tolist() if np.ndim(v[idx]) else
                   (v[idx].item() if hasattr(v[idx], "item") else v[idx]))
               for m, v in data.items()}
    if int(attrs.get("replicates", 0) or 0):
        done = bool(np.all(data["done"][idx]))
        alive = np.asarray(data["failed"][idx]) == 0 if "failed" in data else None
        if alive is not None:
            metrics["survival"] = float(alive.mean())
        metrics["done"] = done
    fig = None
    if diagram and metrics.get("done"):
        from gaitjax.viz import diagram_figure, record

        spec = parse_spec(attrs.get("spec_text") or attrs["spec"], REGISTRY, path=str(path))
        rec = record(spec, {k: (v if isinstance(v, str) else repr(v)) for k, v in at.items()})
        if rec.feet is not None:
            fig = diagram_figure(rec)
    return {"at": at, **metrics}, fig


def heatmap_widget(path, metric: str = "cot", x: str | None = None, y: str | None = None,
                   diagram: bool = True):
    """An ipywidgets VBox: one plotly heat map per panel (as :func:`gaitjax.plot.plot_heatmaps`
    arranges them) above an output area that shows the clicked cell's metrics and diagram."""
    try:
        import ipywidgets as W
        import plotly.graph_objects as go
        from plotly.subplots import make_subplots
    except ImportError as e:
        raise UserError(f"the interactive heat map needs the notebooks extra "
                        f"(pip install 'gaitjax[notebooks]'): {e}") from None
    from gaitjax.store.panels import choose_axes, load_results, panels_of

    d = load_results(str(path), metric)
    xi, yi, others = choose_axes(d, x, y)
    if yi is None:
        raise UserError(f"{path}: the interactive heat map needs two numeric axes")
    ax_x, ax_y = d.axes[xi], d.axes[yi]
    panels = panels_of(d, others)
    n = len(panels)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    titles = [", ".join(f"{k} = {v}" for k, v in c.items()) or d.metric for c, _ in panels]
    base = make_subplots(rows=rows, cols=cols, subplot_titles=titles, shared_yaxes=True)
    fw = go.FigureWidget(base)
    finite = d.values[np.isfinite(d.values)]
    log = finite.size and finite.min() > 0 and finite.max() / finite.min() > 20
    for k, (coords, combo) in enumerate(panels):
        v, _ = d.panel(others, combo)
        if xi < yi:  # rows = y, columns = x
            v = v.T
        z = np.where(np.isfinite(v), np.log10(v) if log else v, np.nan)
        fw.add_trace(go.Heatmap(x=ax_x.coords / ax_x.scale, y=ax_y.coords / ax_y.scale, z=z,
                                colorscale="Viridis", showscale=(k == 0),
                                colorbar=dict(title=("log10 " if log else "") + metric),
                                customdata=np.full(z.shape, k), hoverongaps=False),
                     row=k // cols + 1, col=k % cols + 1)
    fw.update_layout(height=320 * rows + 60, width=380 * cols + 120,
                     title=f"{d.path}: {metric} (grey/blank: failed or not finite); click a cell")
    fw.update_xaxes(title_text=ax_x.label)
    fw.update_yaxes(title_text=ax_y.label)
    out = W.Output()

    def on_click(trace, points, state):
        if not points.point_inds:
            return
        r, c = points.point_inds[0]
        k = fw.data.index(trace)
        index = [0] * len(d.axes)
        for i, cc in zip(others, panels[k][1]):
            index[i] = cc
        index[yi], index[xi] = r, c
        out.clear_output()
        with out:
            rep, fig = cell_report(path, tuple(index), diagram=diagram)
            for key, val in rep.items():
                print(f"{key}: {val}")
            if fig is not None:
                from IPython.display import Image, display

                buf = io.BytesIO()
                fig.savefig(buf, format="png", dpi=100)
                display(Image(buf.getvalue()))

    for tr in fw.data:
        tr.on_click(on_click)
    box = W.VBox([fw, out])
    box.on_click = on_click  # for tests and scripted use: on_click(trace, points, state)
    return box
