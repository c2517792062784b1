"""CMA-ES: defaults against the formulas and pycma, one update against an independent numpy
transcription of [H16] Appendix A, jit/vmap behaviour, non-finite costs, termination, restarts,
bounds, the archive, bad input, and evaluations-to-1e-8 against pycma (2-D and 10-D; the full
2/10/20-D, 10-seed table is ``benchmarks/bench_optim.py``).

Float64 is switched on only inside ``x64()`` blocks (and inside the drivers), never globally:
the MJX tests in the same process run float32.
"""

import math
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gaitjax.errors import UserError
from gaitjax.optim import (Termination, cmaes, cmaes_default_params, default_popsize, make_box,
                           minimize, minimize_many, to_geno, to_pheno, x64)
from gaitjax.optim.termination import RunMonitor
from gaitjax.optim.testfunctions import (evals_to_target, pycma_evals_to_target, rastrigin,
                                         rosenbrock, rotated_ellipsoid, sphere)


# ---------------------------------------------------------------------------------------------
# defaults
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 3, 10, 20, 50])
def test_default_popsize_formula(n):
    assert default_popsize(n) == 4 + math.floor(3 * math.log(n))


@pytest.mark.parametrize("n", [2, 10, 20])
def test_default_params_follow_the_tutorial_formulas(n):
    with x64():
        p = cmaes_default_params(n)
    lam = 4 + math.floor(3 * math.log(n))
    mu = lam // 2
    wp = np.log((lam + 1) / 2) - np.log(np.arange(1, lam + 1))  # Eq. (49)
    mueff = wp[:mu].sum() ** 2 / (wp[:mu] ** 2).sum()  # Eq. (8)
    w = np.asarray(p.weights)
    assert w.shape == (lam,) and np.all(np.diff(w) < 0)
    np.testing.assert_allclose(w[:mu], wp[:mu] / wp[:mu].sum(), rtol=1e-13)  # Eq. (53)
    assert np.all(w[mu:] <= 0)
    assert float(p.mu_eff) == pytest.approx(mueff, rel=1e-13)
    c1 = 2 / ((n + 1.3) ** 2 + mueff)  # Eq. (57)
    cmu = min(1 - c1, 2 * (0.25 + mueff + 1 / mueff - 2) / ((n + 2) ** 2 + mueff))  # Eq. (58)
    assert float(p.c_1) == pytest.approx(c1, rel=1e-13)
    assert float(p.c_mu) == pytest.approx(cmu, rel=1e-13)
    assert float(p.c_sigma) == pytest.approx((mueff + 2) / (n + mueff + 5), rel=1e-13)  # (55)
    ds = 1 + 2 * max(0, math.sqrt((mueff - 1) / (n + 1)) - 1) + float(p.c_sigma)
    assert float(p.d_sigma) == pytest.approx(ds, rel=1e-13)
    assert float(p.c_c) == pytest.approx((4 + mueff / n) / (n + 4 + 2 * mueff / n), rel=1e-13)
    # negative weights sum to -min(alpha_mu, alpha_mueff, alpha_posdef), Eqs. (50)-(53)
    wn = wp[mu:]
    mueff_neg = wn.sum() ** 2 / (wn**2).sum()
    alpha = min(1 + c1 / cmu, 1 + 2 * mueff_neg / (mueff + 2), (1 - c1 - cmu) / (n * cmu))
    assert w[mu:].sum() == pytest.approx(-alpha, rel=1e-12)


