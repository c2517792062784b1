"""The horizon script (``benchmarks/minitaur_horizon.py``) on a map whose falls are known: the
survival at T read from ``time_upright``, the checks that read survival alone, and the criterion's
choice of the shortest horizon that agrees with the longest."""

import math

import h5py
import numpy as np
import pytest

from conftest import benchmark_module


@pytest.fixture(scope="module")
def hz():
    with benchmark_module("minitaur_horizon") as mod:
        yield mod


def _map(path, fall_fast_at, n_rep=8, duration=20.0):
    """Two panels x 4 periods x 4 lags x n_rep. Every rollout stands the whole duration but the
    symmetric panel's fast cells (period < 0.5 s), whose replicates 0-5 fall at ``fall_fast_at``
    s (six of eight: stable before, unstable after) and the antisymmetric panel's lag-0 cells,
    which fall at once."""
    period = np.array([0.3, 0.4, 0.6, 0.8])
    lag = np.array([0.0, 0.5, 1.0, 1.5]) * math.pi
    tu = np.full((2, 4, 4, n_rep), duration)
    tu[0, period < 0.5, :, :6] = fall_fast_at
    tu[1, :, 0, :] = 0.3
    failed = tu < duration
    with h5py.File(path, "w") as f:
        f["ellipse.symmetry"] = np.array([b"symmetric", b"antisymmetric"])
        f["ellipse.period"] = period
        f["ellipse.lag"] = lag
        f["replicate"] = np.arange(n_rep)
        f["time_upright"] = tu.astype(np.float32)
        f["failed"] = failed.astype(np.int8)
        f["diverged"] = np.zeros_like(failed, dtype=np.int8)
        f["done"] = np.ones_like(failed, dtype=np.int8)
        f.attrs["duration"] = duration
    return path


def test_survival_at_each_horizon_and_the_criterion(hz, tmp_path):
    t = hz.horizon_table(str(_map(tmp_path / "m.h5", fall_fast_at=7.0)), [5, 10, 15, 20])
    rows = {r["t"]: r for r in t["rows"]}
    sym5, sym10 = rows[5]["panels"]["symmetric"], rows[10]["panels"]["symmetric"]
    # at 5 s the fast cells (2 periods x 4 lags) still stand; from 10 s they do not
    assert sym5["stable"] == 16 and sym10["stable"] == 8
    assert sym5["unstable_below_0.5s"] == 0.0 and sym10["unstable_below_0.5s"] == 1.0
    anti = rows[20]["panels"]["antisymmetric"]
    assert anti["stable"] == 12  # the lag-0 cells fall at once, at every horizon
    assert anti["out_of_band_unstable"] == pytest.approx(2 / 4)  # lags 0 (falls), 1.5 pi (stands)
    assert anti["in_band_stable"] == 1.0
    # 5 s misclassifies 8 of 32 cells (75 %), 10 s none: the criterion picks 10 s
    assert rows[5]["agree_with_last"] == pytest.approx(0.75)
    assert rows[10]["agree_with_last"] == 1.0 and t["chosen"] == 10


def test_falls_after_the_longest_horizon_asked_leave_the_shortest_chosen(hz, tmp_path):
    t = hz.horizon_table(str(_map(tmp_path / "m.h5", fall_fast_at=18.0)), [5, 10, 15])
    assert t["chosen"] == 5 and all(r["agree_with_last"] == 1.0 for r in t["rows"])


def test_bad_input_is_one_line_and_status_2(hz, tmp_path, capsys):
    path = str(_map(tmp_path / "m.h5", fall_fast_at=7.0))
    assert hz.main([path, "--at", "5,40"]) == 2
    assert "its horizon is 20 s" in capsys.readouterr().err
    assert hz.main([str(tmp_path / "nope.h5")]) == 2
    assert hz.main([path, "--at", "five"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("minitaur_horizon: error: ") for e in err)
