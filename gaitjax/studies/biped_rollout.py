"""The biped rollout: ZMP and angular momentum sensed in the loop, courses of changing ground,
the seed's supplemented energy (eqs. (1)-(4)) and the walk's own metrics.

:class:`BipedEvaluator` is the :class:`gaitjax.rollout.Evaluator` of a
:class:`gaitjax.robots.biped.Biped` (``get_evaluator("biped", "sbg", ...)`` returns one). Each
control tick, besides the plain rollout:

1. the ZMP (B5)-(B7) is computed from the two sole force/torque sensors and the angular
   momentum about the CoM (B8) from MuJoCo's subtreeangmom sensor, and both go to the gait in
   a :class:`~gaitjax.robots.biped.BipedObs`;
2. the ground is a **course** (the robot's ``course.*`` parameters): the surface before ``course.x_switch`` (m along the walk) has
   slope ``course.slope1`` (rad, rising in the walking direction) and softness
   ``course.soft1``, the surface beyond it ``slope2`` and ``soft2``. A slope tilts gravity as
   :mod:`gaitjax.terrain`'s ``terrain.climb`` does (R_y(a) g), switched by the torso's position;
   softness (0 hard, 1 the yielding ground: cardboard, solref 0.065 s, damping ratio 0.4)
   interpolates each sole-floor pair's solref, switched by that sole's position. A single
   terrain is a course whose two surfaces are the same;
3. the supplemented power of the seed, over the links i (every body of the robot):

       P_P = sum m_i g . v_i  (m_i g z_i' on level ground)                               (1)
       P_K = sum m_i a_i . v_i + sum_{X,Y,Z} I_i omega_i' omega_i                        (2)
       P = |P_P + P_K|                                                                    (3)
       E = int_step P dt                                                                 (4)

   with the links' CoM velocities and angular velocities from MuJoCo's cvel, accelerations by
   differences between ticks, I about the world axes (the diagonal of the world inertia).
   The seed's sagittal and lateral figures (Table 1) come from its 2-D models: here the
   sagittal power keeps the x and z translations and the rotation about Y, the lateral one the
   y and z translations and the rotation about X, both with the potential power (1).
   E is integrated from the start of the walk until the commanded steps are done (or a fall);
   ``e_step`` is E per step walked.

The walk's metrics (besides the usual :data:`gaitjax.metrics.METRICS`): ``success`` (the
commanded steps walked, no fall, no defensive fall: the seed's achievement), ``walk_time``
(traversal time of the commanded steps), ``walk_distance`` and ``walk_speed`` (torso progress
over that time), ``e_sup`` / ``e_sup_sag`` / ``e_sup_lat`` (N m over the walk), ``e_step``,
``efficiency`` (walk distance per supplemented energy, m/(N m), section 2.5), ``steps_static``
/ ``steps_mpg`` / ``steps_mlip`` (steps walked by each module), ``transitions`` and
``defensive``.
"""

from __future__ import annotations


import math

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax import metrics as M
from gaitjax.params import MetricSpec
from gaitjax.robots.biped import BipedObs, sagittal_angmom, zmp_and_deviation
from gaitjax.rollout import Evaluator, _mjx
from gaitjax.servo import servo_init, servo_step
from gaitjax.terrain import _rot_y

#: the hard ground's and the yielding ground's contact solref (time constant s, damping ratio)
HARD = (0.01, 1.0)
YIELDING = (0.065, 0.4)

WALK_METRICS = (
    MetricSpec("success", "1", "the commanded steps walked without a fall or a defensive fall", kind="flag",
               lower_is_better=False),
    MetricSpec("walk_time", "s", "time to walk the commanded steps (inf if not done)"),
    MetricSpec("walk_distance", "m", "torso progress along the walk until done or fallen", lower_is_better=False),
    MetricSpec("walk_speed", "m/s", "walk distance / walk time", lower_is_better=False),
    MetricSpec("e_sup", "N m", "supplemented energy over the walk, eqs. (1)-(4)"),
    MetricSpec("e_sup_sag", "N m", "supplemented energy of the sagittal 2-D model"),
    MetricSpec("e_sup_lat", "N m", "supplemented energy of the lateral 2-D model"),
    MetricSpec("e_step", "N m/step", "supplemented energy per step walked"),
    MetricSpec("efficiency", "m/(N m)", "walk distance per supplemented energy (section 2.5)", lower_is_better=False),
    MetricSpec("steps_static", "1", "steps walked by the static walk", lower_is_better=False),
    MetricSpec("steps_mpg", "1", "steps walked by the multi-phase gait", lower_is_better=False),
    MetricSpec("steps_mlip", "1", "steps walked by the inverted pendulum gait", lower_is_better=False),
    MetricSpec("transitions", "1", "gait changes during the walk"),
    MetricSpec("defensive", "1", "the defensive fall was selected", kind="flag"),
)