@pytest.mark.parametrize("n", [2, 10, 20])
def test_default_params_equal_pycma_where_pycma_uses_the_same_formulas(n):
    """Recombination weights (with the active negative part), mu_eff, c_c, c_1 and c_mu are the
    same as pycma's; c_sigma / d_sigma follow [H16] (pycma 4 uses its own CSA constants)."""
    cma = pytest.importorskip("cma")
    es = cma.CMAEvolutionStrategy(n * [0.0], 1.0, {"verbose": -9})
    with x64():
        p = cmaes_default_params(n)
    assert es.popsize == p.weights.shape[0]
    np.testing.assert_allclose(np.asarray(p.weights), np.asarray(es.sp.weights), atol=1e-14)
    assert float(p.mu_eff) == pytest.approx(es.sp.weights.mueff, rel=1e-12)
    for ours, theirs in [(p.c_c, es.sp.cc), (p.c_1, es.sp.c1), (p.c_mu, es.sp.cmu)]:
        assert float(ours) == pytest.approx(theirs, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# the update against an independent numpy transcription of [H16] Appendix A
# ---------------------------------------------------------------------------------------------
def _reference_tell(s, X, f, p, n):
    """One CMA-ES update in plain numpy (float64), written from the tutorial's equations."""
    w = np.asarray(p["weights"])
    order = np.argsort(f, kind="stable")
    y = (X[order] - s["mean"]) / s["sigma"]
    yw = np.sum(np.maximum(w, 0)[:, None] * y, axis=0)
    m = s["mean"] + p["c_m"] * s["sigma"] * yw
    ev, B = np.linalg.eigh(s["C"])
    Cis = B @ np.diag(ev**-0.5) @ B.T
    cs, ds, cc, c1, cmu, mueff = (p[k] for k in ("c_sigma", "d_sigma", "c_c", "c_1", "c_mu",
                                                 "mu_eff"))
    ps = (1 - cs) * s["p_sigma"] + math.sqrt(cs * (2 - cs) * mueff) * Cis @ yw
    chin = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
    sigma = s["sigma"] * math.exp(min(1.0, cs / ds * (np.linalg.norm(ps) / chin - 1)))
    g = s["g"]
    hs = float(np.linalg.norm(ps) / math.sqrt(1 - (1 - cs) ** (2 * (g + 1)))
               < (1.4 + 2 / (n + 1)) * chin)
    pc = (1 - cc) * s["p_c"] + hs * math.sqrt(cc * (2 - cc) * mueff) * yw
    wo = np.array([wi if wi >= 0 else wi * n / np.sum((Cis @ yi) ** 2) for wi, yi in zip(w, y)])
    dh = (1 - hs) * cc * (2 - cc)
    C = ((1 + c1 * dh - c1 - cmu * w.sum()) * s["C"] + c1 * np.outer(pc, pc)
         + cmu * sum(wi * np.outer(yi, yi) for wi, yi in zip(wo, y)))
    fs = np.sort(f)
    if fs[0] == fs[math.ceil(0.7 * len(f)) - 1]:
        sigma *= math.exp(0.2 + cs / ds)
    return dict(mean=m, sigma=sigma, C=C, p_sigma=ps, p_c=pc, g=g + 1)


def test_tell_equals_reference_transcription_over_generations():
    n = 4
    rot = rotated_ellipsoid(n, seed=3, condition=1e3)
    with x64():
        es = cmaes(n)
        p = es.default_params()
        pd = {k: np.asarray(v, dtype=np.float64) for k, v in p._asdict().items()}
        state = es.init(jnp.array([1.0, -2.0, 0.5, 3.0]), 0.7, p)
        ref = dict(mean=np.array([1.0, -2.0, 0.5, 3.0]), sigma=0.7, C=np.eye(n),
                   p_sigma=np.zeros(n), p_c=np.zeros(n), g=0)
        ask, tell = jax.jit(es.ask), jax.jit(es.tell)
        for g in range(40):
            X = np.asarray(ask(jax.random.PRNGKey(g), state, p))
            f = rot(X)
            state = tell(state, X, f, p)
            ref = _reference_tell(ref, X, f, pd, n)
            for k in ("mean", "C", "p_sigma", "p_c"):
                np.testing.assert_allclose(np.asarray(getattr(state, k)), ref[k], rtol=1e-9,
                                           atol=1e-12 * np.max(np.abs(ref[k])), err_msg=k)
            assert float(state.sigma) == pytest.approx(ref["sigma"], rel=1e-10)
            ev = np.linalg.eigvalsh(ref["C"])
            np.testing.assert_allclose(np.sort(np.asarray(state.D) ** 2), ev, rtol=1e-8)
        assert int(state.generation) == 40 and int(state.evals) == 40 * es.batch


def test_ask_samples_from_sigma2_C():
    """x_k = m + sigma B D z_k, Eqs. (38)-(40): sample mean and covariance match."""
    n = 3
    with x64():
        es = cmaes(n, popsize=200000)
        p = es.default_params()
        A = np.array([[2.0, 0.3, 0.0], [0.3, 1.0, -0.4], [0.0, -0.4, 0.5]])
        ev, B = np.linalg.eigh(A)
        s0 = es.init(jnp.array([1.0, 2.0, 3.0]), 0.5, p)
        s0 = s0._replace(C=jnp.asarray(A), B=jnp.asarray(B), D=jnp.asarray(np.sqrt(ev)))
        X = np.asarray(es.ask(jax.random.PRNGKey(0), s0, p))
    assert X.shape == (200000, 3)
    np.testing.assert_allclose(X.mean(0), [1, 2, 3], atol=0.01)
    np.testing.assert_allclose(np.cov(X.T), 0.25 * A, atol=0.01)


def test_vector_sigma0_sets_initial_coordinate_scales():
    with x64():
        es = cmaes(3)
        p = es.default_params()
        s = es.init(jnp.zeros(3), jnp.array([0.1, 1.0, 10.0]), p)
    assert float(s.sigma) == pytest.approx(1.0)
    np.testing.assert_allclose(float(s.sigma) * np.sqrt(np.diag(np.asarray(s.C))), [0.1, 1, 10])


# ---------------------------------------------------------------------------------------------
# jit, vmap, no recompilation on a changed hyper-parameter
# ---------------------------------------------------------------------------------------------
def test_vmapped_runs_equal_independent_runs_and_converge():
    """4 independent runs on the sphere in one vmapped ask/tell equal 4 separate runs."""
    n, runs, gens = 3, 4, 120
    with x64():
        es = cmaes(n)
        p = es.default_params()
        x0 = jnp.asarray(np.random.default_rng(0).uniform(-3, 3, (runs, n)))
        states = jax.vmap(es.init, in_axes=(0, None, None))(x0, 1.0, p)
        vask = jax.jit(jax.vmap(es.ask, in_axes=(0, 0, None)))
        vtell = jax.jit(jax.vmap(es.tell, in_axes=(0, 0, 0, None)))
        ask, tell = jax.jit(es.ask), jax.jit(es.tell)
        singles = [es.init(x0[i], 1.0, p) for i in range(runs)]
        for g in range(gens):
            keys = jax.random.split(jax.random.PRNGKey(g), runs)
            X = vask(keys, states, p)  # (runs, lambda, n): one batched evaluation
            assert X.shape == (runs, es.batch, n)
            states = vtell(states, X, jnp.sum(X**2, axis=-1), p)
            for i in range(runs):
                Xi = ask(keys[i], singles[i], p)
                singles[i] = tell(singles[i], Xi, jnp.sum(Xi**2, axis=-1), p)
        for i in range(runs):
            np.testing.assert_allclose(np.asarray(states.mean[i]), np.asarray(singles[i].mean),
                                       rtol=1e-9, atol=1e-14)
            assert float(states.best_cost[i]) == pytest.approx(float(singles[i].best_cost),
                                                               rel=1e-9)
        assert np.all(np.asarray(states.best_cost) < 1e-10)


def test_runs_driven_together_equal_separate_runs_and_share_each_call():
    """minimize_many: one cost_fn call per round carries every running optimisation's
    population, and each run is exactly the run minimize gives alone (own budget, restarts)."""
    configs = [dict(x0=np.full(3, 2.0), sigma0=0.5, seed=1, max_evals=300),
               dict(x0=np.full(3, -1.0), sigma0=0.3, seed=2, max_evals=500, restarts="ipop",
                    ftarget=1e-6),
               dict(x0=np.full(3, 0.5), sigma0=0.2, seed=3, max_evals=120)]
    calls = []

    def f(X):
        calls.append(len(X))
        return rosenbrock(X)

    together = minimize_many(f, configs)
    n_calls = len(calls)
    alone = []
    for c in configs:
        kw = dict(c)
        alone.append(minimize(rosenbrock, kw.pop("x0"), kw.pop("sigma0"), **kw))
    for a, b in zip(together, alone):
        np.testing.assert_array_equal(a.archive.samples, b.archive.samples)
        np.testing.assert_array_equal(a.archive.costs, b.archive.costs)
        assert a.stop == b.stop and a.evals == b.evals
    # one call a round: as many calls as the longest run has generations, each carrying the
    # populations of the runs still going
    gens = [r.history.popsize for r in alone]
    assert n_calls == max(len(g) for g in gens)
    expect = [sum(int(g[t]) for g in gens if t < len(g)) for t in range(n_calls)]
    assert calls == expect and expect[0] > expect[-1]


def test_vmap_over_hyperparameters_and_no_recompile():
    """Params are arguments: a changed c_1 reuses the compiled tell; a vmap over c_1 runs."""
    n = 2
    traces = []

    def counted_tell(state, X, f, p):
        traces.append(1)
        return es.tell(state, X, f, p)

    with x64():
        es = cmaes(n)
        p = es.default_params()
        tell = jax.jit(counted_tell)
        s = es.init(jnp.ones(n), 1.0, p)
        X = es.ask(jax.random.PRNGKey(0), s, p)
        f = jnp.sum(X**2, axis=1)
        a = tell(s, X, f, p)
        # a new value with the leaf's dtype (a Python float would be weakly typed: a retrace)
        b = tell(s, X, f, p._replace(c_1=jnp.asarray(0.5 * float(p.c_1), p.c_1.dtype)))
        assert len(traces) == 1
        assert not np.allclose(np.asarray(a.C), np.asarray(b.C))
        c1s = jnp.asarray([0.05, 0.1, 0.2])
        ps = p._replace(c_1=c1s)
        axes = p._replace(**{k: None for k in p._fields})._replace(c_1=0)
        out = jax.jit(jax.vmap(es.tell, in_axes=(None, None, None, axes)))(s, X, f, ps)
        for i, c1 in enumerate([0.05, 0.1, 0.2]):
            one = tell(s, X, f, p._replace(c_1=jnp.asarray(c1, p.c_1.dtype)))
            np.testing.assert_allclose(np.asarray(out.C[i]), np.asarray(one.C), rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# non-finite costs
# ---------------------------------------------------------------------------------------------
def test_nonfinite_costs_rank_last_and_tell_is_rank_invariant():
    n = 5
    with x64():
        es = cmaes(n, popsize=12)
        p = es.default_params()
        s = es.init(jnp.zeros(n), 1.0, p)
        X = es.ask(jax.random.PRNGKey(1), s, p)
        f = np.asarray(sphere(np.asarray(X)))
        bad = np.argsort(f)[-4:]  # the 4 worst become nan / inf / -inf / inf
        f_bad = f.copy()
        f_bad[bad] = [np.nan, np.inf, -np.inf, np.inf]
        f_big = f.copy()
        f_big[bad] = 1e300  # same ranks as "+inf", ties broken by index
        tell = jax.jit(es.tell)
        a = tell(s, X, f_bad, p)
        b = tell(s, X, f_big, p)
        c = tell(s, X, np.exp(f) * 7.0 - 3.0, p)  # monotone transform: same ranks
        d = tell(s, X, f, p)
    for leaf in a:
        assert np.all(np.isfinite(np.asarray(leaf)))
    for k in ("mean", "C", "sigma", "p_sigma", "p_c"):
        np.testing.assert_allclose(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)), rtol=1e-14)
        np.testing.assert_allclose(np.asarray(getattr(c, k)), np.asarray(getattr(d, k)), rtol=1e-14)
    assert float(a.best_cost) == pytest.approx(f.min())


