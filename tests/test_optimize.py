"""`gaitjax optimize`: spec validation, the CLI end to end, the archive, resume by replay.

Physics runs through the session's shared evaluator shape (2 s horizon, batch 8), so these
tests add no compile of their own.
"""

import shutil

import h5py
import numpy as np
import pytest

from conftest import DURATION, SETTLE, assert_every_group_opens
from gaitjax.cli import main
from gaitjax.errors import UserError
from gaitjax.registry import REGISTRY
from gaitjax.sweep.spec import parse_spec

HEAD = f"""
name = "opt-test"
robot = "minitaur"
gait = "ellipse"
duration = {DURATION}
settle = {SETTLE}
seed = 3
[fixed]
ellipse.a = 0.3
ellipse.b = 0.2
[[axes]]
param = "ellipse.symmetry"
values = ["antisymmetric"]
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
"""


def spec_text(optimize="method = \"cmaes\"\nmax_evals = 12\n", free=FREE, head=HEAD):
    return head + free + "[optimize]\n" + optimize


def test_optimisation_spec_parses_with_defaults():
    s = parse_spec(spec_text(), REGISTRY, path="o.toml")
    assert s.is_optimization and s.free_names == ("ellipse.period", "ellipse.lag")
    assert s.free[1].low == pytest.approx(0.5 * np.pi) and s.free[1].init == pytest.approx(np.pi)
    assert s.optimize.max_evals == 12 and s.optimize.metric == "cot" and s.optimize.sigma0 == 0.25
    # the free ranges and optimiser settings are part of the content hash
    other = parse_spec(spec_text(optimize="max_evals = 13\n"), REGISTRY, path="o.toml")
    assert other.content_hash() != s.content_hash()
    # a plain sweep spec keeps the keys (and hash) it always had
    plain = parse_spec(HEAD, REGISTRY, path="s.toml")
    assert "free" not in plain.content() and not plain.is_optimization


@pytest.mark.parametrize("free, optimize, words", [
    (FREE.replace("high = 0.6", "high = 0.2"), "", "low (0.25) must be less than high"),
    (FREE.replace("init = 0.33", "init = 0.9"), "", "outside [low, high]"),
    (FREE + '[[free]]\nparam = "ellipse.symmetry"\nlow = 0\nhigh = 1\n', "", "is a choice parameter"),
    (FREE + '[[free]]\nparam = "ellipse.kind"\nlow = 0\nhigh = 1\n', "", "unknown parameter"),
    (FREE + '[[free]]\nparam = "ellipse.a"\nlow = 0.1\nhigh = 0.4\n', "", "both fixed and free"),
    (FREE.replace('param = "ellipse.lag"', 'param = "ellipse.lagg"'), "", "unknown parameter 'ellipse.lagg'"),
    (FREE.replace("low = 0.25\n", ""), "", "missing 'low'"),
    (FREE, 'metric = "speedd"\n', "unknown metric 'speedd'"),
    (FREE, 'method = "adam"\n', "unknown method 'adam'"),
    (FREE, "sigma0 = 0\n", "'sigma0' must be a number > 0"),
    (FREE, "popsize = 1\n", "'popsize' must be 0"),
    (FREE, "max_evals = 0\n", "'max_evals' must be an integer > 0"),
    (FREE, "tolx = 1\n", "unknown key 'tolx'"),
    (FREE, "instances = 0\n", "'instances' must be an integer > 0"),
    (FREE, "max_evals = 10\ninstances = 11\n", "'instances' (11) exceeds 'max_evals' (10)"),
    ("", "max_evals = 5\n", "needs at least one [[free]]"),
])
def test_bad_optimisation_specs_are_refused_in_one_line(free, optimize, words):
    with pytest.raises(UserError) as e:
        parse_spec(spec_text(optimize=optimize, free=free), REGISTRY, path="o.toml")
    msg = str(e.value)
    assert words in msg and "\n" not in msg and msg.startswith("o.toml: ")