def supplemented_power(mass, inertia_w, v, w, a, alpha, g_vec):
    """(total, sagittal, lateral) supplemented power (W), eqs. (1)-(3), of links with masses (n,),
    world-axis inertias (n, 3), CoM velocities v (n, 3), angular velocities w (n, 3) and their
    rates a, alpha (n, 3), under gravity g_vec (3,)."""
    pp = -jnp.sum(mass * (v @ g_vec))  # (1): m g z' with g = (0, 0, -9.81)
    tr = mass[:, None] * a * v  # (2): translational terms per axis
    rot = inertia_w * alpha * w  # (2): rotational terms about X, Y, Z
    total = jnp.abs(pp + jnp.sum(tr) + jnp.sum(rot))  # (3)
    sag = jnp.abs(pp + jnp.sum(tr[:, 0] + tr[:, 2]) + jnp.sum(rot[:, 1]))
    lat = jnp.abs(pp + jnp.sum(tr[:, 1] + tr[:, 2]) + jnp.sum(rot[:, 0]))
    return total, sag, lat


class BipedEvaluator(Evaluator):
    """Batched rollouts of the biped; ``evaluate`` returns the usual metrics and the walk's."""

    #: what a rollout returns (a sweep stores all of them)
    METRICS = tuple(M.METRICS) + WALK_METRICS

    def __init__(self, robot, gait, duration, settle):
        super().__init__(robot, gait, duration, settle)
        self.metrics = self.METRICS

    def run(self, params, key, record: bool = False):
        robot, gait = self.robot, self.gait
        mx, mass, qvel, k_gait = self._start(params, key)
        dtype = self.d0.qpos.dtype
        d = self.d0.replace(qpos=self.qpos0, qvel=qvel)
        d = _mjx().forward(mx, d)
        gstate = gait.init(params[gait.name], k_gait)
        sstate = servo_init(robot.nu, dtype)
        acc = M.acc_init(self.qpos0[:3], dtype)
        aq, av = jnp.asarray(robot.act_qpos), jnp.asarray(robot.act_qvel)
        sites = jnp.asarray(robot.site_ids)
        ft_adr, am_adr = jnp.asarray(robot.ft_adr), jnp.asarray(robot.angmom_adr)
        dt, n_settle = self.dt, self.n_settle
        motor = robot.motor
        cos_tilt = math.cos(robot.fall_tilt)
        cp = params["course"]
        g0 = mx.opt.gravity
        n_pair = robot.mj_model.npair
        pair_side = jnp.asarray(np.repeat([0, 1], n_pair // 2))  # pairs: R soles then L soles
        links = jnp.arange(1, robot.mj_model.nbody)
        m_links, i_links = mx.body_mass[links], mx.body_inertia[links]
        x_start = self.qpos0[0]

        def link_vel(d):
            cv = d.cvel[links]
            w = cv[:, :3]
            v = cv[:, 3:] + jnp.cross(w, d.xipos[links] - d.subtree_com[1])
            return v, w

        v_prev, w_prev = link_vel(d)
        e0 = jnp.zeros(3, dtype)

        def tick(carry, i):
            d, gstate, sstate, acc, e_sup, vw_prev, walk = carry
            t = i.astype(dtype) * dt
            q, qd = d.qpos[aq], d.qvel[av]
            zmp, dev, fz = zmp_and_deviation(d.sensordata, d.site_xpos[sites], d.site_xmat[sites].reshape(-1, 3, 3),
                                             ft_adr, d.qpos[:3])
            H = sagittal_angmom(d.sensordata, am_adr)
            obs = BipedObs(t, q, qd, d.qpos[:3], d.qpos[3:7], d.qvel[:3], d.qvel[3:6], zmp, dev, H, fz)
            gstate, tgt = gait.step(params[gait.name], gstate, obs, dt)
            sstate, torque = servo_step(params["servo"], sstate, tgt.q, tgt.qd, q, qd, dt, motor.torque_limit)
            # the course: slope by the torso's position, softness by each sole's
            second = d.qpos[0] > cp["x_switch"]
            slope = jnp.where(second, cp["slope2"], cp["slope1"])
            g_vec = _rot_y(slope).astype(dtype) @ g0
            sole_x = d.site_xpos[sites[2:], 0]
            soft = jnp.where(sole_x > cp["x_switch"], cp["soft2"], cp["soft1"])[pair_side]
            sr = mx.pair_solref.at[:, 0].set(HARD[0] + (YIELDING[0] - HARD[0]) * soft)
            sr = sr.at[:, 1].set(HARD[1] + (YIELDING[1] - HARD[1]) * soft)
            mxt = mx.replace(opt=mx.opt.replace(gravity=g_vec), pair_solref=sr)
            d = d.replace(ctrl=torque.astype(dtype))
            d = _mjx().step(mxt, d)
            acc = M.acc_update(acc, t=t + dt, in_window=i >= n_settle, before_window=i < n_settle,
                               qpos=d.qpos, qvel=d.qvel, torque=torque, qd=qd, motor=motor, dt=dt,
                               fall_height=robot.fall_height, fall_tilt_cos=cos_tilt)
            # supplemented energy, eqs. (1)-(4)
            v, w = link_vel(d)
            a_lin, a_ang = (v - vw_prev[0]) / dt, (w - vw_prev[1]) / dt
            R = d.ximat[links].reshape(-1, 3, 3)
            inertia_w = jnp.einsum("nij,nj->ni", R * R, i_links)
            p_tot, p_sag, p_lat = supplemented_power(m_links, inertia_w, v, w, a_lin, a_ang, g_vec)
            walking = (t < gstate.t_done) & ~acc.fell & ~acc.diverged
            p3 = jnp.stack([p_tot, p_sag, p_lat])
            e_sup = e_sup + jnp.where(walking & jnp.all(jnp.isfinite(p3)), p3, 0.0) * dt  # (4)
            walk = jnp.where(walking, d.qpos[0] - x_start, walk)
            carry = (d, gstate, sstate, acc, e_sup, (v, w), walk)
            if not record:
                return carry, None
            frame = {"qpos": d.qpos, "torque": torque, "q_des": tgt.q, "zmp": zmp, "zmp_dev": dev, "angmom": H,
                     "fz": fz, "gait": gstate.g, "step": gstate.k, "selected": gstate.selected,
                     "avg": gstate.avg, "com_ref": gstate.com, "com": d.subtree_com[1],
                     "feet": d.site_xpos[sites[2:]], "slope": slope}
            return carry, frame

        carry = (d, gstate, sstate, acc, e0, (v_prev, w_prev), jnp.zeros((), dtype))
        (d, gstate, sstate, acc, e_sup, _, walk), traj = jax.lax.scan(tick, carry, jnp.arange(self.n_steps))
        n_win = self.n_steps - n_settle
        out = M.finalize(acc, heading=self._heading, window_time=n_win * dt, n_window=n_win,
                         duration=self.n_steps * dt, mass=mass, uphill=None, invalid=jnp.array(False))
        steps = gstate.n_gait
        n_walked = jnp.sum(steps)
        done = jnp.isfinite(gstate.t_done)
        success = done & ~acc.fell & ~acc.diverged & ~gstate.defensive
        wt = jnp.where(done, gstate.t_done, jnp.inf)
        e_tot = e_sup[0]
        out.update(
            success=success.astype(jnp.int8),
            walk_time=wt,
            walk_distance=walk,
            walk_speed=jnp.where(done, walk / jnp.where(done, gstate.t_done, 1.0), 0.0),
            e_sup=e_tot, e_sup_sag=e_sup[1], e_sup_lat=e_sup[2],
            e_step=e_tot / jnp.maximum(n_walked, 1).astype(dtype),
            efficiency=jnp.where(e_tot > 0, walk / jnp.where(e_tot > 0, e_tot, 1.0), 0.0),
            steps_static=steps[0].astype(dtype), steps_mpg=steps[1].astype(dtype), steps_mlip=steps[2].astype(dtype),
            transitions=gstate.n_trans.astype(dtype),
            defensive=gstate.defensive.astype(jnp.int8),
        )
        return (out, traj) if record else out


def evaluation_index(success_rate, velocity, efficiency, weights=(1.0, 1.0, 1.0), scale=(1.0, 0.07, 0.05)):
    """Section 2.5's integrated evaluation factor: the weighted sum of the achievement rate, the
    moving velocity and the energy efficiency, each divided by its ``scale`` (the seed gives no
    normalisation; ours is the order of each index). Larger is better."""
    w = np.asarray(weights, float)
    x = np.array([success_rate / scale[0], velocity / scale[1], efficiency / scale[2]], float)
    return float(np.dot(w, x))


__all__ = ["BipedEvaluator", "HARD", "WALK_METRICS", "YIELDING", "evaluation_index",
           "supplemented_power"]

