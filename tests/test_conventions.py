"""Results files that follow the conventions (CF globals, UDUNITS-2 units, files xarray opens
without options), the low-cost regions through scipy and the printed tables through tabulate.

No physics runs here: the files are made by the store's own writers from real specs of the
registry (the files the commands write are checked the same way by ``assert_every_group_opens``
in test_cli, test_optimize and the study tests).
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings, strategies as st

from conftest import assert_every_group_opens, assert_udunits
from gaitjax.errors import UserError
from gaitjax.params import ParamSpec
from gaitjax.registry import REGISTRY, metrics_for
from gaitjax.store.netcdf import CONVENTIONS

REPO = Path(__file__).resolve().parents[1]
QUAD3 = str(REPO / "models" / "examples" / "quad3.toml")


# ----------------------------------------------------------------------------------------------
# Units


def _pairs():
    """Every (robot, gait, ParamSet) of the registry that fits, the example description robot
    included, and the pairs that do not fit."""
    fits, misfits = [], []
    for robot in [*REGISTRY.robots(), QUAD3]:
        for gait in REGISTRY.gaits():
            try:
                fits.append((robot, gait, REGISTRY.param_set(robot, gait)))
            except UserError:
                misfits.append((robot, gait))
    return fits, misfits


def test_every_parameter_and_metric_unit_is_a_udunits_unit():
    fits, _ = _pairs()
    # every robot and every gait is covered by at least one pair
    assert {r for r, _, _ in fits} == {*REGISTRY.robots(), QUAD3}
    assert {g for _, g, _ in fits} == set(REGISTRY.gaits())
    n = 0
    for robot, gait, ps in fits:
        for s in ps.specs:
            assert_udunits(s.unit, f"{robot} / {gait}: parameter {s.name}")
            if s.display is not None:  # the unit a plot shows the values in
                assert_udunits(s.display[1], f"{robot} / {gait}: display of {s.name}")
            n += 1
    for robot in {r for r, _, _ in fits}:
        for m in metrics_for(robot):
            assert_udunits(m.unit, f"{robot}: metric {m.name}")
            n += 1
    assert n > 100


def test_multiples_of_the_leg_length_are_pure_numbers_that_say_so():
    ps = REGISTRY.param_set("minitaur", "ellipse")
    for name in ("ellipse.a", "ellipse.b"):
        assert ps[name].unit == "1" and "in leg lengths" in ps[name].doc


def test_the_study_traces_have_udunits_units():
    from gaitjax.studies.biped import TRACE_LAYOUT

    for k, (_, units, _) in TRACE_LAYOUT.items():
        if units is not None:
            assert_udunits(units, f"biped trace {k}")


@pytest.mark.parametrize("bad", ["leg length", "N m/step", "ticks", ""])
def test_the_check_refuses_what_udunits_does_not_know(bad):
    with pytest.raises(AssertionError):
        assert_udunits(bad, "x")


# ----------------------------------------------------------------------------------------------
# Files: a sweep, an optimisation and a refinement of tiny specs

HEAD = """
name = "conv"
robot = "minitaur"
gait = "ellipse"
duration = 0.5
settle = 0.1
[[axes]]
param = "ellipse.a"
values = [0.2, 0.3]
[[axes]]
param = "ellipse.symmetry"
values = ["antisymmetric", "symmetric"]
"""
FREE = """
[[free]]
param = "ellipse.period"
low = 0.25
high = 0.6
init = 0.33
[[free]]
param = "ellipse.lag"
low = "0.5pi"
high = "1.5pi"
init = "pi"
[optimize]
max_evals = 6
"""
VERSIONS = {"gaitjax": "0.1.0", "jax": "0.10.2", "mujoco-mjx": "3.17.0"}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from gaitjax.optimize import outer_points
    from gaitjax.refine import RefineResult
    from gaitjax.store.optimization import PointResult, open_optimization, write_best
    from gaitjax.store.refine import write_refine
    from gaitjax.store.sweep import open_store
    from gaitjax.sweep.spec import parse_spec

    d = tmp_path_factory.mktemp("conv")
    spec = parse_spec(HEAD, REGISTRY, path="conv.toml")
    metrics = metrics_for("minitaur")
    with open_store(str(d / "sweep.h5"), spec, metrics, VERSIONS) as s:
        s.write(np.arange(spec.size), {m.name: np.zeros(spec.size) for m in metrics})
        s.finish()
    ospec = parse_spec(HEAD + FREE, REGISTRY, path="opt.toml")
    points = outer_points(ospec)
    f = open_optimization(str(d / "opt.h5"), ospec, points, 6, VERSIONS, overwrite=False)
    with f:
        write_best(f, 0, PointResult(0, points[0][0], np.array([0.3, 3.0]), 1.5, 6, 1, ("maxfevals",)))
    n, steps = 2, 2
    r = RefineResult(points[0][0], np.zeros((steps + 1, n)), np.ones(steps + 1), np.zeros(steps + 1),
                     np.zeros((steps + 1, n)), np.zeros((steps + 1, n)), np.full(steps + 1, 2.0),
                     np.full(steps + 1, 0.02), np.zeros(n), np.full(n, 1e-3), np.ones(steps, bool))
    write_refine(str(d / "refine.h5"), {"spec": ospec.text, "metric": "cot", "steps": steps,
                                        "versions": VERSIONS}, list(ospec.free_names), [r])
    return {"sweep": d / "sweep.h5", "optimize": d / "opt.h5", "refine": d / "refine.h5"}


@pytest.mark.parametrize("kind", ["sweep", "optimize", "refine"])
def test_every_file_carries_the_cf_globals(files, kind):
    with xr.open_dataset(files[kind]) as ds:
        a = ds.attrs
    assert a["Conventions"] == CONVENTIONS == "CF-1.10"
    assert a["title"].startswith(f"gaitjax {'optimisation' if kind == 'optimize' else kind}")
    assert a["source"] == "gaitjax 0.1.0 (JAX 0.10.2, MuJoCo MJX 3.17.0)"
    assert "created" in a["history"]


@pytest.mark.parametrize("kind", ["sweep", "optimize", "refine"])
def test_every_file_opens_without_options(files, kind):
    """xr.open_dataset and xr.open_datatree with no engine: xarray finds h5netcdf by itself (the
    one installed engine that reads netCDF-4; netCDF4, where installed, reads them as well)."""
    from xarray.backends.plugins import guess_engine

    groups = assert_every_group_opens(files[kind])
    if importlib.util.find_spec("netCDF4") is None:
        assert guess_engine(str(files[kind])) == "h5netcdf"
    with xr.open_datatree(files[kind]) as tree:
        for node in tree.subtree:
            assert not [d for d in node.dims if str(d).startswith("phony_dim")], node.path
    assert len(groups) >= 1


def test_sweep_axes_are_cf_coordinates_with_units_and_long_names(files):
    with xr.open_dataset(files["sweep"]) as ds:
        a = ds["ellipse.a"]
        assert a.dims == ("ellipse.a",) and a.attrs["units"] == "1"
        assert "in leg lengths" in a.attrs["long_name"]
        assert ds["cot"].dims == ("ellipse.a", "ellipse.symmetry")
        assert list(ds["ellipse.symmetry"].values) == ["antisymmetric", "symmetric"]


def test_optimisation_file_names_its_dimensions_and_sample_parameters(files):
    with xr.open_datatree(files["optimize"]) as t:
        x = t["archive"].dataset["x"]
        assert x.dims == ("row", "free")
        assert list(x["free"].values) == ["ellipse.period", "ellipse.lag"]
        assert t["history"].dataset["mean"].dims == ("row", "free")
        best = t["best"].dataset
        assert best["x"].dims == ("point", "free") and list(best["free"].values) == ["ellipse.period",
                                                                                      "ellipse.lag"]
        np.testing.assert_allclose(best["x"].sel(free="ellipse.lag").values[0], 3.0)
        assert t["best/metrics"].dataset["speed"].attrs["units"] == "m/s"
        pts = t["points"].dataset
        assert pts["ellipse.a"].dims == ("point",) and pts["ellipse.a"].attrs["units"] == "1"


def test_refinement_file_names_its_free_parameters(files):
    with xr.open_datatree(files["refine"]) as t:
        g = t["point_000"].dataset
        assert g["x"].dims == ("row", "free") and g["taken"].dims == ("step",)
        assert list(g["free"].values) == ["ellipse.period", "ellipse.lag"]


# ----------------------------------------------------------------------------------------------
# Regions through scipy.ndimage.label


def _oracle(mask, wrap_y):
    """Components by repeated merging of neighbour labels (a plain reference, not fast)."""
    nx, ny = mask.shape
    lab = np.where(mask, np.arange(mask.size).reshape(mask.shape), -1)
    changed = True
    while changed:
        changed = False
        for i in range(nx):
            for j in range(ny):
                if lab[i, j] < 0:
                    continue
                for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                    if wrap_y:
                        b %= ny
                    if 0 <= a < nx and 0 <= b < ny and lab[a, b] >= 0 and lab[a, b] < lab[i, j]:
                        lab[i, j] = lab[a, b]
                        changed = True
    return [lab == v for v in sorted(set(lab[lab >= 0].tolist()))]


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 7).flatmap(lambda nx: st.integers(1, 7).flatmap(
    lambda ny: st.lists(st.booleans(), min_size=nx * ny, max_size=nx * ny).map(
        lambda v: np.array(v, bool).reshape(nx, ny)))), st.booleans())
def test_connected_regions_match_a_plain_reference(mask, wrap_y):
    from gaitjax.analysis import connected_regions

    got, want = connected_regions(mask, wrap_y=wrap_y), _oracle(mask, wrap_y)
    assert len(got) == len(want)
    for g, w in zip(got, want):  # the same components in the order of their first cell
        np.testing.assert_array_equal(g, w)


def test_a_region_wrapping_the_seam_on_several_rows_is_one():
    from gaitjax.analysis import connected_regions

    m = np.zeros((5, 6), bool)
    m[0, 0] = m[1, 5] = m[1, 0] = m[2, 5] = True  # a zigzag across the seam
    m[4, 3] = True
    comps = connected_regions(m, wrap_y=True)
    assert [int(c.sum()) for c in comps] == [4, 1]
    assert len(connected_regions(m, wrap_y=False)) == 3
    assert connected_regions(np.zeros((3, 3), bool)) == []


# ----------------------------------------------------------------------------------------------
# Tables through tabulate


def test_params_table_aligns_every_column_whatever_the_name_length():
    from gaitjax.tables import params_table

    specs = [ParamSpec("g.a_parameter_with_a_long_name", 1.5, "N m/(rad s)", 0.0, 2.0, "long"),
             ParamSpec("g.b", "left", "1", doc="a choice", choices={"left": 0.0, "right": 1.0}),
             ParamSpec("g.c", 0.0, "s", 0.0, None, "half-bounded")]
    lines = params_table(specs).splitlines()
    assert len(lines) == 3 and all(line.startswith("  g.") and line == line.rstrip() for line in lines)
    cols = {line.index("default") for line in lines}
    assert len(cols) == 1  # the second column starts at the same offset on every line
    assert "default 1.5" in lines[0] and "N m/(rad s)" in lines[0] and "[0, 2]" in lines[0]
    assert "one of left, right" in lines[1] and "[0, inf]" in lines[2]


def test_regions_table_has_a_header_and_a_row_per_region():
    from gaitjax.analysis import Region
    from gaitjax.tables import regions_table

    regions = [Region({"ellipse.symmetry": "antisymmetric"}, 12, 0.51234,
                      {"ellipse.symmetry": "antisymmetric", "ellipse.period": 0.3, "ellipse.lag": math.pi},
                      "trot"),
               Region({"ellipse.symmetry": "symmetric"}, 3, 1.5, {"ellipse.symmetry": "symmetric",
                                                                  "ellipse.period": 0.45,
                                                                  "ellipse.lag": 0.0}, "")]
    lines = regions_table(regions, "cot").splitlines()
    assert lines[0].split() == ["panel", "cot", "at", "cells", "gait"]
    assert set(lines[1].replace(" ", "")) == {"-"}
    assert lines[2].split()[:2] == ["ellipse.symmetry=antisymmetric", "0.5123"]
    assert "ellipse.period=0.3, ellipse.lag=3.142" in lines[2] and lines[2].split()[-2:] == ["12", "trot"]
    assert lines[3].split()[-1] == "3"  # no gait: an empty last cell, no trailing blanks
    c = lines[0].index("cells")  # the columns line up under their headers
    assert lines[2][c:c + 2] == "12" and lines[3][c] == "3"


def test_summary_table_keeps_the_json_values():
    from gaitjax.tables import summary_table

    text = summary_table({"static/flat": {"success": 3, "walk_speed": 0.025123456},
                          "mpg/slope": {"success": 0, "walk_speed": float("nan")}}, first="gait/terrain")
    lines = text.splitlines()
    assert lines[0].split() == ["gait/terrain", "success", "walk_speed"]
    assert lines[2].split() == ["static/flat", "3", "0.0251"]
    assert lines[3].split() == ["mpg/slope", "0", "NaN"]
