"""Every registered robot with every gait it can run goes through the one rollout: a batch is a
loop of single rollouts in any order, and new parameter values reuse the compiled function.

Short horizons (0.1 s: contact dynamics amplify the round-off between a batched and a lone
program over longer ones) and a batch of 4: one compile per robot and gait, and one more for
the lone rollout of one gait per robot model."""

import functools

import jax
import numpy as np
import pytest

from gaitjax.errors import UserError
from gaitjax.gaits import GAITS, get_gait
from gaitjax.robots import ROBOTS, get_robot
from gaitjax.robots.base import model_path
from gaitjax.rollout import Evaluator, rollout, rollout_keys

DURATION, SETTLE, B = 0.1, 0.04, 4
#: a robot brought by its own description file (models/examples/quad3.toml)
QUAD3 = str(model_path("examples/quad3.toml"))


def _pairs():
    out = []
    for rn in sorted(ROBOTS) + [QUAD3]:
        for gn in sorted(GAITS):
            try:
                get_gait(gn, get_robot(rn))
            except UserError:
                continue
            out.append((rn, gn))
    return out


PAIRS = _pairs()
#: where a lone jitted rollout is also compared with its row of the batch (a second compile):
#: the first gait of each model file, so every robot model is checked once
SINGLE = {}
for _r, _g in PAIRS:
    SINGLE.setdefault(str(get_robot(_r).path), (_r, _g))
SINGLE = set(SINGLE.values())
IDS = [f"{r.rsplit('/', 1)[-1]}-{g}" for r, g in PAIRS]


def test_every_robot_runs_some_gait():
    assert {r for r, _ in PAIRS} == set(ROBOTS) | {QUAD3}


@functools.lru_cache(maxsize=None)
def _evaluator(robot, gait):
    r = get_robot(robot)
    return Evaluator(r, get_gait(gait, r), DURATION, SETTLE)


def _rows(ev, scale):
    """B rows of flat parameters: the servo gains spread over +-10 % (times ``scale``)."""
    d = ev.param_set.defaults()
    f = 1.0 + scale * np.linspace(-0.1, 0.1, B)
    return {"servo.kp": (d["servo.kp"] * f).astype(np.float32), "servo.kd": (d["servo.kd"] * f[::-1]).astype(np.float32)}


@pytest.mark.parametrize("robot,gait", PAIRS, ids=IDS)
def test_batch_is_a_loop_of_single_rollouts_in_any_order(robot, gait):
    ev = _evaluator(robot, gait)
    rows, keys = _rows(ev, 1.0), rollout_keys(5, range(B))
    out = ev.evaluate(rows, keys)
    assert set(out) == {m.name for m in ev.metrics}
    perm = np.array([2, 0, 3, 1])
    back = ev.evaluate({k: v[perm] for k, v in rows.items()}, keys[perm])
    for name in out:
        np.testing.assert_allclose(back[name], out[name][perm], rtol=1e-5, atol=1e-6, err_msg=name)
    # the physics moved: the servo did work on the joints
    assert np.all(out["energy_elec"] > 0)
    if (robot, gait) not in SINGLE:
        return
    # one rollout, unbatched and not jitted through the evaluator, is row 1 of the batch
    one = jax.tree.map(lambda v: v[1], ev.full_params(rows, B))
    single = jax.jit(functools.partial(rollout, ev.robot, ev.gait, n_steps=ev.n_steps, n_settle=ev.n_settle,
                                       start=ev.start))(one, keys[1])
    for name in ("distance", "energy_elec", "height", "tilt_max", "failed"):
        np.testing.assert_allclose(np.asarray(single[name]), out[name][1], rtol=1e-4, atol=1e-6, err_msg=name)


@pytest.mark.parametrize("robot,gait", PAIRS, ids=IDS)
def test_new_parameter_values_do_not_recompile(robot, gait):
    ev = _evaluator(robot, gait)
    keys = rollout_keys(6, range(B))
    ev.evaluate(_rows(ev, 1.0), keys)
    before = ev.batched._cache_size()
    ev.evaluate(_rows(ev, 2.0), rollout_keys(7, range(B)))
    assert ev.batched._cache_size() == before
