"""Replicate statistics: point reductions, bootstrap intervals and their coverage, the draws'
independence of the block size, and the comparison of two maps (permutation test, FDR,
Fisher's exact test of survival)."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from gaitjax import stats


def _contains(lo, hi, truth):
    return (lo <= truth) & (truth <= hi)


def _band(p, cells, z=3.5):
    """z binomial standard errors of a proportion p estimated from ``cells`` cells."""
    return z * math.sqrt(p * (1 - p) / cells)


# ---- point reductions --------------------------------------------------------------------------
def test_hand_checked_cell():
    r = stats.reduce_replicates(np.array([[1.0, 2.0, 3.0, 4.0]]), np.ones((1, 4), bool))
    assert set(r) == set(stats.REDUCTIONS)
    assert r["n_ok"][0] == 4 and r["n_ok"].dtype == np.int64
    assert r["survival"][0] == 1.0
    assert r["mean"][0] == 2.5 and r["median"][0] == 2.5
    assert np.isclose(r["std"][0], np.std([1, 2, 3, 4], ddof=1))  # sqrt(5/3)
    for s in ("mean", "median"):
        # the interval holds the estimate and stays inside the range of the resampled values
        assert 1.0 <= r[f"{s}_lo"][0] <= 2.5 <= r[f"{s}_hi"][0] <= 4.0


def test_failed_replicates_are_ignored_and_counted_against_survival():
    values = np.array([[1e9, 1.0, 2.0, 6.0],        # the first replicate failed: its value is junk
                       [np.nan, 1.0, np.inf, 3.0],  # failed NaN; an inf marked ok counts as failed
                       [5.0, 1.0, 2.0, 3.0]])
    ok = np.array([[False, True, True, True], [False, True, True, True], [True] * 4])
    r = stats.reduce_replicates(values, ok, resamples=200)
    assert list(r["n_ok"]) == [3, 2, 4]
    assert np.allclose(r["survival"], [0.75, 0.5, 1.0])
    assert np.allclose(r["mean"], [3.0, 2.0, 2.75])
    assert np.allclose(r["median"], [2.0, 2.0, 2.5])
    assert np.allclose(r["std"], [np.std([1, 2, 6], ddof=1), np.std([1, 3], ddof=1),
                                  np.std([5, 1, 2, 3], ddof=1)])
    assert np.all(np.isfinite([r[k] for k in stats.REDUCTIONS]))
    assert np.all(r["mean_hi"][:2] <= [6.0, 3.0])  # the junk never enters an interval


def test_no_survivor_and_one_survivor():
    values = np.array([[np.nan, np.inf, 1.0], [7.0, -3.0, 2.0]])
    ok = np.array([[False, False, False], [False, False, True]])
    r = stats.reduce_replicates(values, ok, resamples=100)
    assert list(r["n_ok"]) == [0, 1]
    assert list(r["survival"]) == [0.0, 1 / 3]
    for name in stats.REDUCTIONS[2:]:
        assert np.isnan(r[name][0]), name
    assert r["mean"][1] == 2.0 and r["median"][1] == 2.0
    for name in ("std", "mean_lo", "mean_hi", "median_lo", "median_hi"):
        assert np.isnan(r[name][1]), name


def test_shapes_and_refusals():
    rng = np.random.default_rng(0)
    r = stats.reduce_replicates(rng.normal(size=(3, 5, 6)), np.ones((3, 5, 6), bool),
                                resamples=50)
    assert all(r[k].shape == (3, 5) for k in stats.REDUCTIONS)
    single = stats.reduce_replicates(np.arange(4.0), np.ones(4, bool), resamples=50)
    assert single["mean"].shape == () and single["mean"] == 1.5
    with pytest.raises(ValueError):
        stats.reduce_replicates(np.zeros((2, 3)), np.ones((2, 4), bool))
    with pytest.raises(ValueError):
        stats.reduce_replicates(np.zeros((2, 0)), np.ones((2, 0), bool))
    with pytest.raises(ValueError):
        stats.reduce_replicates(np.zeros((2, 3)), np.ones((2, 3), bool), level=1.0)


def test_bootstrap_info():
    info = stats.bootstrap_info(1000, 3, 0.9)
    assert info == {"bootstrap_resamples": 1000, "bootstrap_seed": 3, "ci_level": 0.9,
                    "ci_method": "expanded percentile bootstrap (Hesterberg 2015)"}


# ---- the bootstrap itself ----------------------------------------------------------------------
def test_expanded_tail_is_hesterbergs_formula():
    k = np.arange(2, 21)
    want = sps.norm.cdf(-np.sqrt(k / (k - 1)) * sps.t.ppf(0.975, k - 1))
    assert np.allclose(stats.expanded_tail(k, 0.95), want, rtol=1e-10)
    assert np.all(stats.expanded_tail(k, 0.95) < 0.025)
    # the expansion fades as k grows: alpha'/2 -> alpha/2
    assert np.isclose(stats.expanded_tail(10**6, 0.95), 0.025, rtol=1e-3)
    assert np.isnan(stats.expanded_tail(1)) and np.isnan(stats.expanded_tail(0))


def test_intervals_are_the_quantiles_of_the_explicit_resamples():
    """A slow reference: build every resample explicitly from the documented draws (one
    Generator, n * B float32 uniforms per cell in cell order, index floor(u k) for the first k),
    take numpy's mean, median and quantiles, and compare with the vectorised counting."""
    rng = np.random.default_rng(11)
    cells, n, B, seed = 12, 7, 300, 5
    values = rng.normal(size=(cells, n))
    ok = rng.random((cells, n)) < 0.8
    ok[0] = True
    ok[1, :2] = True
    ok[1, 2:] = False
    r = stats.reduce_replicates(values, ok, resamples=B, seed=seed)
    u = np.random.default_rng(seed).random((cells, n, B), dtype=np.float32)
    for c in range(cells):
        s = np.sort(values[c][ok[c]])
        k = s.size
        if k < 2:
            assert np.isnan(r["mean_lo"][c])
            continue
        j = np.minimum((u[c, :k, :] * np.float32(k)).astype(int), k - 1)  # (k, B)
        tail = stats.expanded_tail(k)
        for name, boot in (("mean", s[j].mean(0)), ("median", np.median(s[j], axis=0))):
            assert np.isclose(r[f"{name}_lo"][c], np.quantile(boot, tail), rtol=0, atol=1e-12)
            assert np.isclose(r[f"{name}_hi"][c], np.quantile(boot, 1 - tail), rtol=0, atol=1e-12)


