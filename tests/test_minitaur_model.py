"""The Minitaur model and its five-bar kinematics, against MuJoCo's own forward kinematics."""

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitjax.robots.minitaur import (L1, L2, LEGS, MINITAUR, R_MAX, R_MIN, REACH_MARGIN, foot_fk,
                                     knee_angles, leg_ik, stand_qpos)

reach = st.floats(R_MIN + REACH_MARGIN + 1e-3, R_MAX - REACH_MARGIN - 1e-3)
angle = st.floats(-2.5, 2.5)


@settings(max_examples=200, deadline=None)
@given(reach, angle)
def test_ik_inverts_fk(r, phi):
    x, z = r * np.sin(phi), -r * np.cos(phi)
    t1, t2 = leg_ik(x, z)
    fx, fz = foot_fk(t1, t2)
    assert np.hypot(float(fx) - x, float(fz) - z) < 2e-6


@settings(max_examples=200, deadline=None)
@given(st.floats(0.05, 2.9), angle)
def test_fk_inverts_ik(psi, phi):
    t1, t2 = phi + psi, phi - psi
    fx, fz = foot_fk(t1, t2)
    r = float(np.hypot(fx, fz))
    if not (R_MIN + REACH_MARGIN < r < R_MAX - REACH_MARGIN):
        return  # IK clamps outside the annulus by design
    i1, i2 = leg_ik(fx, fz)
    assert abs(float(i1) - t1) < 1e-4 and abs(float(i2) - t2) < 1e-4


def test_ik_clamps_unreachable_points_to_finite_angles():
    t1, t2 = leg_ik(np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0]))
    assert np.all(np.isfinite(t1)) and np.all(np.isfinite(t2))
    fx, fz = foot_fk(t1, t2)
    r = np.hypot(fx, fz)
    assert np.all(r >= R_MIN + REACH_MARGIN - 1e-6) and np.all(r <= R_MAX - REACH_MARGIN + 1e-6)


def test_model_matches_analytic_kinematics_and_closes_the_loop():
    m = MINITAUR.mj_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    for _ in range(20):
        psi = rng.uniform(0.3, 2.6)
        phi = rng.uniform(-1.0, 1.0)
        t1, t2 = phi + psi, phi - psi
        b1, b2 = (float(v) for v in knee_angles(t1, t2))
        d.qpos[:] = stand_qpos()
        d.qpos[7:11] = [t1, b1, t2, b2]
        mujoco.mj_forward(m, d)
        hip = d.xpos[m.body("FL_upper1").id]
        foot = d.site("FL_foot").xpos - hip
        fx, fz = foot_fk(t1, t2)
        assert np.allclose([foot[0], foot[2]], [float(fx), float(fz)], atol=1e-5)
        # the end of the rear chain's lower link coincides with the foot: the loop is closed
        b = m.body("FL_lower2").id
        end2 = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.array([0, 0, -L2])
        assert np.linalg.norm(end2 - d.site("FL_foot").xpos) < 1e-5


def test_model_facts():
    m = MINITAUR.mj_model
    assert abs(MINITAUR.total_mass - 6.36) < 1e-6
    assert m.nu == 8 and m.neq == 4 and m.npair == 8  # four feet, four torso corners
    assert all(m.eq_type[i] == mujoco.mjtEq.mjEQ_CONNECT for i in range(m.neq))
    assert np.isclose(L1 + L2, 0.30)
    # only the explicit pairs collide: every geom has contype = conaffinity = 0
    assert not np.any(m.geom_contype) and not np.any(m.geom_conaffinity)
    feet = {m.geom(g).name for g in m.pair_geom1[MINITAUR.foot_pair_ids]} | {
        m.geom(g).name for g in m.pair_geom2[MINITAUR.foot_pair_ids]}
    assert feet == {f"{leg}_foot" for leg in LEGS} | {"floor"}
    assert np.allclose(m.actuator_ctrlrange, [[-3.5, 3.5]] * 8)


def test_stands_still_for_two_seconds_in_the_c_engine():
    """The standing pose held by the default servo gains: no drift, no fall, no motion left."""
    m = MINITAUR.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = stand_qpos()
    tgt = d.qpos[MINITAUR.act_qpos].copy()
    kp, kd = MINITAUR.servo_defaults["kp"], MINITAUR.servo_defaults["kd"]
    z0 = d.qpos[2]
    for _ in range(int(2.0 / m.opt.timestep)):
        q, qd = d.qpos[MINITAUR.act_qpos], d.qvel[MINITAUR.act_qvel]
        d.ctrl[:] = np.clip(kp * (tgt - q) - kd * qd, -3.5, 3.5)
        mujoco.mj_step(m, d)
    assert np.linalg.norm(d.qpos[:2]) < 0.01  # drifted less than 1 cm
    assert z0 - 0.03 < d.qpos[2] < z0  # settled onto its legs, did not sink
    assert np.abs(d.qvel).max() < 1e-2  # at rest
    assert d.ncon == 4


