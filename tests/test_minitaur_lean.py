"""The lean five-bar Minitaur (``minitaur_lean``): the shipped model with the speed levers that
hold its maps. Its model differs only where the levers say, and its gaits walk like the shipped
model's."""

import numpy as np
import pytest

from conftest import BATCH, DURATION, SETTLE, TROT, batch_params
from gaitjax.robots import get_robot
from gaitjax.rollout import rollout_keys

#: robust gaits over the box: trots of several periods and shapes, and standing
ROWS = [dict(TROT, **{"ellipse.a": 0.0, "ellipse.b": 0.0}), TROT,
        dict(TROT, **{"ellipse.period": 0.4}), dict(TROT, **{"ellipse.period": 0.28}),
        dict(TROT, **{"ellipse.lag": 0.9 * np.pi}), dict(TROT, **{"ellipse.a": 0.4}),
        dict(TROT, **{"ellipse.b": 0.15}), dict(TROT, **{"servo.kp": 30.0})]


def test_lean_model_differs_only_by_its_levers():
    a, b = get_robot("minitaur"), get_robot("minitaur_lean")
    ma, mb = a.mj_model, b.mj_model
    # the solve: 3 line-search iterations, everything else of the options the file's
    assert (ma.opt.ls_iterations, mb.opt.ls_iterations) == (6, 3)
    assert (ma.opt.timestep, ma.opt.iterations, ma.opt.solver) == (mb.opt.timestep, mb.opt.iterations, mb.opt.solver)
    # the torso corners frictionless (condim 1), the feet pyramidal condim 3, in the same order
    names = [mb.pair(i).name for i in range(mb.npair)]
    assert names == [ma.pair(i).name for i in range(ma.npair)]
    assert np.array_equal(b.foot_pair_ids, a.foot_pair_ids)
    torso = np.array([n.startswith("torso_") for n in names])
    assert torso.sum() == 4 and np.all(mb.pair_dim[torso] == 1) and np.all(ma.pair_dim[torso] == 3)
    assert np.array_equal(mb.pair_dim[~torso], ma.pair_dim[~torso]) and np.all(mb.pair_dim[~torso] == 3)
    # the motors' friction: out of the solve, and (Q2) at the file's level
    ids = np.asarray(a.act_qvel)
    assert np.all(mb.dof_frictionloss[ids] == 0.0) and np.all(ma.dof_frictionloss[ids] > 0.0)
    assert b.smooth_joint_friction == pytest.approx(float(ma.dof_frictionloss[ids[0]]))
    assert a.smooth_joint_friction == 0.0
    # the body the same
    for f in ("body_mass", "body_inertia", "dof_damping", "dof_armature", "qpos0", "actuator_ctrlrange"):
        assert np.array_equal(getattr(ma, f), getattr(mb, f)), f
    # MJX's constraint rows (a fixed size per step): 8 friction-loss rows and 3 of each torso
    # corner's 4 fewer
    from mujoco import mjx

    def rows(m):
        d = mjx.make_data(m)
        return int((d.efc_J if hasattr(d, "efc_J") else d._impl.efc_J).shape[0])

    assert rows(ma) - rows(mb) == ids.size + 3 * int(torso.sum())


@pytest.fixture(scope="module")
def pair(evaluator):
    """The same gaits and noise keys on the shipped model and on the lean one."""
    from gaitjax.registry import get_evaluator

    lean = get_evaluator("minitaur_lean", "ellipse", DURATION, SETTLE)
    p, k = batch_params(ROWS), rollout_keys(3, range(BATCH))
    return evaluator.evaluate(p, k), lean.evaluate(p, k)


def test_lean_gaits_walk_like_the_shipped_models(pair):
    a, b = pair
    assert np.array_equal(a["failed"], b["failed"]) and not a["failed"].any()
    walk = slice(1, None)  # the standing row has no speed to compare
    assert np.all(a["speed"][walk] > 0.1)
    np.testing.assert_allclose(b["speed"][walk], a["speed"][walk], rtol=0.1)
    np.testing.assert_allclose(b["cot"][walk], a["cot"][walk], rtol=0.15)
    # standing costs the same: the smooth friction holds no joint still, the servo does
    assert b["energy_elec"][0] == pytest.approx(a["energy_elec"][0], rel=0.1)