def test_sweep_and_optimize_refuse_each_others_specs(tmp_path, capsys):
    opt = tmp_path / "o.toml"
    opt.write_text(spec_text())
    plain = tmp_path / "s.toml"
    plain.write_text(HEAD)
    assert main(["sweep", str(opt), "-o", str(tmp_path / "x.h5")]) == 2
    assert "run it with 'gaitjax optimize'" in capsys.readouterr().err
    assert main(["optimize", str(plain), "-o", str(tmp_path / "y.h5")]) == 2
    assert "no [[free]] parameters" in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists() and not (tmp_path / "y.h5").exists()


@pytest.fixture(scope="module")
def optimised(tmp_path_factory):
    """One CMA-ES run of 18 rollouts (3 generations of 6), written by the CLI."""
    d = tmp_path_factory.mktemp("opt")
    spec = d / "o.toml"
    spec.write_text(spec_text(optimize="max_evals = 18\n"))
    out = d / "o.h5"
    assert main(["optimize", str(spec), "-o", str(out), "-q", "--plot", str(d / "o.png")]) == 0
    return spec, out


def test_archive_keeps_every_sample_with_its_metrics(optimised):
    from gaitjax.optimize import load_optimization

    _, out = optimised
    d = load_optimization(str(out))
    assert d.complete and len(d.cost) == 18
    assert set(d.generation.tolist()) == {0, 1, 2}
    # the samples respect the box, costs are the stored CoT (inf where the gait failed), no NaN
    lo, hi = d.low, d.high
    assert np.all(d.x >= lo) and np.all(d.x <= hi)
    assert not np.isnan(d.cost).any()
    cot = d.metrics["cot"]
    fin = np.isfinite(cot)
    np.testing.assert_array_equal(d.cost[fin], cot[fin])
    assert np.all(np.isinf(d.cost[d.metrics["failed"] == 1]))
    # the samples differ (the search moves) and the best is the archive's minimum
    assert len(np.unique(d.x[:, 0])) == 18
    assert fin.any(), "a trot-like region should contain finite-CoT gaits"
    i = int(np.argmin(d.cost))
    np.testing.assert_allclose(d.best_x[0], d.x[i])
    assert d.best_cost[0] == d.cost[i]
    # one history row per generation, best_so_far never increases
    h = d.history
    assert len(h["evals"]) == 3 and np.all(np.diff(h["best_so_far"]) <= 0)
    assert h["evals"][-1] == 18


def test_the_optimisation_file_is_netcdf_in_every_group(optimised):
    import xarray as xr

    _, out = optimised
    groups = assert_every_group_opens(out)
    assert {"archive", "archive/metrics", "history", "best", "points"} <= set(groups)
    with xr.open_dataset(out, group="archive", engine="h5netcdf") as a:
        assert a["x"].dims == ("row", "free")
        assert list(a["free"].values) == ["ellipse.period", "ellipse.lag"]
    with xr.open_dataset(out, group="best", engine="h5netcdf") as b:
        assert b["x"].dims == ("point", "free") and b.sizes["point"] == 1


def test_resume_replays_the_stored_generations_bit_identically(optimised, tmp_path, capsys):
    """A run stopped after its first generation (as a kill leaves it: rows after it not marked
    done, no best, not complete) is finished by the same command, simulating only what is
    missing, with the very numbers of the uninterrupted run."""
    spec, out = optimised
    part = tmp_path / "part.h5"
    shutil.copy(out, part)
    with h5py.File(part, "r+") as f:
        done = f["archive/done"][:]
        rows = np.flatnonzero(done)
        done[rows[6:]] = 0
        f["archive/done"][:] = done
        f["history/done"][:] = 0
        f["best/done"][:] = 0
        f.attrs["complete"] = np.int8(0)
    assert main(["optimize", str(spec), "-o", str(part), "-q"]) == 0
    err = capsys.readouterr().err
    assert "12 rollouts simulated, 6 replayed from the file" in err
    with h5py.File(out, "r") as a, h5py.File(part, "r") as b:
        for k in ("x", "cost", "generation", "done"):
            np.testing.assert_array_equal(a["archive"][k][:], b["archive"][k][:])
        np.testing.assert_array_equal(a["best/x"][:], b["best/x"][:])
        assert int(b.attrs["complete"]) == 1
    # a finished file is left alone
    assert main(["optimize", str(spec), "-o", str(part), "-q"]) == 0
    assert "already complete" in capsys.readouterr().err


