"""Heat maps of results files (gaitjax.plot), on synthetic results written with the store."""

import math
import struct
import zlib

import numpy as np
import pytest

from gaitjax.errors import UserError
from gaitjax.params import MetricSpec, ParamSet, ParamSpec
from gaitjax.plot import make_figure, panel_minima, plot_heatmaps
from gaitjax.sweep.spec import parse_spec
from gaitjax.store.sweep import open_store

PARAMS = ParamSet((
    ParamSpec("ellipse.symmetry", "symmetric", doc="left/right leg pairing",
              choices={"symmetric": 0.0, "antisymmetric": 1.0}),
    ParamSpec("ellipse.period", 0.5, unit="s", lo=0.05, hi=10.0, doc="gait period"),
    ParamSpec("ellipse.lag", 0.0, unit="rad", lo=0.0, hi=2 * math.pi, doc="phase lag",
              display=(math.pi, "pi rad")),
    ParamSpec("servo.kp", 5.0, unit="N m/rad", lo=0.0, doc="proportional gain"),
))


class FakeRegistry:
    def robots(self):
        return ["minitaur"]

    def gaits(self):
        return ["ellipse"]

    def param_set(self, robot, gait):
        return PARAMS


HEAD = 'name = "synthetic"\nrobot = "minitaur"\ngait = "ellipse"\n'
SYM = '[[axes]]\nparam = "ellipse.symmetry"\nvalues = ["symmetric", "antisymmetric"]\n'
# Non-uniform period spacing on purpose: cell edges must follow the coordinates.
PERIOD = '[[axes]]\nparam = "ellipse.period"\nvalues = [0.25, 0.3, 0.35, 0.45, 0.6, 0.8, 1.0]\n'
LAG = '[[axes]]\nparam = "ellipse.lag"\nlinspace = [0, "2pi", 9]\nendpoint = false\n'
METRICS = (MetricSpec("cot", "1", "electrical cost of transport"),
           MetricSpec("speed", "m/s", "forward speed", lower_is_better=False),
           MetricSpec("failed", "1", "the robot fell", kind="flag"))


def synthetic(path, text=HEAD + SYM + PERIOD + LAG, pending=10):
    """Write a results file with a CoT valley, failed cells, inf cells and pending cells.

    Returns (spec, cot, failed, done) as full grid arrays (what was written).
    """
    spec = parse_spec(text, FakeRegistry(), path="synthetic.toml")
    grids = np.meshgrid(*(a.values for a in spec.axes), indexing="ij")
    coords = dict(zip(spec.axis_names, grids))
    per = coords.get("ellipse.period", np.full(spec.shape, 0.5))
    lag = coords.get("ellipse.lag", np.zeros(spec.shape))
    sym = coords.get("ellipse.symmetry", np.zeros(spec.shape))
    cot = np.array(0.6 + 60 * (per - 0.35) ** 2 + 4 * (1 - np.cos(lag - 0.9 * math.pi))
                   + 0.7 * sym, dtype=np.float32)
    failed = (per >= 0.8) & (lag > math.pi)
    cot[failed] = 0.01  # a failed rollout's value must never be reported as the best
    no_progress = (per <= 0.25) & (lag < 0.6 * math.pi)
    cot[no_progress] = np.inf
    speed = (1.0 / cot).astype(np.float32)
    done = np.ones(spec.size, dtype=bool)
    if pending:
        done[-pending:] = False
    done = done.reshape(spec.shape)
    flat = np.flatnonzero(done.reshape(-1))
    with open_store(path, spec, METRICS, {"test": "1"}) as st:
        # Two chunks, like a real sweep.
        for part in np.array_split(flat, 2):
            st.write(part, {"cot": cot.reshape(-1)[part], "speed": speed.reshape(-1)[part],
                            "failed": failed.reshape(-1)[part]})
    return spec, cot, failed, done


def brute_force_best(spec, values, failed, done, panel_axis=0, lower=True):
    """(value, grid index) of the best valid cell of each panel along ``panel_axis``."""
    out = []
    for k in range(spec.shape[panel_axis]):
        sel = [slice(None)] * len(spec.shape)
        sel[panel_axis] = k
        v = values[tuple(sel)].astype(float)
        ok = np.isfinite(v) & ~failed[tuple(sel)] & done[tuple(sel)]
        j = np.argmin(np.where(ok, v, np.inf)) if lower else np.argmax(np.where(ok, v, -np.inf))
        sub = list(np.unravel_index(j, v.shape))
        sub.insert(panel_axis, k)
        out.append((float(v.reshape(-1)[j]), tuple(int(i) for i in sub)))
    return out


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    return w, h, data