def test_all_nonfinite_generation_widens_sigma_and_stays_finite():
    with x64():
        es = cmaes(3)
        p = es.default_params()
        s = es.init(jnp.zeros(3), 1.0, p)
        X = es.ask(jax.random.PRNGKey(0), s, p)
        s1 = jax.jit(es.tell)(s, X, jnp.full(es.batch, jnp.nan), p)
    assert all(np.all(np.isfinite(np.asarray(v))) for v in s1 if v is not s1.best_cost)
    assert float(s1.best_cost) == math.inf
    assert float(s1.sigma) > 1.0  # flat-fitness escape, [H16] Appendix C


def test_minimize_through_a_region_of_fallen_gaits():
    """On the way from -2 to the optimum at +1 lies a band where every cost is nan, and
    everywhere a pseudo-random fifth of the samples 'fall' (inf); the optimum is reached, the
    archive stores those costs as +inf, nothing is NaN."""
    def cost(X):
        f = sphere(X - 1.0)
        f = np.where((X[:, 0] > -1.2) & (X[:, 0] < -0.8), np.nan, f)
        falls = np.modf(np.abs(np.sum(X, axis=1)) * 1e4)[0] < 0.2
        return np.where(falls, np.inf, f)

    res = minimize(cost, np.full(4, -2.0), 1.0, ftarget=1e-9, seed=2)
    assert res.cost <= 1e-9 and res.stop == ("ftarget",)
    assert not np.any(np.isnan(res.archive.costs))
    assert np.any(np.isinf(res.archive.costs))
    assert np.all(np.isfinite(res.history.sigma)) and np.all(np.isfinite(res.history.mean))


