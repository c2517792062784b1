"""The trot-lag script's vertex and interval (``benchmarks/minitaur_trot_lag.py``) on lag lines
whose optimum is known: the fit finds it, its interval covers it, and the rule's exclusions hold."""

import math

import numpy as np
import pytest

from conftest import benchmark_module


@pytest.fixture(scope="module")
def tl():
    with benchmark_module("minitaur_trot_lag") as mod:
        yield mod


def _line(center, n_rep=8, noise=0.2, seed=0):
    rng = np.random.default_rng(seed)
    lag = np.linspace(0.7, 1.5, 17) * math.pi
    cot = 8.0 + 3.0 * (lag[:, None] - center) ** 2 + noise * rng.standard_normal((lag.size, n_rep))
    return lag, cot, np.ones_like(cot, dtype=bool)


@pytest.mark.parametrize("center", [0.9 * math.pi, 1.1 * math.pi])
def test_vertex_found_and_covered(tl, center):
    lag, cot, ok = _line(center)
    r = tl.fit_line(lag, cot, ok, (0.7 * math.pi, 1.5 * math.pi), 300, np.random.default_rng(1))
    lo, hi = r["interval"]
    assert lo <= center <= hi
    assert abs(r["vertex"] - center) < 0.05 * math.pi
    assert tl.side(r["interval"]) == ("below pi" if center < math.pi else "above pi")


def test_cells_that_mostly_fail_do_not_count(tl):
    lag, cot, ok = _line(1.1 * math.pi)
    # the cells near the true optimum survive one replicate in eight: the fit must go without them
    near = np.abs(lag - 1.1 * math.pi) < 0.12 * math.pi
    ok[near, 1:] = False
    cot[near, 0] = 1.0  # a lucky survivor far below the curve, which would drag the vertex
    r = tl.fit_line(lag, cot, ok, (0.7 * math.pi, 1.5 * math.pi), 100, np.random.default_rng(2))
    assert r["cells"] == lag.size - near.sum()
    assert r["best_lag"] is not None and not near[np.argmin(np.abs(lag - r["best_lag"]))]


def test_no_vertex_when_the_line_is_concave_or_short(tl):
    lag, cot, ok = _line(1.1 * math.pi)
    r = tl.fit_line(lag, -cot, ok, (0.7 * math.pi, 1.5 * math.pi), 50, np.random.default_rng(3))
    assert r["vertex"] is None and r["interval"] is None
    ok[4:] = False
    r = tl.fit_line(lag, cot, ok, (0.7 * math.pi, 1.5 * math.pi), 50, np.random.default_rng(3))
    assert r["cells"] == 4 and r["vertex"] is None