def test_block_size_and_seed():
    rng = np.random.default_rng(3)
    values = rng.normal(size=(37, 6))
    ok = rng.random((37, 6)) < 0.7
    ok[0] = False
    big = stats.reduce_replicates(values, ok, resamples=300, seed=9)
    for block_bytes in (1, 60_000):  # one cell a block; a few cells a block
        small = stats.reduce_replicates(values, ok, resamples=300, seed=9, block_bytes=block_bytes)
        for name in stats.REDUCTIONS:
            assert np.array_equal(big[name], small[name], equal_nan=True), name
    again = stats.reduce_replicates(values, ok, resamples=300, seed=9)
    other = stats.reduce_replicates(values, ok, resamples=300, seed=10)
    assert all(np.array_equal(big[k], again[k], equal_nan=True) for k in stats.REDUCTIONS)
    live = big["n_ok"] >= 3
    assert np.any(big["mean_lo"][live] != other["mean_lo"][live])
    assert np.array_equal(big["mean"], other["mean"], equal_nan=True)


# ---- coverage ----------------------------------------------------------------------------------
#: Measured on 100000 cells of normal replicates, 2000 resamples (the binomial standard error
#: of those is 0.0007): the mean's expanded interval covers 0.942 at n = 8 and 0.948 at n = 16,
#: 0.945 at n = 16 with a quarter of the replicates failed (n_ok mostly 9 to 16); the method
#: falls short of the nominal 0.95 by up to 0.008, hence the allowance. The median's interval
#: over-covers (0.979 at n = 8, 0.964 at n = 16: the bootstrap distribution of a median of a
#: few values is discrete on the order statistics), so its band is one-sided above.
MEAN_ALLOWANCE = 0.01
MEDIAN_OVER = 0.035