def test_stop_after_pauses_a_run_that_the_same_command_finishes(optimised, tmp_path, capsys):
    """--stop-after 0 pauses after the first generation (exit 75, rows stored, no best, not
    complete); the same command without it goes on to the uninterrupted run's very numbers."""
    from gaitjax.cli import EXIT_PAUSED

    spec, out = optimised
    part = tmp_path / "paused.h5"
    assert main(["optimize", str(spec), "-o", str(part), "-q", "--stop-after", "0"]) == EXIT_PAUSED
    assert "paused after 0 s (--stop-after)" in capsys.readouterr().err
    with h5py.File(part, "r") as f:
        assert int(f.attrs["complete"]) == 0 and not f["best/done"][:].any()
        assert int(f["archive/done"][:].sum()) == 6  # CMA-ES's first generation of 6
    assert main(["optimize", str(spec), "-o", str(part), "-q"]) == 0
    assert "12 rollouts simulated, 6 replayed from the file" in capsys.readouterr().err
    with h5py.File(out, "r") as a, h5py.File(part, "r") as b:
        for k in ("x", "cost", "generation", "done"):
            np.testing.assert_array_equal(a["archive"][k][:], b["archive"][k][:])
        np.testing.assert_array_equal(a["best/x"][:], b["best/x"][:])
        assert int(b.attrs["complete"]) == 1
    # a negative limit is a user mistake: one line, status 2
    with pytest.raises(SystemExit) as e:
        main(["optimize", str(spec), "-o", str(part), "--stop-after", "-1"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--stop-after: must be a number >= 0" in err[0]


def test_independent_runs_of_a_point_share_each_batch_and_resume(tmp_path, capsys):
    """instances = 2: two CMA-ES runs of the point, their populations one batch a round (the
    rows interleave run by run), the point's budget split, one history row per generation
    with the point's rollouts; stopped inside a round, the resume reproduces the whole file."""
    from gaitjax.optimize import load_optimization

    spec = tmp_path / "two.toml"
    spec.write_text(spec_text(optimize="max_evals = 16\npopsize = 4\ninstances = 2\n"))
    out = tmp_path / "two.h5"
    assert main(["optimize", str(spec), "-o", str(out), "-q"]) == 0
    err = capsys.readouterr().err
    assert "16 rollouts simulated" in err
    d = load_optimization(str(out))
    assert d.complete and len(d.cost) == 16
    np.testing.assert_array_equal(d.instance, np.repeat([0, 1, 0, 1], 4))
    np.testing.assert_array_equal(d.generation, np.repeat([0, 0, 1, 1], 4))
    # the runs have their own seeds: their first populations differ, both start at init
    first = [d.x[(d.instance == i) & (d.generation == 0)] for i in (0, 1)]
    assert not np.allclose(first[0], first[1])
    h = d.history
    np.testing.assert_array_equal(h["instance"], [0, 1, 0, 1])
    np.testing.assert_array_equal(h["evals"], [4, 8, 12, 16])
    assert np.all(np.diff(h["best_so_far"]) <= 0)
    assert h["best_so_far"][-1] == np.min(d.cost) == d.best_cost[0]
    # a kill inside the second round: the first run's rows of it stored, the second's not
    part = tmp_path / "part.h5"
    shutil.copy(out, part)
    with h5py.File(part, "r+") as f:
        done = f["archive/done"][:]
        done[np.flatnonzero(done)[12:]] = 0
        f["archive/done"][:] = done
        f["history/done"][:] = 0
        f["best/done"][:] = 0
        f.attrs["complete"] = np.int8(0)
    assert main(["optimize", str(spec), "-o", str(part), "-q"]) == 0
    assert "4 rollouts simulated, 12 replayed from the file" in capsys.readouterr().err
    with h5py.File(out, "r") as a, h5py.File(part, "r") as b:
        for k in ("x", "cost", "generation", "instance", "done"):
            np.testing.assert_array_equal(a["archive"][k][:], b["archive"][k][:])
        for k in ("evals", "instance", "best_so_far"):
            np.testing.assert_array_equal(a["history"][k][:], b["history"][k][:])


def test_a_changed_spec_is_refused_naming_the_difference(optimised, tmp_path, capsys):
    spec, out = optimised
    edited = tmp_path / "e.toml"
    edited.write_text(spec.read_text().replace("max_evals = 18", "max_evals = 30"))
    assert main(["optimize", str(edited), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "different spec" in err and "optimize" in err


def test_info_and_plot_of_an_optimisation_file(optimised, tmp_path, capsys):
    _, out = optimised
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "cmaes minimising cot" in text and "18 rollouts" in text
    png = tmp_path / "s.png"
    assert main(["plot", str(out), "-o", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_samples_over_a_heat_map_and_the_comparison(optimised, tmp_path, capsys):
    """The overlay draws the samples on the grid's panel and says whether the optimiser
    reached the grid's best cell."""
    from gaitjax.optimize import compare_with_grid
    from gaitjax.plot import make_samples_figure

    spec, out = optimised
    grid_spec = tmp_path / "g.toml"
    grid_spec.write_text(HEAD + """
[[axes]]
param = "ellipse.period"
linspace = [0.25, 0.6, 3]
[[axes]]
param = "ellipse.lag"
linspace = ["0.5pi", "1.5pi", 3]
""")
    grid = tmp_path / "g.h5"
    assert main(["sweep", str(grid_spec), "-o", str(grid), "-q"]) == 0
    with h5py.File(grid) as g, h5py.File(out) as o:
        cot = g["cot"][:]
        costs = o["archive/cost"][:][o["archive/done"][:] == 1]
    best = np.min(np.where(np.isfinite(cot), cot, np.inf))
    lines = compare_with_grid(str(out), str(grid))
    assert len(lines) == 1 and "over 9 cells" in lines[0]
    hit = np.flatnonzero(costs <= best)
    if hit.size:
        assert f"reached the grid's best after {hit[0] + 1} rollouts" in lines[0]
    else:
        assert "did not reach the grid's best" in lines[0]
    fig = make_samples_figure(str(out), heatmap=str(grid))
    n = sum(len(c.get_offsets()) for a in fig.axes for c in a.collections if c.get_gid() == "samples")
    assert n == int(np.isfinite(costs).sum())
    assert any(l.get_gid() == "panel-min" for a in fig.axes for l in a.lines)
    assert main(["plot", str(out), "--heatmap", str(grid), "-o", str(tmp_path / "o.png")]) == 0
    assert "grid best cot" in capsys.readouterr().out


def test_nelder_mead_through_the_cli(tmp_path, capsys):
    spec = tmp_path / "nm.toml"
    spec.write_text(spec_text(optimize="max_evals = 10\nsigma0 = 0.1\n"))
    out = tmp_path / "nm.h5"
    assert main(["optimize", str(spec), "-o", str(out), "-q", "--method", "nelder-mead"]) == 0
    from gaitjax.optimize import load_optimization

    d = load_optimization(str(out))
    assert d.method == "nelder-mead" and len(d.cost) >= 10
    # the initial simplex: x0 and x0 + 0.1 * range along each axis
    np.testing.assert_allclose(d.x[0], [0.33, np.pi])
    np.testing.assert_allclose(d.x[1], [0.33 + 0.1 * 0.35, np.pi], rtol=1e-6)
    np.testing.assert_allclose(d.x[2], [0.33, np.pi + 0.1 * np.pi], rtol=1e-6)


def test_gradient_refinement_is_consistent_with_the_rollout(optimised, evaluator, tmp_path, capsys):
    """The forward-mode cost equals the batched rollout's for the same keys; a taken step moves
    against the mean gradient (box-normalised), inside the box; the noise is reported."""
    from gaitjax.refine import GradEvaluator
    from gaitjax.rollout import rollout_keys

    x0 = np.array([0.3, np.pi])
    base = {"ellipse.a": 0.3, "ellipse.b": 0.2, "ellipse.symmetry": 1.0}
    gev = GradEvaluator(evaluator, base, ["ellipse.period", "ellipse.lag"], "cot")
    keys = rollout_keys(0, np.arange(2))
    c, jac = gev(np.repeat(x0[None], 2, axis=0), keys)
    flat = {k: np.full(8, v, np.float32) for k, v in base.items()}
    flat["ellipse.period"] = np.full(8, 0.3, np.float32)
    flat["ellipse.lag"] = np.full(8, np.pi, np.float32)
    ref = evaluator.evaluate(flat, rollout_keys(0, [0, 1, 0, 0, 0, 0, 0, 0]))["cot"][:2]
    # another batch shape and the jvp's own XLA program differ in round-off, which the contact
    # dynamics amplify over 1000 steps: equal to about 1 %, not to the bit
    np.testing.assert_allclose(c, ref, rtol=0.02)
    assert jac.shape == (2, 2) and np.all(np.isfinite(jac))
    # the CLI starts from an optimisation's best and prints the noise report
    spec, out = optimised
    assert main(["refine", str(spec), "--from", str(out), "-o", str(tmp_path / "r.h5"),
                 "--steps", "1", "--seeds", "2", "--lr", "0.05"]) == 0
    text = capsys.readouterr().out
    assert "|mean|/std" in text and "central difference" in text
    with h5py.File(tmp_path / "r.h5") as f:
        g = f["point_000"]
        x, gm, taken = g["x"][:], g["grad_mean"][:], g["taken"][:]
        assert np.all(np.isfinite(g["fd_grad"][:])) and np.all(g["grad_std"][0] >= 0)
    with h5py.File(out) as f:
        np.testing.assert_allclose(x[0], f["best/x"][0])  # started at the optimisation's best
    assert "point_000" in assert_every_group_opens(tmp_path / "r.h5")
    lo, hi = np.array([0.25, 0.5 * np.pi]), np.array([0.6, 1.5 * np.pi])
    assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
    if taken[0]:  # Adam's first step moves each coordinate against the sign of its gradient
        step_u, g_u = (x[1] - x[0]) / (hi - lo), gm[0] * (hi - lo)
        moved = (g_u != 0) & (np.abs(step_u) > 0)
        assert moved.any()
        assert np.all(np.sign(step_u[moved]) == -np.sign(g_u[moved]))


def test_failed_rollouts_rank_last_and_standing_ones_before_fallen_ones():
    from gaitjax.optimize import FAIL_RANK, ranking_costs

    costs = np.array([5.0, np.inf, np.inf, np.inf, 2e13])
    mets = {"time_upright": np.array([2.0, 2.0, 0.5, 0.5, 2.0]),
            "distance": np.array([1.0, 0.5, 0.5, -0.2, 1.0])}
    r = ranking_costs(costs, mets, duration=2.0)
    assert r[0] == 5.0 and r[4] == 2e13  # finite costs are untouched
    assert np.all(r[1:4] >= FAIL_RANK) and np.all(np.isfinite(r))
    # upright all the time < fell early; at equal upright time, further < backwards
    assert r[1] < r[2] < r[3]


def test_a_round_is_one_batch_of_every_runs_population_and_its_replicates():
    """20 runs x 16 samples x 4 replicates: 1280 rollouts, one batch (not 320, four batches
    of the samples alone); the cap and the rounding to 8 hold."""
    from gaitjax.optimize.run import round_batch

    assert round_batch(20, 16, 4, 32768) == 1280
    assert round_batch(20, 16, 1, 32768) == 320
    assert round_batch(3, 5, 1, 32768) == 16
    assert round_batch(20, 16, 4, 512) == 512
    assert round_batch(0, 16, 4, 32768) == 64


class _NoisyBowl:
    """A stand-in for the batch evaluator: CoT = 2 + 8 |period - 0.3| / 0.7 plus Gaussian noise
    of sd 0.3, every rollout surviving; it records the keys of each call."""

    n_devices = 1

    def __init__(self):
        self.calls = []
        self.rng = np.random.default_rng(11)

    def rows(self, flat, keys):
        return flat, np.asarray(keys)

    def evaluate(self, rows, per_device):
        from types import SimpleNamespace

        flat, keys = rows
        self.calls.append(keys)
        p = np.asarray(flat["ellipse.period"], np.float64)
        cot = 2.0 + 8.0 * np.abs(p - 0.3) / 0.7 + self.rng.normal(0.0, 0.3, p.shape)
        return SimpleNamespace(metrics={"cot": cot, "failed": np.zeros(p.shape)}, evaluated=len(p))


def _lucky_run(spec):
    """One run whose archive holds a lucky draw at a poor gait (period 0.9 s, true CoT 8.9,
    drawn 1.0) and a good gait drawn as it is (0.3 s, true 2.0, drawn 2.5)."""
    from gaitjax.optimize.run import _Point
    from gaitjax.optimize.run import PointResult

    pt = _Point(0, "ellipse.symmetry=antisymmetric", {**spec.fixed, "ellipse.symmetry": 1.0}, 0)
    X = np.array([[0.9, 3.0], [0.3, 3.0], [0.6, 3.0], [0.3, 3.0]])
    costs = np.array([1.0, 2.5, 6.0, 2.5])
    pt.add(0, 0, X, costs, {"cot": costs})
    pr = PointResult(0, pt.label, X[0], 1.0, 4, 1, (), {"cot": 1.0})
    return pt, pr


@pytest.mark.parametrize("select", [1, 3])
def test_select_chooses_each_runs_best_by_re_evaluation_and_reports_on_fresh_rollouts(select):
    """With select = 1 the run's best sample is the lucky draw and its re-evaluation shows it
    (about 8.9); with select = 3 the three best distinct samples (the duplicate 0.3 s row counted
    once) are re-evaluated, the good gait chosen, and re-evaluated again on rollouts of another
    stream, so the report is not the minimum of the selection's draws."""
    from gaitjax.optimize.run import reeval_seed, reevaluate_best

    spec = parse_spec(spec_text(optimize=f"reevaluate = 16\nselect = {select}\n"), REGISTRY, path="o.toml")
    assert spec.optimize.select == select
    pt, pr = _lucky_run(spec)
    bev = _NoisyBowl()
    counters = {"reevaluated": 0, "evaluated": 0}
    reevaluate_best(spec, bev, [(pt, [(0, None)], pr)], list(spec.free_names), 64, counters)
    run = pr.runs[0]
    if select == 1:
        assert len(bev.calls) == 1 and counters["reevaluated"] == 16
        assert run["x"][0] == pytest.approx(0.9) and run["reeval"]["mean"] > 7.0
    else:
        assert len(bev.calls) == 2 and counters["reevaluated"] == 3 * 16 + 16
        assert run["x"][0] == pytest.approx(0.3) and run["reeval"]["mean"] < 2.6
        assert run["cost"] == pytest.approx(2.5)  # the chosen sample's own cost, not the lucky 1.0
        # the report's rollouts are another stream than the selection's
        assert reeval_seed(spec.seed, 1) != reeval_seed(spec.seed)
        assert not np.array_equal(bev.calls[0][: 16], bev.calls[1])
    assert run["reeval"]["mean_lo"] <= run["reeval"]["mean"] <= run["reeval"]["mean_hi"]
    np.testing.assert_allclose(pr.x, run["x"])


def test_select_needs_a_re_evaluation_and_is_an_integer_of_one_or_more(tmp_path, capsys):
    for bad, msg in (("select = 0", "'select' must be an integer > 0"),
                     ("select = 2\nreevaluate = 0", "needs 'reevaluate' > 0"),
                     ("select = 1.5", "'select' must be an integer")):
        p = tmp_path / "o.toml"
        p.write_text(spec_text(optimize=bad + "\n"))
        assert main(["optimize", str(p), "-o", str(tmp_path / "o.h5")]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    # a spec without it keeps the content (and hash) it had
    plain = parse_spec(spec_text(), REGISTRY, path="o.toml")
    assert "select" not in plain.content()["optimize"]