# ---------------------------------------------------------------------------------------------
# the driver: archive, history, determinism, precision scoping
# ---------------------------------------------------------------------------------------------
def test_archive_keeps_every_sample_and_history_every_generation():
    seen = []

    def cost(X):
        seen.append(np.array(X))
        return rosenbrock(X)

    res = minimize(cost, np.zeros(3), 0.3, restarts="ipop", max_restarts=1,
                   termination=Termination(max_generations=30), seed=5)
    a, h = res.archive, res.history
    allx = np.concatenate(seen)
    assert a.samples.shape == (res.evals, 3) == allx.shape
    np.testing.assert_array_equal(a.samples, allx)
    np.testing.assert_allclose(a.costs, rosenbrock(a.samples))
    assert [r.popsize for r in res.runs] == [7, 14]  # 4 + floor(3 ln 3), doubled
    assert [r.stop for r in res.runs] == [("max_generations",), ("max_generations",)]
    assert res.stop == ("max_generations", "max_restarts")
    assert np.array_equal(np.unique(a.restart), [0, 1])
    assert np.sum(a.restart == 0) == 30 * 7 and np.sum(a.restart == 1) == 30 * 14
    assert a.generation.max() == 29 and res.generations == 60 == len(h.best)
    assert h.mean.shape == (60, 3) and np.all(h.condition >= 1)
    assert np.array_equal(h.evals, np.cumsum(h.popsize))
    assert np.all(np.diff(h.best_so_far) <= 0)
    assert res.cost == a.costs.min() and np.array_equal(res.x, a.samples[np.argmin(a.costs)])