@pytest.mark.parametrize("n, fail", [(8, 0.0), (16, 0.0), (16, 0.25)])
def test_coverage_near_nominal(n, fail):
    rng = np.random.default_rng(100 + n + int(100 * fail))
    cells = 4000
    values = rng.normal(1.5, 2.0, size=(cells, n))  # mean = median = 1.5
    ok = rng.random((cells, n)) >= fail
    r = stats.reduce_replicates(values, ok, seed=n)
    live = r["n_ok"] >= 2
    m = int(live.sum())
    cov_mean = _contains(r["mean_lo"], r["mean_hi"], 1.5)[live].mean()
    cov_median = _contains(r["median_lo"], r["median_hi"], 1.5)[live].mean()
    tol = _band(0.95, m)
    assert abs(cov_mean - 0.95) < tol + MEAN_ALLOWANCE, cov_mean
    assert 0.95 - tol - 0.005 < cov_median < 0.95 + MEDIAN_OVER + tol, cov_median
    if fail:
        assert len(np.unique(r["n_ok"][live])) >= 5  # n_ok really varies


def test_expansion_widens_the_percentile_interval():
    rng = np.random.default_rng(8)
    cells, n = 4000, 8
    values = rng.normal(size=(cells, n))
    ok = np.ones((cells, n), bool)
    wide = stats.reduce_replicates(values, ok, seed=1, resamples=1000)
    plain = stats.reduce_replicates(values, ok, seed=1, resamples=1000, expand=False)
    for s in ("mean", "median"):  # the same draws: the plain interval lies inside the expanded
        assert np.all(wide[f"{s}_lo"] <= plain[f"{s}_lo"])
        assert np.all(plain[f"{s}_hi"] <= wide[f"{s}_hi"])
    width = {name: np.mean(r["mean_hi"] - r["mean_lo"]) for name, r in (("wide", wide),
                                                                        ("plain", plain))}
    ratio = width["wide"] / width["plain"]
    assert ratio > 1.15, ratio  # t_{7,.975} sqrt(8/7) / 1.96 = 1.29 for a normal bootstrap
    cov_plain = _contains(plain["mean_lo"], plain["mean_hi"], 0.0).mean()
    assert cov_plain < 0.95 - _band(0.95, cells), cov_plain  # too narrow: measured 0.885


def test_percentile_intervals_never_leave_the_sample_range():
    """The limitation of every percentile bootstrap at very small n: a resample's mean or median
    lies within the sample's range, so the coverage cannot exceed P(min < truth < max) =
    1 - 2^(1-k) for a continuous symmetric law: 0.875 at k = 4, 0.9375 at k = 5."""
    rng = np.random.default_rng(4)
    cells = 4000
    values = rng.normal(size=(cells, 4))
    r = stats.reduce_replicates(values, np.ones((cells, 4), bool), seed=2)
    for s in ("mean", "median"):
        assert np.all(r[f"{s}_lo"] >= values.min(-1)) and np.all(r[f"{s}_hi"] <= values.max(-1))
    in_range = (values.min(-1) < 0) & (0 < values.max(-1))
    assert abs(in_range.mean() - 0.875) < _band(0.875, cells)
    assert _contains(r["mean_lo"], r["mean_hi"], 0.0).mean() <= in_range.mean()


