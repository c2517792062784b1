"""The speed levers' model variants (``benchmarks/model_variants.py``): the grammar, what each
edit does to the model and to the constraint rows MJX allocates, and that the shipped robot is
left untouched. No MJX compile: only ``mjx.make_data`` and the compiled MjModel."""

import numpy as np
import pytest

from conftest import benchmark_module
from gaitjax import robots


@pytest.fixture(scope="module")
def mv():
    with benchmark_module("model_variants") as mod:
        yield mod


@pytest.fixture(scope="module")
def minitaur():
    return robots.get_robot("minitaur")


def _rows(mv, robot, text):
    return mv.constraint_rows(mv.build_model(robot, mv.parse(text)))


@pytest.mark.parametrize("text, needle", [
    (":opt.iterations=2", "name"),
    ("x:opt.iterations", "KEY=VALUE"),
    ("x:opt.itertions=2", "itertions"),
    ("x:solref=0.02", "solref"),
])
def test_bad_grammar_is_refused_by_name(mv, text, needle):
    with pytest.raises(mv.VariantError, match=needle):
        mv.parse(text)


def test_parse_keeps_edits_in_order_and_splits_xla_flags(mv):
    v = mv.parse("lean: frictionloss=0 ; opt.ls_iterations=3;xla=--a=1,--b=2")
    assert v.name == "lean"
    assert v.edits == (("frictionloss", "0"), ("opt.ls_iterations", "3"), ("xla", "--a=1,--b=2"))
    assert mv.xla_flags(v) == ["--a=1", "--b=2"]
    assert mv.parse("base").edits == ()


def test_edits_that_match_nothing_are_refused(mv, minitaur):
    for text in ("x:drop_pairs=nosuch_*", "x:pair_condim=nosuch_*:1", "x:pair_condim=torso_*:one",
                 "x:limits_off=nosuch", "x:opt.solver=PGS", "x:frictionloss=lots"):
        with pytest.raises(mv.VariantError):
            mv.build_model(minitaur, mv.parse(text))
    with pytest.raises(mv.VariantError, match="no friction loss"):
        mv.build_model(robots.get_robot("rhex"), mv.parse("x:frictionloss=0"))


def test_option_edits_set_the_model_and_leave_the_robot_alone(mv, minitaur):
    before = (minitaur.mj_model.opt.iterations, int(minitaur.mj_model.opt.solver))
    m = mv.build_model(minitaur, mv.parse("x:opt.iterations=2;opt.solver=CG;opt.ls_iterations=3"))
    assert (m.opt.iterations, m.opt.ls_iterations) == (2, 3)
    assert int(m.opt.solver) != before[1]
    assert (minitaur.mj_model.opt.iterations, int(minitaur.mj_model.opt.solver)) == before
    clone = mv.apply(minitaur, mv.parse("x:opt.iterations=1"))
    assert clone.mj_model.opt.iterations == 1 and minitaur.mj_model.opt.iterations == before[0]


def test_constraint_rows_follow_each_edit(mv, minitaur):
    m0 = minitaur.mj_model
    base = _rows(mv, minitaur, "base")
    # the five-bar's 4 connect equalities are 3 rows each; one friction-loss row a lossy dof
    assert base["equality"] == 3 * int(np.sum(m0.eq_type == 0)) > 0
    assert base["friction"] == int(np.sum(m0.dof_frictionloss > 0)) > 0
    n_torso = sum(1 for i in range(m0.npair) if m0.pair(i).name.startswith("torso_"))
    assert n_torso > 0
    nofl = _rows(mv, minitaur, "nofl:frictionloss=0")
    assert nofl["total"] == base["total"] - base["friction"] and nofl["friction"] == 0
    # a pyramidal condim-3 contact is 4 rows, condim 1 one row
    assert _rows(mv, minitaur, "t1:pair_condim=torso_*:1")["total"] == base["total"] - 3 * n_torso
    assert _rows(mv, minitaur, "nt:drop_pairs=torso_*")["total"] == base["total"] - 4 * n_torso
    both = _rows(mv, minitaur, "b:frictionloss=0;pair_condim=torso_*:1")
    assert both["total"] == base["total"] - base["friction"] - 3 * n_torso
    # a friction loss changed but not removed keeps its rows
    assert _rows(mv, minitaur, "h:frictionloss=0.01")["total"] == base["total"]