def test_same_seed_same_run_and_x64_is_scoped():
    dtypes = []

    def cost(X):
        dtypes.append(jnp.zeros(1).dtype)  # what a float32 MJX rollout would see
        return sphere(X)

    before = bool(jax.config.jax_enable_x64)
    r1 = minimize(cost, np.ones(3), 0.5, termination=Termination(max_generations=20), seed=7)
    r2 = minimize(cost, np.ones(3), 0.5, termination=Termination(max_generations=20), seed=7)
    assert bool(jax.config.jax_enable_x64) == before
    assert set(dtypes) == {jnp.zeros(1).dtype}
    np.testing.assert_array_equal(r1.archive.samples, r2.archive.samples)
    r3 = minimize(sphere, np.ones(3), 0.5, termination=Termination(max_generations=20), seed=8)
    assert not np.array_equal(r1.archive.samples, r3.archive.samples)
    r4 = minimize(sphere, np.ones(3), 0.5, ftarget=1e-4, precision="float32")
    assert r4.cost <= 1e-4


# ---------------------------------------------------------------------------------------------
# termination
# ---------------------------------------------------------------------------------------------
def test_sphere_without_target_stops_on_a_pycma_tolerance():
    res = minimize(sphere, np.ones(4), 1.0, seed=0)
    assert len(res.stop) >= 1 and set(res.stop) <= {"tolfun", "tolx", "tolfunhist", "noeffectcoord",
                                                    "noeffectaxis"}
    assert res.cost < 1e-11


