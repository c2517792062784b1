"""Biped in MJX: the sensor-based gait generator walking, selecting and falling defensively in
one compiled batched rollout (biped + sbg, 5 s, batch 6; one compile for the module)."""

import math

import numpy as np
import pytest

from gaitjax.rollout import rollout_keys

DURATION, BATCH = 5.0, 6
SLOPE = math.radians(5.0)
EVERYWHERE = -10.0  # course.x_switch behind the start: the second surface is the whole ground
ROWS = [
    {"sbg.mode": 0.0, "sbg.steps": 2.0},  # 0 static walk, two steps: done at 3.8 s
    {"sbg.mode": 1.0, "sbg.steps": 3.0},  # 1 static start, then two multi-phase steps
    {"sbg.mode": -1.0},  # 2 the selector on even ground
    {"sbg.mode": -1.0, "course.x_switch": EVERYWHERE, "course.slope2": SLOPE},  # 3 the selector on the slope
    {"sbg.mode": -1.0, "sbg.gamma_min": -0.002, "sbg.gamma_max": 0.002},  # 4 a gamma band no ZMP stays in
    {"sbg.mode": 2.0, "course.x_switch": EVERYWHERE, "course.soft2": 1.0},  # 5 pendulum gait, yielding ground
]


@pytest.fixture(scope="module")
def results():
    from gaitjax.registry import get_evaluator

    ev = get_evaluator("biped", "sbg", DURATION, 0.5)
    defaults = ev.param_set.defaults()
    names = sorted({k for r in ROWS for k in r})
    flat = {n: np.array([r.get(n, defaults[n]) for r in ROWS], np.float32) for n in names}
    return ev.evaluate(flat, rollout_keys(0, range(BATCH)))


def test_static_walk_completes_its_steps(results):
    assert results["success"][0] == 1 and results["fell"][0] == 0
    assert results["walk_time"][0] == pytest.approx(0.8 + 1.0 + 2.0, abs=0.01)  # start + 1 s swing, one 2 s step
    assert results["steps_static"][0] == 2
    assert 0.02 < results["walk_distance"][0] < 0.08  # two 0.05 m steps move the CoM about one stride


def test_multi_phase_gait_after_the_static_start(results):
    assert results["success"][1] == 1
    assert (results["steps_static"][1], results["steps_mpg"][1]) == (1, 2)
    assert results["transitions"][1] == 1
    assert results["walk_time"][1] == pytest.approx(1.8 + (0.4 + 0.525) + 0.7, abs=0.01)


def test_selector_picks_the_pendulum_gait_on_even_ground_and_the_static_walk_on_the_slope(results):
    # first cycle multi-phase, the selection at the start of the second cycle (two steps in)
    assert results["steps_mlip"][2] >= 1 and results["steps_static"][2] == 1
    assert results["steps_mlip"][3] == 0 and results["steps_static"][3] == 2  # the ZMP falls behind alpha
    assert results["fell"][2] == 0 and results["fell"][3] == 0


def test_defensive_fall_when_the_zmp_leaves_the_gamma_band(results):
    assert results["defensive"][4] == 1 and results["success"][4] == 0
    assert results["fell"][4] == 0  # the robot crouches rather than toppling
    assert results["defensive"][:4].sum() == 0


def test_supplemented_energy_is_positive_and_finite(results):
    for k in ("e_sup", "e_sup_sag", "e_sup_lat", "e_step"):
        assert np.all(np.isfinite(results[k])) and np.all(results[k] > 0)
    assert results["diverged"].sum() == 0


def test_a_sweep_stores_the_walk_metrics(tmp_path):
    """gaitjax sweep stores every metric the robot's rollout returns, the walk's included."""
    from gaitjax.registry import metrics_for
    from gaitjax.metrics.biped import WALK_METRICS

    names = [m.name for m in metrics_for("biped")]
    assert all(m.name in names for m in WALK_METRICS)
    assert len(metrics_for("minitaur")) < len(names)