def test_contact_and_inertia_edits(mv, minitaur):
    m0 = minitaur.mj_model
    m = mv.build_model(minitaur, mv.parse("s:pair_solref=*_floor:0.01,1"))
    assert np.allclose(m.pair_solref[:, 0], 0.01) and np.allclose(m.pair_solref[:, 1], 1.0)
    m = mv.build_model(minitaur, mv.parse("s:pair_solref=FL_floor:0.005,0.7"))
    fl = m.pair("FL_floor").id
    assert np.allclose(m.pair_solref[fl], [0.005, 0.7])
    others = [i for i in range(m.npair) if i != fl]
    assert np.allclose(m.pair_solref[others], m0.pair_solref[others])
    torso = m0.body("torso").id
    m = mv.build_model(minitaur, mv.parse("i:inertia_scale=torso:0.6"))
    assert np.allclose(m.body_inertia[torso], 0.6 * m0.body_inertia[torso])
    assert m.body_mass[torso] == m0.body_mass[torso]
    for text in ("x:pair_solref=*:0.01", "x:pair_solref=*:-1,1", "x:inertia_scale=nosuch:2",
                 "x:inertia_scale=torso:0"):
        with pytest.raises(mv.VariantError):
            mv.build_model(minitaur, mv.parse(text))


def test_torque_limit_sets_the_motor_and_the_actuators(mv, minitaur):
    v = mv.parse("t:torque_limit=5")
    clone = mv.apply(minitaur, v)
    assert clone.motor.torque_limit == 5.0 and minitaur.motor.torque_limit == 3.5
    assert np.allclose(clone.mj_model.actuator_ctrlrange, [-5.0, 5.0])
    assert np.allclose(minitaur.mj_model.actuator_ctrlrange, [-3.5, 3.5])
    for text in ("t:torque_limit=0", "t:torque_limit=much"):
        with pytest.raises(mv.VariantError):
            mv.apply(minitaur, mv.parse(text))


def test_smooth_friction_moves_the_motor_friction_out_of_the_solve(mv, minitaur):
    base = _rows(mv, minitaur, "base")
    v = mv.parse("sf:smooth_friction=0.02,0.2")
    clone = mv.apply(minitaur, v)
    assert clone.smooth_joint_friction == 0.02 and clone.smooth_friction_speed == 0.2
    assert minitaur.smooth_joint_friction == 0.0
    ids = np.asarray(minitaur.act_qvel)
    assert np.all(clone.mj_model.dof_frictionloss[ids] == 0.0)
    assert np.all(minitaur.mj_model.dof_frictionloss[ids] > 0.0)
    rows = mv.constraint_rows(clone.mj_model)
    assert rows["total"] == base["total"] - ids.size and rows["friction"] == base["friction"] - ids.size
    for text in ("sf:smooth_friction=0", "sf:smooth_friction=0.02,0.1,3", "sf:smooth_friction=x"):
        with pytest.raises(mv.VariantError):
            mv.apply(minitaur, mv.parse(text))
    with pytest.raises(mv.VariantError, match="five-bar"):
        mv.apply(robots.get_robot("minitaur_polar"), mv.parse("sf:smooth_friction=0.02"))


def test_the_lean_robot_is_the_variant_its_figures_were_measured_on(mv, minitaur):
    """``minitaur_lean`` is ``sflean3`` of benchmarks/RESULTS.md (2026-12-25): every array of
    its model, its options and its smooth friction the same."""
    import dataclasses

    v = mv.apply(minitaur, mv.parse("sflean3:smooth_friction=0.02;pair_condim=torso_*:1;opt.ls_iterations=3"))
    lean = robots.get_robot("minitaur_lean")
    a, b = v.mj_model, lean.mj_model
    arrays = [n for n in dir(a) if not n.startswith("_") and isinstance(getattr(a, n, None), np.ndarray)]
    assert len(arrays) > 100
    assert [n for n in arrays if not np.array_equal(getattr(a, n), getattr(b, n))] == []
    assert (a.opt.ls_iterations, a.opt.iterations) == (b.opt.ls_iterations, b.opt.iterations)
    assert (v.smooth_joint_friction, v.smooth_friction_speed) == (lean.smooth_joint_friction, lean.smooth_friction_speed)
    # and a variant of the lean robot starts from the lean model, not from the file
    drop = mv.apply(lean, mv.parse("x:drop_pairs=torso_*"))
    assert drop.mj_model.opt.ls_iterations == 3 and np.all(drop.mj_model.dof_frictionloss[lean.act_qvel] == 0)
    assert dataclasses.replace(lean, ls_iterations=0).mj_model.opt.ls_iterations == 6