def test_global_budgets():
    r = minimize(sphere, np.ones(5), 1.0, max_evals=100)
    assert r.stop[-1] == "max_evals" and 100 <= r.evals < 100 + 8
    r = minimize(sphere, np.ones(5), 1.0, ftarget=1e-3)
    assert r.stop == ("ftarget",) and r.cost <= 1e-3
    r = minimize(sphere, np.ones(2), 1.0, termination=Termination(max_generations=7))
    assert r.stop == ("max_generations",) and r.generations == 7

    def slow(X):
        time.sleep(0.02)
        return sphere(X)

    t = time.monotonic()
    r = minimize(slow, np.ones(2), 1.0, timeout=0.2, restarts="ipop")
    assert r.stop[-1] == "timeout" and time.monotonic() - t < 10.0  # (compile included)
    r = minimize(sphere, np.ones(2), 1.0, callback=lambda info: info.generation == 4)
    assert r.stop[-1] == "callback" and r.generations == 5


def test_flat_cost_stops_with_tolflatfitness():
    r = minimize(lambda X: np.full(len(X), np.inf), np.zeros(3), 0.1)
    assert r.stop == ("tolflatfitness",) and r.generations == 4
    assert math.isinf(r.cost)


def _fake_state(n, sigma=1.0, D=None, C=None, mean=None, p_c=None):
    from types import SimpleNamespace

    D = np.ones(n) if D is None else np.asarray(D, float)
    C = np.diag(D**2) if C is None else C
    return SimpleNamespace(mean=np.zeros(n) if mean is None else mean, sigma=sigma, C=C,
                           D=D, B=np.eye(n), p_c=np.zeros(n) if p_c is None else p_c)


def test_monitor_tests_one_by_one():
    n, lam = 3, 7
    f = np.arange(lam, dtype=float)
    off = Termination(max_generations=math.inf, tolx=0, tolfun=0, tolfunhist=0,
                      tolstagnation=0, tolconditioncov=0, tolflatfitness=0, tolfacupx=0,
                      tolupsigma=0, noeffectaxis=False, noeffectcoord=False)
    import dataclasses as dc

    def mon(**kw):
        return RunMonitor(dc.replace(off, **kw), n, lam, np.ones(n), 1.0)

    assert mon().update(f, _fake_state(n)) == []
    assert mon(tolconditioncov=1e14).update(f, _fake_state(n, D=[1, 1, 1e8])) == ["tolconditioncov"]
    assert mon(tolx=1e-11).update(f, _fake_state(n, sigma=1e-12)) == ["tolx"]
    assert mon(tolx=1e-11).update(f, _fake_state(n, sigma=1e-12, p_c=np.full(n, 100.0))) == []
    assert mon(tolfacupx=1e3).update(f, _fake_state(n, sigma=2e3)) == ["tolfacupx"]
    assert mon(noeffectcoord=True).update(f, _fake_state(n, sigma=1e-30,
                                                          mean=np.full(n, 1.0))) == ["noeffectcoord"]
    assert mon(noeffectaxis=True).update(f, _fake_state(n, sigma=1e-30,
                                                         mean=np.full(n, 1.0))) == ["noeffectaxis"]
    assert mon(tolfun=1e-11).update(np.full(lam, 3.0), _fake_state(n)) == ["tolfun"]
    m = mon(tolflatfitness=3)
    flat = np.array([1.0] * 6 + [2.0])
    assert [m.update(flat, _fake_state(n)) for _ in range(4)][-1] == ["tolflatfitness"]
    m = mon(tolfunhist=1e-12)
    out = [m.update(np.concatenate([[5.0], f[1:] + 10]), _fake_state(n)) for _ in range(10)]
    assert out[8] == [] and out[9] == ["tolfunhist"]
    m = mon(tolstagnation=20)
    out = [m.update(f + 1.0 + 1e-3 * (g % 3), _fake_state(n)) for g in range(20)]
    assert out[18] == [] and out[19] == ["tolstagnation"]
    m = mon(tolstagnation=20)
    out = [m.update(f + 100.0 - g, _fake_state(n)) for g in range(25)]  # steady progress
    assert all(o == [] for o in out)
    r = RunMonitor(Termination(), n, lam, np.ones(n), 1.0)
    assert r.t.max_generations == int(100 + 150 * 36 / math.sqrt(7))
    assert r.t.tolstagnation == int(100 + 100 * 3**1.5 / 7)


