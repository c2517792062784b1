"""Replicated sweeps: [replicates] and [randomize] in a spec, the replicate dimension of the file,
its per-cell reductions, resume after SIGKILL, plots and regions on survival, comparing two maps,
and the noisy-cost objective of an optimisation.

One small spec (3 periods x 4 replicates = 12 rollouts of DURATION s, chunks of BATCH) so the
in-process sweeps reuse the session's compiled evaluator.
"""

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import BATCH, DURATION, SETTLE

REPO = Path(__file__).resolve().parents[1]
N_REP = 4

BASE = textwrap.dedent(f"""
    name = "rep"
    robot = "minitaur"
    gait = "ellipse"
    duration = {DURATION}
    settle = {SETTLE}
    seed = 5

    [fixed]
    ellipse.symmetry = "antisymmetric"
    ellipse.a = 0.3
    ellipse.b = 0.2

    [[axes]]
    param = "ellipse.period"
    values = [0.3, 0.45, 0.9]
""")
REPLICATES = f"\n[replicates]\nn = {N_REP}\nresamples = 400\n"
RANDOMIZE = "\n[randomize]\nground.friction = [0.6, 1.2]\nservo.kp = {normal = [20, 3]}\n"


def parse(text, path="rep.toml"):
    from gaitjax.registry import REGISTRY
    from gaitjax.sweep.spec import parse_spec

    return parse_spec(text, REGISTRY, path=path)


def sweep(text, out):
    from gaitjax.runner import run_sweep

    rep = run_sweep(parse(text), str(out), chunk=BATCH, progress=False)
    assert rep.complete
    return out


@pytest.fixture(scope="module")
def files(tmp_path_factory, evaluator):
    d = tmp_path_factory.mktemp("replicates")
    return {
        "single": sweep(BASE, d / "single.h5"),
        "plain": sweep(BASE + REPLICATES, d / "plain.h5"),
        "random": sweep(BASE + REPLICATES + RANDOMIZE, d / "random.h5"),
        "dir": d,
    }


def read(path, name):
    with h5py.File(path, "r") as f:
        return np.asarray(f[name][()])


# ---- the spec ----------------------------------------------------------------------------------


@pytest.mark.parametrize("extra, message", [
    ("\n[replicates]\nn = 0\n", "'n' must be an integer in [1,"),
    ("\n[replicates]\nn = 2.5\n", "'n' must be an integer"),
    ("\n[replicates]\nm = 3\n", "unknown key 'm'"),
    ("\n[replicates]\nlevel = 1.5\n", "'level' must be a confidence level"),
    ("\n[randomize]\nground.frictio = [0.5, 1]\n", "unknown parameter 'ground.frictio' in [randomize]"),
    ("\n[randomize]\nground.friction = [1.2, 0.8]\n", "low (1.2) must be less than high (0.8)"),
    ("\n[randomize]\nground.friction = [0.8, 9]\n", "above its upper bound"),
    ("\n[randomize]\nservo.kp = {normal = [20, 0]}\n", "standard deviation must be > 0"),
    ("\n[randomize]\nservo.kp = {gamma = [1, 2]}\n", "unknown distribution 'gamma'"),
    ("\n[randomize]\nellipse.period = [0.3, 0.5]\n", "both swept and randomized"),
    ("\n[randomize]\nellipse.symmetry = [0, 1]\n", "is a choice parameter"),
])
def test_bad_replicates_and_randomize_are_one_line_errors(extra, message):
    from gaitjax.errors import UserError

    with pytest.raises(UserError) as e:
        parse(BASE + extra)
    assert message in str(e.value) and "\n" not in str(e.value)
    assert str(e.value).startswith("rep.toml: ")


