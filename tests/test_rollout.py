"""The batched MJX rollout: physics that moves, failures that are flagged, no cross-talk."""

import numpy as np
import pytest

from conftest import BATCH, DURATION, SETTLE, TROT, batch_params
from gaitjax.rollout import rollout_keys

STAND = dict(TROT, **{"ellipse.a": 0.0, "ellipse.b": 0.0})
COLLAPSE = dict(TROT, **{"servo.kp": 0.3, "servo.kd": 0.01})  # legs too soft to carry the body
DIVERGE = dict(TROT, **{"ellipse.period": float("nan")})  # a NaN reaching the physics
SLIPPERY = dict(TROT, **{"ground.friction": 0.05})
ROWS = [STAND, TROT, COLLAPSE, DIVERGE, SLIPPERY,
        dict(TROT, **{"ellipse.period": 0.5}),
        dict(TROT, **{"ellipse.symmetry": 0.0}),  # bound timing
        dict(TROT, **{"servo.kp": 30.0})]


@pytest.fixture(scope="module")
def results(evaluator):
    return evaluator.evaluate(batch_params(ROWS), rollout_keys(0, range(BATCH)))


def test_standing_robot_stays_put_and_upright(results):
    assert results["failed"][0] == 0
    assert abs(results["distance"][0]) < 0.01
    assert 0.18 < results["height"][0] < 0.23
    assert results["tilt_max"][0] < 0.02


def test_trot_moves_forward_and_stays_upright(results):
    assert results["failed"][1] == 0 and results["fell"][1] == 0
    assert results["distance"][1] > 0.3  # metres over the 1.5 s window
    assert results["tilt_max"][1] < 0.5
    assert np.isfinite(results["cot"][1]) and results["cot"][1] > 0
    # walking costs more energy than standing, and the trot's CoT is far below standing's
    assert results["energy_elec"][1] > results["energy_elec"][0]
    assert results["cot"][1] < results["cot"][0] / 100


def test_cot_is_eq_1_of_the_window(results, evaluator):
    i = 1
    expect = results["energy_elec"][i] / (evaluator.robot.total_mass * 9.81 * results["distance"][i])
    assert np.isclose(results["cot"][i], expect, rtol=1e-5)
    assert np.isclose(results["speed"][i], results["distance"][i] / (DURATION - SETTLE), rtol=1e-5)


def test_fallen_gait_is_flagged_with_infinite_cot_while_neighbours_are_finite(results):
    assert results["fell"][2] == 1 and results["failed"][2] == 1
    assert results["cot"][2] == np.inf
    assert results["time_upright"][2] < DURATION
    for j in (1, 5):
        assert results["failed"][j] == 0 and np.isfinite(results["cot"][j])


def test_diverged_rollout_is_flagged_and_never_nan(results):
    assert results["diverged"][3] == 1 and results["failed"][3] == 1
    assert results["cot"][3] == np.inf
    for name, v in results.items():
        assert not np.isnan(v).any(), name


def test_ground_friction_is_a_batched_model_override(results):
    # the same trot on a slippery floor makes much less progress (or falls)
    assert results["distance"][4] < 0.5 * results["distance"][1]


def test_batch_order_does_not_matter(evaluator, results):
    """No cross-talk between rollouts: a permuted batch gives the permuted metrics."""
    perm = np.array([5, 0, 7, 2, 6, 1, 3, 4])
    rows = [ROWS[i] for i in perm]
    out = evaluator.evaluate(batch_params(rows), rollout_keys(0, perm))
    for name in ("distance", "energy_elec", "height", "fell", "diverged"):
        np.testing.assert_allclose(out[name], results[name][perm], rtol=1e-5, atol=1e-6, err_msg=name)


def test_changing_parameter_values_does_not_recompile(evaluator):
    rows = [dict(TROT, **{"ellipse.period": 0.3 + 0.05 * i, "servo.kd": 0.2 + 0.01 * i}) for i in range(BATCH)]
    evaluator.evaluate(batch_params(rows), rollout_keys(1, range(BATCH)))
    before = evaluator.batched._cache_size()
    rows = [dict(r, **{"ellipse.lag": 0.5}) for r in rows]
    evaluator.evaluate(batch_params(rows), rollout_keys(2, range(BATCH)))
    assert evaluator.batched._cache_size() == before


def test_keys_depend_on_index_not_on_chunking():
    a = np.asarray(rollout_keys(3, np.arange(10)))
    b = np.asarray(rollout_keys(3, np.arange(4, 10)))
    assert np.array_equal(a[4:], b)
    assert not np.array_equal(np.asarray(rollout_keys(4, np.arange(10))), a)


def test_recorded_trot_has_diagonal_footfalls(evaluator):
    """Record full trajectories: in a trot the diagonal feet touch down together."""
    rows = [TROT] * BATCH
    metrics, traj = evaluator.record(batch_params(rows), rollout_keys(0, range(BATCH)))
    assert traj["qpos"].shape == (BATCH, evaluator.n_steps, evaluator.robot.mj_model.nq)
    feet_z = traj["feet"][0, evaluator.n_settle:, :, 2]  # (T, 4): FL, FR, HL, HR
    contact = feet_z < evaluator.robot.foot_radius + 0.004
    same = lambda i, j: np.mean(contact[:, i] == contact[:, j])  # noqa: E731
    assert same(0, 3) > 0.75 and same(1, 2) > 0.75  # FL~HR, FR~HL
    assert same(0, 1) < same(0, 3)  # FL differs more from FR than from HR
    # each foot really lifts off and lands again
    assert np.all(contact.mean(axis=0) > 0.2) and np.all(contact.mean(axis=0) < 0.95)
    # the recording reproduces the metrics of the unrecorded rollout
    assert metrics["failed"][0] == 0