# ---- comparing maps ----------------------------------------------------------------------------
def test_fisher_exact_matches_scipy():
    for n_a, n_b in ((8, 8), (5, 7), (1, 3)):
        s_a, s_b = np.meshgrid(np.arange(n_a + 1), np.arange(n_b + 1), indexing="ij")
        got = stats.fisher_exact_p(s_a, n_a, s_b, n_b)
        want = np.vectorize(lambda x, y: sps.fisher_exact(
            [[x, n_a - x], [y, n_b - y]]).pvalue)(s_a, s_b)
        assert np.allclose(got, want, rtol=1e-12, atol=0)


def test_benjamini_hochberg():
    rng = np.random.default_rng(1)
    p = rng.random(50) ** 3
    p[[3, 17]] = np.nan
    q = stats.benjamini_hochberg(p)
    assert np.all(np.isnan(q[[3, 17]]))
    live = np.isfinite(p)
    pl, ql = p[live], q[live]
    m = pl.size
    rank = np.argsort(np.argsort(pl)) + 1
    want = np.array([min(1.0, min(pl[rank >= r] * m / rank[rank >= r])) for r in rank])
    assert np.allclose(ql, want)
    assert np.all(ql >= pl)


def _maps(rng, cells, n_a, n_b):
    return rng.normal(size=(cells, n_a)), rng.normal(size=(cells, n_b))


@pytest.mark.parametrize("stat", ["mean", "median"])
def test_same_distribution_is_indistinguishable(stat):
    rng = np.random.default_rng(21)
    cells = 2000
    a, b = _maps(rng, cells, 8, 8)
    ok = np.ones((cells, 8), bool)
    cmp = stats.compare_maps(a, ok, b, ok, stat=stat, resamples=1000, seed=4)
    raw = stats.compare_maps(a, ok, b, ok, stat=stat, resamples=1000, seed=4, fdr=False)
    assert np.all(cmp["testable"]) and np.all(np.isfinite(cmp["p"]))
    assert np.all(cmp["p"] > 0)
    assert (cmp["verdict"] != 0).mean() < 0.02
    # the permutation p-value is uniform under the null (a median's is a little conservative:
    # measured P(p < 0.05) = 0.043 on 8192 cells)
    tol = _band(0.05, cells)
    low = 0.015 if stat == "median" else 0.0
    frac = (raw["verdict"] != 0).mean()
    assert 0.05 - tol - low < frac < 0.05 + tol, frac
    assert np.array_equal(raw["verdict"] != 0, raw["p"] < 0.05)
    for x in (0.2, 0.5):
        assert abs((cmp["p"] < x).mean() - x) < _band(x, cells) + 0.02  # 0.02: the median
    assert np.all((cmp["q"] >= cmp["p"]))
    # the difference's interval holds the true difference 0 near the nominal rate (measured
    # 0.948 for the mean, 0.987 for the median on 8192 cells)
    cov = _contains(cmp["diff_lo"], cmp["diff_hi"], 0.0).mean()
    tol = _band(0.95, cells)
    assert 0.95 - tol - MEAN_ALLOWANCE < cov < 0.95 + MEDIAN_OVER + tol, cov
    summary = stats.summarize_comparison(cmp)
    assert summary["cells"] == summary["testable"] == cells
    assert summary["better"] + summary["worse"] + summary["indistinguishable"] == cells
    assert summary["survival_agree"] == cells
    assert summary["agree_fraction"] > 0.98 and summary["overlap_fraction"] > 0.95