def stars(fig):
    return [(ax, line) for ax in fig.axes for line in ax.get_lines()
            if line.get_gid() == "panel-min"]


def test_heatmap_png_and_minima(tmp_path):
    path = tmp_path / "synthetic.h5"
    spec, cot, failed, done = synthetic(path)
    out = plot_heatmaps(path, tmp_path / "cot.png")
    assert out == str(tmp_path / "cot.png")
    w, h, data = png_size(tmp_path / "cot.png")
    assert w > 800 and h > 400 and len(data) > 20_000
    assert len(zlib.compress(data)) > 10_000  # not a blank image

    minima = panel_minima(path)
    expect = brute_force_best(spec, cot, failed, done)
    assert [m.panel for m in minima] == [{"ellipse.symmetry": "symmetric"},
                                         {"ellipse.symmetry": "antisymmetric"}]
    for m, (value, index) in zip(minima, expect):
        assert m.index == index and m.value == pytest.approx(value) and m.lower_is_better
        assert m.value > 0.5  # not the planted 0.01 of a failed cell
        assert m.point["ellipse.period"] == spec.axes[1].values[index[1]]

    fig, fig_minima = make_figure(path)
    assert [m.index for m in fig_minima] == [m.index for m in minima]
    found = stars(fig)
    assert len(found) == 2
    for (ax, line), (_, index) in zip(found, expect):
        # star at the cell centre: period in s, lag in multiples of pi
        assert line.get_xdata()[0] == pytest.approx(spec.axes[1].values[index[1]])
        assert line.get_ydata()[0] == pytest.approx(spec.axes[2].values[index[2]] / math.pi)
        assert ax.get_xlabel() == "ellipse.period [s]"
        assert ax.get_title().startswith("ellipse.symmetry = ")
        per = spec.axes[1].values[index[1]]
        lag = spec.axes[2].values[index[2]] / math.pi
        assert f"min {cot[index]:.3g} at period {per:.3g} s, lag {lag:.3g} π rad" in ax.get_title()
    assert found[0][0].get_ylabel() == "ellipse.lag [π rad]"
    # Shared colour scale with a labelled colour bar; log since the values span > 20x.
    meshes = [c for ax, _ in found for c in ax.collections if c.get_cmap().name == "viridis"]
    assert len(meshes) == 2 and meshes[0].norm is meshes[1].norm
    assert type(meshes[0].norm).__name__ == "LogNorm"
    assert any(ax.get_ylabel() == "cot" for ax in fig.axes)  # the colour bar
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["failed (failed = 1)", "cot not finite (e.g. no forward progress)",
                      "not computed yet", "minimum of each panel"]


def test_cell_edges_follow_non_uniform_coordinates(tmp_path):
    path = tmp_path / "s.h5"
    synthetic(path)
    fig, _ = make_figure(path, log=False)
    ax = stars(fig)[0][0]
    mesh = next(c for c in ax.collections if c.get_cmap().name == "viridis")
    xs = np.unique(mesh.get_coordinates()[..., 0])
    np.testing.assert_allclose(xs, [0.225, 0.275, 0.325, 0.4, 0.525, 0.7, 0.9, 1.1])
    assert type(mesh.norm).__name__ == "Normalize"
    assert ax.get_xlim() == pytest.approx((0.225, 1.1))


