"""The bootstrap confidence region of a map's minimum and the test of two minima's separation
(gaitjax.stats.argmin_region, minimum_separation; the RHex study's Fig. 6 with its uncertainty)."""

import numpy as np
import pytest

from conftest import benchmark_module
from gaitjax.stats import argmin_region, minimum_separation

X = np.linspace(0.0, 12.0, 12)
Y = np.linspace(0.0, 4.0, 12)
GX, GY = np.meshgrid(X, Y, indexing="ij")


def bowl(x0, y0, n, seed, noise=0.3, fail=0.0):
    """A map whose true least mean is the cell nearest (x0, y0), replicates with normal noise
    and, optionally, a failure rate."""
    rng = np.random.default_rng(seed)
    mu = 1.0 + 0.03 * (GX - x0) ** 2 + 0.3 * (GY - y0) ** 2
    v = mu[..., None] + noise * rng.standard_normal(mu.shape + (n,))
    ok = rng.random(v.shape) >= fail
    return v, ok, np.unravel_index(int(np.argmin(mu)), mu.shape)


def test_region_covers_the_true_minimum():
    # 40 maps with a known minimum (noise 0.1 against steps of about 0.04 between cells): the
    # region holds the true minimum on most of them. The argmin bootstrap is centred on the
    # observed minimum, so its coverage is below its 95 % level (measured 0.87 here; gaitjax.stats
    # C5 gives the table); a region that ignored the data would cover it on about 3 % (4 of 144).
    covered = []
    for k in range(40):
        v, ok, true = bowl(6.2, 2.1, 8, 1000 + k, noise=0.1)
        r = argmin_region(v, ok, axes=[X, Y], resamples=200, seed=k)
        covered.append(r["region"][true])
        assert r["complete"] and r["region_mass"] >= 0.95
        assert r["region_size"] < v[..., 0].size
        assert r["counts"].sum() == 200 and r["argmin"].shape == (200,)
        assert r["observed_in_region"]
    assert np.mean(covered) >= 0.7, np.mean(covered)
    v, ok, true = bowl(6.2, 2.1, 32, 0, noise=0.1)
    r = argmin_region(v, ok, axes=[X, Y], resamples=400, seed=0)
    lo, hi = r["coord_lo"], r["coord_hi"]
    assert lo[0] <= X[true[0]] <= hi[0] and lo[1] <= Y[true[1]] <= hi[1]


def test_region_shrinks_with_replicates():
    sizes = []
    for n in (8, 32, 128):
        sizes.append(np.mean([argmin_region(*bowl(6.2, 2.1, n, 5 + k)[:2], resamples=300, seed=k)["region_size"]
                              for k in range(4)]))
    assert sizes[0] > sizes[1] > sizes[2], sizes


def test_failed_cells_are_not_minima():
    v, ok, true = bowl(6.2, 2.1, 8, 3)
    ok[true] = False  # the true minimum never survives
    v[true] = -100.0
    r = argmin_region(v, ok, resamples=200, seed=0)
    assert r["counts"][true] == 0 and not r["region"][true]
    # survival below the threshold: half of the replicates fail, min_survival 0.75 excludes it
    v, ok, true = bowl(6.2, 2.1, 8, 3)
    ok[true] = np.arange(8) >= 4
    r = argmin_region(v, ok, resamples=200, seed=0, min_survival=0.75)
    assert r["counts"][true] == 0


def test_no_eligible_cell():
    v, ok, _ = bowl(6.0, 2.0, 4, 0)
    r = argmin_region(v, np.zeros_like(ok), axes=[X, Y], resamples=50, seed=0)
    assert r["none"] == 1.0 and not r["complete"] and r["observed"] == -1
    assert np.isnan(r["coords"]).all()


def test_deterministic_for_a_seed():
    v, ok, _ = bowl(6.0, 2.0, 8, 0)
    a = argmin_region(v, ok, resamples=300, seed=7, block_bytes=1 << 16)
    b = argmin_region(v, ok, resamples=300, seed=7)
    assert np.array_equal(a["argmin"], b["argmin"])


def test_separation_detects_a_shift_in_the_claimed_direction():
    a = bowl(3.0, 3.0, 8, 10)[:2]  # "linoleum": low k_ff, high k_cd
    b = bowl(9.0, 1.0, 8, 11)[:2]  # "grass": higher k_ff, lower k_cd
    s = minimum_separation(*a, *b, [X, Y], [+1, -1], resamples=400, seed=0)
    assert s["supported"]
    assert (s["p"] < 0.05).all() and s["quadrant"] > 0.95
    assert s["observed_diff"][0] > 0 and s["observed_diff"][1] < 0
    # the same maps against the opposite claim: not supported
    s = minimum_separation(*a, *b, [X, Y], [-1, +1], resamples=400, seed=0)
    assert not s["supported"] and (s["p"] > 0.5).all()


def test_separation_without_a_shift_is_not_supported():
    hits = 0
    for k in range(6):
        a = bowl(6.0, 2.0, 8, 100 + k)[:2]
        b = bowl(6.0, 2.0, 8, 200 + k)[:2]
        s = minimum_separation(*a, *b, [X, Y], [+1, -1], resamples=300, seed=k)
        hits += s["supported"]
        assert s["p"][0] > 0.05 or s["p"][1] > 0.05
    assert hits == 0


def test_bad_arguments():
    v, ok, _ = bowl(6.0, 2.0, 4, 0)
    with pytest.raises(ValueError):
        argmin_region(v, ok[..., :2])
    with pytest.raises(ValueError):
        minimum_separation(v, ok, v, ok, [X, Y], [0, 0])
    with pytest.raises(ValueError):
        argmin_region(v, ok, axes=[X, Y[:3]])


def test_grass_factorial_stall_point_follows_rule_C7():
    with benchmark_module("rhex_grass_factorial") as mod:
        kff = np.arange(0.0, 13.5, 1.5)
        ones = np.ones(kff.size)
        fe = np.array([1.0, 0.9, 0.95, 1.2, 1.9, 2.5, 40.0, 900.0, 1e4])
        # the first cell above twice the least (0.9 -> 1.8): 1.9 at k_ff = 6
        assert mod.stall_point(fe, ones, kff, 2.0) == 6.0
        # a cell surviving fewer than half its trials is stalled, whatever its mean
        surv = ones.copy()
        surv[3] = 0.4
        assert mod.stall_point(fe, surv, kff, 2.0) == 4.5
        # no stall on the line: one step past its end
        assert mod.stall_point(np.full(kff.size, 1.0), ones, kff, 2.0) == 13.5