def test_bad_replicates_exit_2_from_the_cli(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(BASE + "\n[replicates]\nn = 0\n")
    r = subprocess.run([sys.executable, "-m", "gaitjax.cli", "check", str(p)], capture_output=True,
                       text=True, cwd=REPO, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert "'n' must be an integer" in r.stderr


def test_a_spec_without_replicates_keeps_its_hash_and_layout():
    plain, rep = parse(BASE), parse(BASE + REPLICATES)
    assert not plain.replicated and plain.run_shape == plain.shape == (3,)
    assert "replicates" not in plain.content() and "randomize" not in plain.content()
    assert rep.run_shape == (3, N_REP) and rep.n_runs == 3 * N_REP
    assert rep.content_hash() != plain.content_hash()


def test_randomized_draws_follow_their_distributions():
    from gaitjax.sweep.grid import randomized

    text = BASE.replace('values = [0.3, 0.45, 0.9]', 'linspace = [0.3, 0.9, 500]') + \
        "\n[replicates]\nn = 8\n" + textwrap.dedent("""
        [randomize]
        ground.friction = [0.6, 1.2]
        servo.kp = {normal = [20, 3]}
        servo.kd = {loguniform = [0.1, 1.0]}
        ellipse.depth = {choice = [0.15, 0.2, 0.25]}
        servo.tau = {integers = [0, 1]}
    """)
    s = parse(text)
    d = randomized(s)
    n = s.n_runs
    assert all(v.shape == (n,) for v in d.values())
    f = d["ground.friction"]
    assert f.min() >= 0.6 and f.max() < 1.2 and abs(f.mean() - 0.9) < 0.01
    kp = d["servo.kp"]
    assert abs(kp.mean() - 20) < 0.15 and abs(kp.std() - 3) < 0.15
    kd = np.log(d["servo.kd"])
    assert abs(kd.mean() - 0.5 * np.log(0.1)) < 0.03  # uniform in log space
    assert set(np.unique(d["ellipse.depth"])) == {0.15, 0.2, 0.25}
    assert set(np.unique(d["servo.tau"])) == {0.0, 1.0}
    # a draw is a function of the run index alone: any subset gives the same values
    idx = np.array([7, 3, n - 1, 0])
    sub = randomized(s, idx)
    for k in d:
        np.testing.assert_array_equal(sub[k], d[k][idx])
    # and of the seed
    other = randomized(s.with_seed(s.seed + 1))
    assert not np.array_equal(other["ground.friction"], f)


# ---- the file ------------------------------------------------------------------------------------


def test_every_replicate_is_stored_on_a_replicate_dimension(files):
    import xarray as xr

    with xr.open_dataset(files["plain"]) as ds:
        assert ds["cot"].dims == ("ellipse.period", "replicate")
        assert ds["cot"].shape == (3, N_REP)
        assert list(ds["replicate"].values) == list(range(N_REP))
        assert ds["cot.mean"].dims == ("ellipse.period",)
        assert int(ds.attrs["replicates"]) == N_REP and int(ds.attrs["reduced"]) == 1
        assert int(ds.attrs["bootstrap_resamples"]) == 400
        assert int(ds.attrs["bootstrap_seed"]) == 5
        h = ds["height"].values
    # the replicates are independent draws: the same gait, different numbers
    assert np.all(np.ptp(h, axis=1) > 0)


def test_replicate_zero_is_the_single_draw_map(files):
    from gaitjax.sweep.grid import run_keys

    one, rep = parse(BASE), parse(BASE + REPLICATES)
    k1, kr = run_keys(one), run_keys(rep).reshape(3, N_REP, 2)
    np.testing.assert_array_equal(kr[:, 0], k1)  # replicate 0 keeps the cell's key
    assert len({tuple(k) for k in kr.reshape(-1, 2)}) == 3 * N_REP  # the others are fresh
    # so its metrics are the single-draw map's, up to the round-off of another batch position
    # (contacts amplify it; the sweep's docs say so)
    single, plain = files["single"], files["plain"]
    for m in ("height", "distance"):
        np.testing.assert_allclose(read(plain, m)[:, 0], read(single, m), rtol=1e-2, atol=1e-3,
                                   err_msg=m)
    np.testing.assert_array_equal(read(plain, "failed")[:, 0], read(single, "failed"))


def test_randomized_fields_are_stored_and_drive_the_physics(files):
    from gaitjax.sweep.grid import randomized

    s = parse(BASE + REPLICATES + RANDOMIZE)
    mu = read(files["random"], "ground.friction")
    assert mu.shape == (3, N_REP)
    np.testing.assert_allclose(mu.reshape(-1), randomized(s)["ground.friction"])
    assert len(np.unique(mu)) == mu.size
    # other friction and gains change the rollouts of the same keys
    assert not np.allclose(read(files["random"], "height"), read(files["plain"], "height"))


def test_reductions_are_those_of_the_surviving_replicates(files):
    path = files["plain"]
    cot, failed, height = read(path, "cot"), read(path, "failed"), read(path, "height")
    alive = failed == 0
    np.testing.assert_allclose(read(path, "survival"), alive.mean(1), rtol=1e-6)
    ok = alive & np.isfinite(height)
    for i in range(3):
        v = height[i][ok[i]]
        if v.size == 0:
            assert np.isnan(read(path, "height.mean")[i])
            continue
        assert read(path, "height.mean")[i] == pytest.approx(v.mean(), rel=1e-5)
        assert read(path, "height.median")[i] == pytest.approx(np.median(v), rel=1e-5)
        if v.size >= 2:
            assert read(path, "height.std")[i] == pytest.approx(v.std(ddof=1), rel=1e-4)
            lo, hi = read(path, "height.mean_lo")[i], read(path, "height.mean_hi")[i]
            assert lo <= v.mean() <= hi and lo < hi
    # a cost never averages a failure in: where every survivor has a finite CoT, the mean is
    # finite even if some replicates failed
    okc = alive & np.isfinite(cot)
    mean = read(path, "cot.mean")
    assert np.all(np.isfinite(mean[okc.any(1)]))
    assert np.all(np.isinf(mean[~okc.any(1)]))


def test_a_single_draw_file_without_the_new_attributes_still_opens_plots_and_resumes(files, tmp_path):
    """A file as an earlier gaitjax wrote it: no replicate attributes, no CF attributes."""
    import shutil

    from gaitjax.plot import plot_heatmaps
    from gaitjax.runner import run_sweep
    from gaitjax.store.panels import load_results

    old = tmp_path / "old.h5"
    shutil.copy(files["single"], old)
    with h5py.File(old, "r+") as f:
        for k in ("replicates", "Conventions", "title", "source"):
            if k in f.attrs:
                del f.attrs[k]
        f.attrs["complete"] = np.int8(0)
        f["done"][-1] = 0  # one rollout left to compute
    d = load_results(old, "height")
    assert d.replicates == 0 and d.survival is None
    assert plot_heatmaps(old, tmp_path / "old.png", metric="height").endswith("old.png")
    rep = run_sweep(parse(BASE), str(old), chunk=BATCH, progress=False)
    assert rep.computed == 1 and rep.complete
    np.testing.assert_array_equal(read(old, "height"), read(files["single"], "height"))


# ---- reading: panels, plots, regions, compare ------------------------------------------------


def test_load_results_gives_each_statistic_with_its_interval(files):
    from gaitjax.store.panels import load_results

    path = files["plain"]
    mean = load_results(path, "height", "mean")
    assert mean.replicates == N_REP and mean.values.shape == (3,)
    np.testing.assert_allclose(mean.values, read(path, "height.mean"), rtol=1e-6)
    assert mean.lo is not None and np.all((mean.lo <= mean.values) | np.isnan(mean.lo))
    surv = load_results(path, "height", "survival")
    np.testing.assert_allclose(surv.values, read(path, "survival"))
    assert not surv.lower_is_better
    ci = load_results(path, "height", "ci")
    np.testing.assert_allclose(ci.values, read(path, "height.mean_hi") - read(path, "height.mean_lo"),
                               rtol=1e-5)


def test_unfinished_files_are_reduced_on_the_fly_like_finished_ones(files, tmp_path):
    import shutil

    from gaitjax.store.panels import load_results

    part = tmp_path / "part.h5"
    shutil.copy(files["plain"], part)
    with h5py.File(part, "r+") as f:
        f.attrs["reduced"] = np.int8(0)
        f.attrs["complete"] = np.int8(0)
    a = load_results(files["plain"], "height", "mean")
    b = load_results(part, "height", "mean")
    np.testing.assert_allclose(b.values, a.values, rtol=1e-6)
    np.testing.assert_allclose(b.lo, a.lo, rtol=1e-5)  # same resamples and seed


def test_plot_stats_from_the_cli(files, tmp_path, capsys):
    from gaitjax.cli import main

    path = files["plain"]
    for stat in ("mean", "median", "survival", "ci"):
        out = tmp_path / f"{stat}.png"
        assert main(["plot", str(path), "--metric", "height", "--stat", stat, "-o", str(out)]) == 0
        assert out.stat().st_size > 5000
    capsys.readouterr()
    assert main(["plot", str(files["single"]), "--stat", "ci", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "needs replicates" in err and "Traceback" not in err and err.strip().count("\n") == 0


def test_a_minimum_needs_enough_survivors(files):
    from gaitjax.store.panels import panel_minima

    path = files["plain"]
    surv = read(path, "survival")
    strict = panel_minima(path, "height", min_survival=1.0)
    if (surv >= 1.0).any():
        assert strict[0].survival == 1.0
        assert strict[0].lo is not None and strict[0].lo <= strict[0].value <= strict[0].hi
    else:
        assert strict[0].value is None


def test_compare_a_map_with_itself_finds_no_difference(files, tmp_path, capsys):
    from gaitjax.cli import main
    from gaitjax.compare import compare_files

    c = compare_files(files["plain"], files["plain"], "height", resamples=400)
    assert c.summary["better"] == 0 and c.summary["worse"] == 0
    assert np.all(c.cells["diff"][np.isfinite(c.cells["diff"])] == 0)
    capsys.readouterr()
    assert main(["compare", str(files["plain"]), str(files["random"]), "--metric", "height",
                 "--resamples", "400", "-o", str(tmp_path / "cmp.png")]) == 0
    assert "indistinguishable" in capsys.readouterr().out
    assert (tmp_path / "cmp.png").stat().st_size > 5000


def test_compare_figure_scale_follows_the_bulk_not_one_outlier():
    """One near-standstill cell with a difference in the 10^5 must not wash out the others."""
    from gaitjax.compare import diff_scale

    rng = np.random.default_rng(0)
    diff = rng.normal(0.0, 2.0, size=(64, 64))
    diff[3, 5], diff[7, 7] = 7.5e5, np.nan
    span, full = diff_scale(diff)
    assert full == 7.5e5
    assert 2.0 < span < 10.0  # about the 98th percentile of |N(0, 2)|, 4.7
    assert diff_scale(np.full(4, np.nan)) == (1.0, 1.0)


def test_compare_figure_goes_logarithmic_only_for_heavy_tails():
    """Differences of one size keep a linear scale; a map whose 2 % largest differences are
    thousands of times its median (cells at the edge of stability) gets a symmetric-log scale
    whose linear part is the median difference, so both the bulk and the tail stay visible."""
    from matplotlib import colors as mcolors

    from gaitjax.compare import diff_norm

    rng = np.random.default_rng(1)
    bulk = rng.normal(0.0, 0.3, size=(64, 64))
    norm, scale = diff_norm(bulk)
    assert scale == "linear" and isinstance(norm, mcolors.TwoSlopeNorm)
    heavy = bulk.copy()
    tail = rng.random(bulk.shape) < 0.04
    heavy[tail] = rng.choice([-1.0, 1.0], tail.sum()) * rng.uniform(500, 2000, tail.sum())
    norm, scale = diff_norm(heavy)
    assert scale == "symlog" and isinstance(norm, mcolors.SymLogNorm)
    med = float(np.median(np.abs(heavy)))
    assert norm.linthresh == pytest.approx(med)
    # the bulk spreads over the colour range instead of collapsing onto its centre
    spread = np.ptp(norm(np.percentile(bulk, [5, 95])))
    assert spread > 0.2
    lin, _ = diff_norm(np.where(tail, 0.0, bulk) + 0.0)
    assert np.ptp(lin(np.percentile(bulk, [5, 95]))) > 0.2
    # the colour bar's ticks: 0 and whole decades, none crowding 0 (matplotlib's own locator
    # puts +-0.1 at 5 % of the bar from it here, the labels overlapping), symmetric, in the span
    from gaitjax.compare import SYMLOG_TICK_GAP, symlog_ticks

    ticks = symlog_ticks(norm)
    assert 0.0 in ticks and ticks == sorted(ticks) and ticks == [-t for t in reversed(ticks)]
    assert all(abs(t) <= norm.vmax for t in ticks) and len(ticks) >= 3
    others = np.array([t for t in ticks if t != 0.0])
    assert np.all(np.abs(norm(others) - 0.5) >= SYMLOG_TICK_GAP)
    assert 10.0 in ticks and 1000.0 in ticks


def test_compare_refuses_single_draw_files(files, capsys):
    from gaitjax.cli import main

    capsys.readouterr()
    assert main(["compare", str(files["single"]), str(files["plain"])]) == 2
    err = capsys.readouterr().err
    assert "one draw per cell" in err and "Traceback" not in err


def test_regions_carry_intervals_and_survival(files):
    from gaitjax.analysis import low_cost_regions

    plane = BASE.replace('values = [0.3, 0.45, 0.9]', 'values = [0.3, 0.45, 0.9]\n\n[[axes]]\n'
                         'param = "ellipse.lag"\nvalues = ["0.5pi", "pi"]') + "\n[replicates]\nn = 2\n"
    path = sweep(plane, files["dir"] / "plane.h5")
    regs = low_cost_regions(path, "height", factor=10.0, min_survival=0.0)
    assert regs, "height is finite everywhere a rollout ran"
    mean, lo, hi = read(path, "height.mean"), read(path, "height.mean_lo"), read(path, "height.mean_hi")
    best = regs[0]
    i = int(np.argmin(np.where(np.isfinite(mean), mean, np.inf)))
    assert best.value == pytest.approx(float(mean.reshape(-1)[i]), rel=1e-6)
    if np.isfinite(hi.reshape(-1)[i]):
        assert best.lo == pytest.approx(float(lo.reshape(-1)[i]), rel=1e-6)
        assert 1 <= best.plausible <= best.size
    # cells that no replicate survived are never part of a region
    regs_all = low_cost_regions(path, "height", factor=10.0, min_survival=1.0)
    surv = read(path, "survival")
    assert sum(r.size for r in regs_all) <= int((surv >= 1.0).sum())


# ---- resume after SIGKILL --------------------------------------------------------------------


def test_sigkill_then_resume_is_bit_identical(files, tmp_path):
    spec = tmp_path / "rep.toml"
    spec.write_text(BASE + REPLICATES + RANDOMIZE)
    out, cache = tmp_path / "killed.h5", tmp_path / "xla-cache"
    env = dict(os.environ, GAITJAX_CACHE=str(cache), PYTHONUNBUFFERED="1")
    env.pop("XLA_FLAGS", None)
    cmd = [sys.executable, "-m", "gaitjax.cli", "sweep", str(spec), "-o", str(out), "--chunk",
           str(BATCH), "-q"]
    r = subprocess.run(cmd, env=dict(env, GAITJAX_TEST_KILL="KILL@written:1"), capture_output=True,
                       text=True, cwd=REPO, timeout=300)
    assert r.returncode == -signal.SIGKILL, r.stderr
    assert read(out, "done").sum() == BATCH  # the first chunk only: 2 cells x 4 replicates
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 0, r.stderr
    ref = files["random"]
    for name in ("cot", "height", "distance", "failed", "ground.friction", "survival", "cot.mean",
                 "height.mean_lo", "height.median_hi"):
        np.testing.assert_array_equal(read(out, name), read(ref, name), err_msg=name)


# ---- the objective of a noisy optimisation ---------------------------------------------------


def test_replicate_objective_by_hand():
    from gaitjax.optimize.run import replicate_objective

    costs = np.array([[1.0, 2.0, 3.0, 6.0], [1.0, 2.0, np.inf, 9.0], [5.0, 5.0, 5.0, 5.0]])
    alive = np.array([[1, 1, 1, 1], [1, 1, 1, 0], [0, 0, 0, 0]], bool)
    m = replicate_objective(costs, alive, "mean", penalty=1.0)
    assert m[0] == pytest.approx(3.0)                   # all survive: the plain mean
    assert m[1] == pytest.approx(1.5 * (1 + 0.25))      # finite survivors' mean x (1 + 1/4 failed)
    assert np.isinf(m[2])                               # none survives
    med = replicate_objective(costs, alive, "median", penalty=0.0)
    assert med[0] == pytest.approx(2.5) and med[1] == pytest.approx(1.5)
    q = replicate_objective(costs, alive, "quantile", quantile=0.5)
    assert q[0] == 2.0 and q[1] == 2.0 and np.isinf(q[2])
    assert np.isinf(replicate_objective(costs, alive, "quantile", quantile=0.75)[1])