def test_maximum_for_higher_is_better_and_explicit_axes(tmp_path):
    path = tmp_path / "s.h5"
    spec, cot, failed, done = synthetic(path)
    speed = (1.0 / cot).astype(np.float32)
    minima = panel_minima(path, metric="speed", x="lag", y="ellipse.period")
    expect = brute_force_best(spec, speed, failed, done, lower=False)
    assert [m.index for m in minima] == [i for _, i in expect]
    assert not minima[0].lower_is_better
    fig, _ = make_figure(path, metric="speed", x="lag", y="period")
    ax, line = stars(fig)[0]
    assert ax.get_xlabel() == "ellipse.lag [π rad]" and ax.get_ylabel() == "ellipse.period [s]"
    assert "max " in ax.get_title()
    # Panels over period, heat maps over symmetry (choice, as ticks) x lag.
    minima = panel_minima(path, x="symmetry", y="lag")
    assert len(minima) == 7 and set(minima[0].panel) == {"ellipse.period"}
    expect = brute_force_best(spec, cot, failed, done, panel_axis=1)
    assert [m.index for m in minima if m.index] == [i for v, i in expect if math.isfinite(v)]
    fig, _ = make_figure(path, x="symmetry", y="lag")
    ax = stars(fig)[-1][0]  # bottom row: shows its tick labels
    assert [t.get_text() for t in ax.get_xticklabels()] == ["symmetric", "antisymmetric"]
    plot_heatmaps(path, tmp_path / "grid.png", x="symmetry", y="lag")


def test_one_axis_gives_a_line_plot(tmp_path):
    path = tmp_path / "line.h5"
    spec, cot, failed, done = synthetic(path, HEAD + PERIOD, pending=1)
    fig, minima = make_figure(path)
    assert len(minima) == 1 and minima[0].panel == {}
    i = int(np.argmin(np.where(np.isfinite(cot) & ~failed & done, cot, np.inf)))
    assert minima[0].index == (i,)
    ax, star = stars(fig)[0]
    assert star.get_xdata()[0] == spec.axes[0].values[i]
    assert star.get_ydata()[0] == pytest.approx(cot[i])
    # The pending rollout and the failed/inf ones are marked in a strip below the plot.
    strip = fig.axes[1]
    assert strip.get_xlabel() == "ellipse.period [s]"
    marks = {tuple(line.get_xdata()) for line in strip.get_lines()}
    want_failed = tuple(spec.axes[0].values[failed & done])
    want_inf = tuple(spec.axes[0].values[~np.isfinite(cot) & ~failed & done])
    want_pending = tuple(spec.axes[0].values[~done])
    assert marks == {t for t in (want_failed, want_inf, want_pending) if t}
    assert marks == {(0.25,), (1.0,)}
    plot_heatmaps(path, tmp_path / "line.png")
    # Two axes with one numeric: one line per symmetry value.
    path2 = tmp_path / "lines.h5"
    synthetic(path2, HEAD + SYM + PERIOD, pending=3)
    fig, minima = make_figure(path2)
    assert len(minima) == 2 and len(stars(fig)) == 2
    plot_heatmaps(path2, tmp_path / "lines.png")
    # Only a choice axis: bars.
    path3 = tmp_path / "bars.h5"
    synthetic(path3, HEAD + SYM, pending=0)
    fig, minima = make_figure(path3)
    assert minima[0].point == {"ellipse.symmetry": "symmetric"}
    assert len(fig.axes[0].patches) == 2
    plot_heatmaps(path3, tmp_path / "bars.png")