@pytest.mark.parametrize("stat", ["mean", "median"])
def test_a_shift_of_two_sd_is_detected_with_its_sign(stat):
    rng = np.random.default_rng(22)
    cells = 2000
    a, b = _maps(rng, cells, 8, 8)
    up, down = slice(0, cells // 4), slice(cells // 4, cells // 2)
    b[up] += 2.0
    b[down] -= 2.0
    ok = np.ones((cells, 8), bool)
    cmp = stats.compare_maps(a, ok, b, ok, stat=stat, resamples=1000, seed=5)
    v = cmp["verdict"]
    assert (v[up] == 1).mean() > 0.75 and (v[down] == -1).mean() > 0.75  # measured 0.84 to 0.9
    assert not np.any(v[up] == -1) and not np.any(v[down] == 1)
    null = v[cells // 2:]
    assert (null != 0).mean() < 0.05  # BH keeps the false discoveries below alpha
    want = (np.median(b, -1) - np.median(a, -1)) if stat == "median" else b.mean(-1) - a.mean(-1)
    assert np.allclose(cmp["diff"], want)
    assert np.all(cmp["diff_lo"] <= cmp["diff"]) and np.all(cmp["diff"] <= cmp["diff_hi"])
    summary = stats.summarize_comparison(cmp)
    assert summary["better"] == int((v == -1).sum()) and summary["worse"] == int((v == 1).sum())
    assert summary["overlap_fraction"] < 0.8


def test_survival_and_untestable_cells():
    cells, n_a, n_b = 4, 8, 6
    a = np.ones((cells, n_a))
    b = np.ones((cells, n_b)) * 2.0
    a_ok = np.ones((cells, n_a), bool)
    b_ok = np.ones((cells, n_b), bool)
    b_ok[0] = False           # 8/8 against 0/6
    b_ok[1, 1:] = False       # one survivor in b: no test
    a_ok[2, :4] = False       # 4/8 against 6/6: testable
    b[3] = 1.0                # both sides one constant
    cmp = stats.compare_maps(a, a_ok, b, b_ok, resamples=200)
    assert list(cmp["testable"]) == [False, False, True, True]
    assert list(cmp["verdict"][:2]) == [stats.UNTESTABLE] * 2
    assert np.all(np.isnan(cmp["p"][:2])) and np.all(np.isnan(cmp["q"][:2]))
    assert np.isnan(cmp["diff"][0]) and cmp["diff"][1] == 1.0
    assert np.allclose(cmp["survival_a"], [1, 1, 0.5, 1]) and np.allclose(cmp["survival_b"],
                                                                         [0, 1 / 6, 1, 1])
    assert np.isclose(cmp["survival_p"][0], 1 / math.comb(14, 6))
    assert cmp["survival_p"][0] < 0.05 and cmp["survival_p"][3] == 1.0
    # one constant on both sides: every split gives the difference 0, the test cannot reject
    assert cmp["diff"][3] == 0.0 and cmp["p"][3] == 1.0 and cmp["verdict"][3] == 0
    assert cmp["overlap"][3] and cmp["diff_lo"][3] == cmp["diff_hi"][3] == 0.0
    # all of a's 1s against all of b's 2s: only 2 of the C(10, 4) = 210 splits are as extreme
    assert cmp["diff"][2] == 1.0 and cmp["p"][2] < 0.05 and not cmp["overlap"][2]
    summary = stats.summarize_comparison(cmp)
    assert summary["cells"] == 4 and summary["testable"] == 2
    assert summary["survival_agree"] == int((cmp["survival_p"] >= 0.05).sum())


def test_compare_maps_determinism_and_blocks():
    rng = np.random.default_rng(23)
    cells = 25
    a, b = _maps(rng, cells, 5, 9)
    a_ok, b_ok = rng.random(a.shape) < 0.8, rng.random(b.shape) < 0.8
    for stat in ("mean", "median"):
        one = stats.compare_maps(a, a_ok, b, b_ok, stat=stat, resamples=300, seed=2)
        many = stats.compare_maps(a, a_ok, b, b_ok, stat=stat, resamples=300, seed=2,
                                  block_bytes=1)
        for name in one:
            assert np.array_equal(one[name], many[name], equal_nan=True), name
        other = stats.compare_maps(a, a_ok, b, b_ok, stat=stat, resamples=300, seed=3)
        assert np.any(one["p"][one["testable"]] != other["p"][one["testable"]])
    with pytest.raises(ValueError):
        stats.compare_maps(a, a_ok, b, b_ok, stat="mode")
    with pytest.raises(ValueError):
        stats.compare_maps(a[:3], a_ok[:3], b, b_ok)