# ---------------------------------------------------------------------------------------------
# restarts
# ---------------------------------------------------------------------------------------------
def test_ipop_doubles_the_population_and_solves_rastrigin_2d():
    res = minimize(rastrigin, np.array([3.0, -2.0]), 2.0, restarts="ipop", ftarget=1e-8, seed=0)
    assert res.cost <= 1e-8
    assert [r.popsize for r in res.runs] == [6 * 2**i for i in range(len(res.runs))]
    assert all(r.regime == ("first" if r.index == 0 else "ipop") for r in res.runs)


def test_bipop_interleaves_small_and_large_runs():
    res = minimize(rastrigin, lambda rng: rng.uniform(-4, 4, 2), 2.0, restarts="bipop",
                   max_restarts=2, seed=1)
    regimes = [r.regime for r in res.runs]
    assert regimes[0] == "first" and "small" in regimes and regimes.count("large") == 2
    assert res.stop[-1] == "max_restarts"
    lam0 = 6
    large_sizes = [r.popsize for r in res.runs if r.regime == "large"]
    assert large_sizes == [lam0 * 2, lam0 * 4]
    assert regimes[1] == "large"  # the first run counts as small (as in pycma)
    last_large = lam0
    small_budget = large_budget = 0
    for r in res.runs:
        if r.regime == "small":
            assert small_budget < large_budget  # a small run starts only while cheaper
            assert lam0 <= r.popsize <= last_large
            assert 2.0 * 1e-2 - 1e-12 <= r.sigma0 <= 2.0 + 1e-12
            assert r.evals <= 0.5 * large_budget + r.popsize
            small_budget += r.evals
        elif r.regime == "large":
            assert small_budget >= large_budget
            assert r.sigma0 == pytest.approx(2.0)
            last_large = r.popsize
            large_budget += r.evals
        else:
            small_budget += r.evals
    # x0 drawn anew per run: the first generations' means differ between runs
    h = res.history
    starts = h.mean[h.generation == 0]
    assert len(np.unique(np.round(starts, 6), axis=0)) == len(res.runs)


# ---------------------------------------------------------------------------------------------
# bounds
# ---------------------------------------------------------------------------------------------
BOX = make_box(([-1.0, 0.0, -np.inf, 2.0], [1.0, 10.0, 5.0, np.inf]), 4)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=4, max_size=4))
def test_pheno_always_inside_the_box(x):
    y = to_pheno(BOX, np.asarray(x))
    assert np.all(y >= BOX.lo) and np.all(y <= BOX.hi)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=4, max_size=4))
def test_geno_inverts_pheno(u):
    lo = np.where(np.isfinite(BOX.lo), BOX.lo, BOX.hi - 50)
    hi = np.where(np.isfinite(BOX.hi), BOX.hi, BOX.lo + 50)
    y = lo + np.asarray(u) * (hi - lo)
    np.testing.assert_allclose(to_pheno(BOX, to_geno(BOX, y)), y, atol=1e-12, rtol=1e-12)


def test_transform_is_identity_inside_continuous_and_c1():
    box = make_box(([0.0], [1.0]), 1)
    x = np.linspace(0.05, 0.95, 11)[:, None]
    np.testing.assert_array_equal(to_pheno(box, x), x)
    xs = np.linspace(-5, 5, 200001)[:, None]
    y = to_pheno(box, xs)[:, 0]
    assert np.max(np.abs(np.diff(y))) < 1e-4  # continuous
    dy = np.diff(y) / np.diff(xs[:, 0])
    assert np.max(np.abs(np.diff(dy))) < 1e-3  # slope continuous too (C^1)
    assert np.all(np.abs(dy) <= 1 + 1e-9)
    # periodic: the fold has period 2 (1 + 2 * 0.05)
    np.testing.assert_allclose(to_pheno(box, xs + 2.2), to_pheno(box, xs), atol=1e-9)
    jy = jax.jit(lambda v: to_pheno(box, v, xp=jnp))(jnp.asarray(xs[::1000]))
    np.testing.assert_allclose(np.asarray(jy), y[::1000][:, None], atol=1e-6)