def test_mistakes(tmp_path):
    path = tmp_path / "s.h5"
    synthetic(path)
    with pytest.raises(UserError, match=r"unknown metric 'energy' \(valid: cot, speed, failed\)"):
        plot_heatmaps(path, tmp_path / "x.png", metric="energy")
    with pytest.raises(UserError, match="unknown axis 'kp'"):
        plot_heatmaps(path, tmp_path / "x.png", x="kp")
    with pytest.raises(UserError, match="same axis"):
        plot_heatmaps(path, tmp_path / "x.png", x="lag", y="ellipse.lag")
    with pytest.raises(UserError, match="cannot write plot"):
        plot_heatmaps(path, tmp_path / "no" / "x.png")
    with pytest.raises(UserError, match="results file not found"):
        plot_heatmaps(tmp_path / "missing.h5", tmp_path / "x.png")
    empty = tmp_path / "empty.h5"
    synthetic(empty, HEAD, pending=0)
    with pytest.raises(UserError, match="nothing to plot"):
        plot_heatmaps(empty, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_the_panels_model_cuts_the_grid_as_the_file_holds_it(tmp_path):
    """gaitjax.store.panels (shared by plot, interactive and analysis): two numeric axes span a
    panel, the choice axis gives the panels, each panel's cells and categories are the file's."""
    from gaitjax.store.panels import (CAT_FAILED, CAT_NONFINITE, CAT_OK, CAT_PENDING,
                                      choose_axes, load_results, panels_of)

    path = tmp_path / "s.h5"
    spec, cot, failed, done = synthetic(path)
    d = load_results(path, "cot")
    xi, yi, others = choose_axes(d, None, None)
    assert (d.axes[xi].name, d.axes[yi].name) == ("ellipse.period", "ellipse.lag")
    assert [a.name for a in (d.axes[i] for i in others)] == ["ellipse.symmetry"]
    panels = panels_of(d, others)
    assert [c for c, _ in panels] == [{"ellipse.symmetry": "symmetric"},
                                      {"ellipse.symmetry": "antisymmetric"}]
    for k, (_, combo) in enumerate(panels):
        v, cat = d.panel(others, combo)
        assert v.shape == (7, 9)
        ok = done[k] & ~failed[k] & np.isfinite(cot[k])
        np.testing.assert_array_equal(cat == CAT_OK, ok)
        np.testing.assert_array_equal(v[ok], cot[k][ok])
        np.testing.assert_array_equal(cat == CAT_PENDING, ~done[k])
        np.testing.assert_array_equal(cat == CAT_FAILED, failed[k] & done[k])
        assert (cat[done[k] & ~failed[k] & ~np.isfinite(cot[k])] == CAT_NONFINITE).all()


def test_minimum_figure_colours_the_landscape_near_the_least_value():
    from gaitjax.plot import NEAR_MIN_SPAN, near_minimum_norm

    # a flat sweet spot beside failures' decades: the colour range stops at NEAR_MIN_SPAN x least
    vals = np.array([0.85, 0.9, 1.2, 7.0, 5e3, 1e8])
    norm, clipped = near_minimum_norm(vals)
    assert clipped and norm.vmin == 0.85 and norm.vmax == NEAR_MIN_SPAN * 0.85
    assert norm(0.9) < norm(1.2) < 1.0 <= norm(7.0)
    # a narrow range is shown whole, a range through zero too
    norm, clipped = near_minimum_norm(np.array([1.0, 1.5, 2.0]))
    assert not clipped and (norm.vmin, norm.vmax) == (1.0, 2.0)
    norm, clipped = near_minimum_norm(np.array([-1.0, 0.0, 40.0]))
    assert not clipped and (norm.vmin, norm.vmax) == (-1.0, 40.0)
    assert near_minimum_norm(np.array([])) == (None, False)


def test_line_plot_rings_the_points_below_the_survival_threshold(tmp_path):
    """A replicated 1-D file: the cell with 1 of 4 survivors keeps its survivor's mean on the
    line, drawn as a ring (a heat map hatches it), is never the starred best although its mean
    is the lowest, and the legend says what the ring means; with a threshold under its survival
    it is an ordinary point."""
    spec = parse_spec(HEAD + PERIOD + "[replicates]\nn = 4\n", FakeRegistry(), path="r.toml")
    per = np.repeat(spec.axes[0].values[:, None], 4, axis=1)
    cot = (1.0 + (per - 0.45) ** 2 + 0.01 * np.arange(4)[None]).astype(np.float32)
    failed = np.zeros(spec.run_shape, bool)
    failed[2, :3] = True  # 0.35 s: one survivor
    cot[2, 3] = 0.5  # ... and the lowest mean of all
    path = tmp_path / "rep_line.h5"
    with open_store(path, spec, METRICS, {"test": "1"}) as st:
        st.write(np.arange(cot.size), {"cot": cot.reshape(-1), "speed": (1.0 / cot).reshape(-1),
                                        "failed": failed.reshape(-1)})
    fig, minima = make_figure(path)
    rings = [ln for ln in fig.axes[0].get_lines() if ln.get_gid() == "low-survival"]
    assert [tuple(ln.get_xdata()) for ln in rings] == [(0.35,)]
    assert rings[0].get_ydata()[0] == pytest.approx(0.5)
    assert minima[0].point["ellipse.period"] == pytest.approx(0.45)
    _, star = stars(fig)[0]
    assert star.get_xdata()[0] == pytest.approx(0.45)
    labels = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    assert any(t.startswith("survival < 50%") for t in labels)
    fig, _ = make_figure(path, min_survival=0.2)
    assert not [ln for ln in fig.axes[0].get_lines() if ln.get_gid() == "low-survival"]