def test_loads_in_mjx():
    from mujoco import mjx

    mx = mjx.put_model(MINITAUR.mj_model)
    d = mjx.make_data(mx)
    assert d.qpos.shape == (MINITAUR.mj_model.nq,)
    assert mx.neq == 4


@pytest.mark.parametrize("leg", LEGS)
def test_stand_pose_puts_every_foot_under_its_hip(leg):
    m = MINITAUR.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = stand_qpos()
    mujoco.mj_forward(m, d)
    hip = d.xpos[m.body(f"{leg}_upper1").id]
    foot = d.site(f"{leg}_foot").xpos
    assert np.allclose(foot - hip, [0, 0, -0.20], atol=1e-5)


def test_motors_at_the_hips_make_the_torso_harder_to_pitch_than_a_uniform_box():
    """The mass distribution: 2 kg of motors at x = +-0.19 m raise the pitch inertia well above a
    uniform 0.4 x 0.16 x 0.08 m box of the torso's mass."""
    m = MINITAUR.mj_model
    t = m.body("torso").id
    box = m.body_mass[t] / 12.0 * (0.4**2 + 0.08**2)  # I_yy of the uniform box
    assert m.body_inertia[t].max() > 1.4 * box  # principal axes are sorted by MuJoCo: take the max
    motors = [g for g in range(m.ngeom) if m.geom(g).name.endswith("_motors")]
    assert len(motors) == 4 and np.isclose(m.geom_size[motors, 0], 0.0435).all()
    assert np.allclose(np.abs(m.geom_pos[motors, 0]), 0.19)


def test_stribeck_curve_by_hand():
    from gaitjax.robots.minitaur import stribeck_friction

    mu = np.asarray(stribeck_friction(np.array([0.0, 0.01, 0.1]), 1.0, 0.8, 0.01))
    assert np.allclose(mu, [1.0, 0.8 + 0.2 * np.exp(-1.0), 0.8 + 0.2 * np.exp(-100.0)])


def test_smooth_joint_friction_by_hand():
    """(Q2): on the motor dofs only, against the motion, tanh(1) of the level at v_f."""
    import dataclasses

    from mujoco import mjx

    from gaitjax.robots.minitaur import MINITAUR_POLAR

    r = dataclasses.replace(MINITAUR, smooth_joint_friction=0.02, smooth_friction_speed=0.1)
    m = r.mj_model
    d = mjx.make_data(m)
    ids = np.asarray(r.friction_dofs)
    qd = np.zeros(m.nv)
    qd[ids] = np.linspace(-0.3, 0.3, ids.size)
    qd[:6] = 1.0  # the free joint moves too: it must feel nothing
    f = np.asarray(r.joint_friction_force(d.replace(qvel=jnp.asarray(qd, d.qvel.dtype))))
    assert np.allclose(f[ids], -0.02 * np.tanh(qd[ids] / 0.1), atol=1e-7)
    others = np.setdiff1d(np.arange(m.nv), ids)
    assert np.all(f[others] == 0.0)
    assert ids.size == 8 and all(m.jnt_type[m.dof_jntid[i]] == mujoco.mjtJoint.mjJNT_HINGE for i in ids)
    with pytest.raises(ValueError, match="five-bar"):
        dataclasses.replace(MINITAUR_POLAR, smooth_joint_friction=0.02)


def test_torso_lands_on_its_corners_instead_of_passing_through_the_floor():
    """With the legs limp the robot drops onto its belly: the torso-floor pairs hold it up."""
    m = MINITAUR.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = stand_qpos()
    d.qpos[2] = 0.12
    d.qpos[7:] = np.tile([1.4, -2.8, -1.4, 2.8], 4)  # legs folded flat (no loop closure needed)
    for _ in range(int(1.0 / m.opt.timestep)):
        d.ctrl[:] = 0.0
        mujoco.mj_step(m, d)
    torso_pairs = [i for i in range(m.npair) if m.pair(i).name.startswith("torso_")]
    assert len(torso_pairs) == 4
    bottom = d.qpos[2] - 0.04
    assert bottom > -0.005  # resting on the floor, not sunk through it
    assert d.qpos[2] < 0.08  # and it did come down onto the corners