def test_bounded_minimum_on_the_bound_is_found_and_samples_stay_inside():
    lo, hi = np.array([-1.0, -1.0, 0.0]), np.array([1.0, 0.5, 3.0])
    res = minimize(lambda X: sphere(X - np.array([2.0, 0.0, -1.0])), np.array([0.0, 0.0, 1.0]),
                   0.5, bounds=(lo, hi), seed=3, ftarget=1.0 + 1.0 + 1e-9)
    np.testing.assert_allclose(res.x, [1.0, 0.0, 0.0], atol=1e-4)
    assert np.all(res.archive.samples >= lo) and np.all(res.archive.samples <= hi)
    res = minimize(lambda X: sphere(X - 2.0), np.zeros(2), 0.5, bounds=(None, [1.0, 10.0]),
                   seed=0)
    np.testing.assert_allclose(res.x, [1.0, 2.0], atol=1e-5)


# ---------------------------------------------------------------------------------------------
# bad input: one-line UserErrors that name the problem
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, words", [
    (dict(bounds=([0.0, 1.0], [1.0, 1.0])), ["'ellipse.lag'", "lower bound 1 >= upper bound 1"]),
    (dict(bounds=([0.0, 2.0], [1.0, 1.0])), ["'ellipse.lag'", ">="]),
    (dict(bounds=([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])), ["3 lower bounds", "2 parameters"]),
    (dict(sigma0=0.0), ["sigma0", "positive", "0"]),
    (dict(sigma0=-0.5), ["sigma0", "positive", "-0.5"]),
    (dict(sigma0=[0.1, float("nan")]), ["sigma0", "finite"]),
    (dict(x0=np.zeros(0)), ["dimension", "at least 1"]),
    (dict(x0=[0.5, 5.0], bounds=([0, 0], [1, 1])), ["'ellipse.lag'", "outside", "[0, 1]"]),
    (dict(popsize=1), ["population size", "at least 2", "1"]),
    (dict(restarts="sometimes"), ["restarts", "'sometimes'"]),
    (dict(params={"c_2": 0.1}), ["unknown hyper-parameter", "'c_2'"]),
])
def test_bad_input_gives_one_line_user_errors(kwargs, words):
    args = dict(x0=np.array([0.5, 0.5]), sigma0=0.1, names=["ellipse.period", "ellipse.lag"])
    args.update(kwargs)
    with pytest.raises(UserError) as e:
        minimize(sphere, **args)
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_pure_constructor_rejects_bad_sizes():
    for kw, word in [(dict(n=0), "dimension"), (dict(n=3, popsize=1), "population size"),
                     (dict(n=3, popsize=4, mu=5), "mu")]:
        with pytest.raises(UserError, match=word):
            cmaes(**kw)


# ---------------------------------------------------------------------------------------------
# evaluations to reach 1e-8 against pycma (median of seeds within 1.5 x pycma's)
# ---------------------------------------------------------------------------------------------
CASES = {
    # name: (function factory, x0 half-width, sigma0, restarts)
    "sphere": (lambda n: sphere, 5.0, 2.0, "ipop"),
    "rosenbrock": (lambda n: rosenbrock, 2.0, 0.5, "ipop"),
    "ellipsoid": (lambda n: rotated_ellipsoid(n, seed=0), 5.0, 2.0, "ipop"),
    "rastrigin": (lambda n: rastrigin, 4.0, 2.0, "ipop"),
}


@pytest.mark.parametrize("name, n, seeds", [
    ("sphere", 2, 5), ("rosenbrock", 2, 5), ("ellipsoid", 2, 5), ("rastrigin", 2, 5),
    ("sphere", 10, 3), ("ellipsoid", 10, 3),
])
def test_evaluations_to_1e8_within_1p5_of_pycma(name, n, seeds):
    pytest.importorskip("cma")
    make, width, sigma0, restarts = CASES[name]
    f = make(n)
    ours, theirs = [], []
    for s in range(seeds):
        x0 = np.random.default_rng(1000 + s).uniform(-width, width, n)
        theirs.append(pycma_evals_to_target(f, x0, sigma0, seed=s, target=1e-8,
                                            restarts=restarts, max_evals=2e5))
        res = minimize(f, x0, sigma0, restarts=restarts, ftarget=1e-8, max_evals=2e5, seed=s)
        ours.append(evals_to_target(res.archive.costs, 1e-8))
    assert np.all(np.isfinite(ours)), ours
    assert np.median(ours) <= 1.5 * np.median(theirs), (ours, theirs)
