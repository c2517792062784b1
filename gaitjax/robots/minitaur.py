"""Minitaur-like quadruped: symmetric five-bar leg kinematics and the robot description.

Each leg is a symmetric five-bar linkage in the sagittal plane (x forward, z up, origin on the
coaxial motor axis). The front chain's motor angle ``theta1`` and the rear chain's ``theta2`` are
measured from straight down, positive forward. With the leg angle and half-spread

    phi = (theta1 + theta2) / 2,    psi = (theta1 - theta2) / 2,                 (K1)

the foot lies on the bisector at distance

    r(psi) = l1 cos(psi) + sqrt(l2^2 - l1^2 sin^2(psi))                          (K2)

so ``foot = r (sin phi, -cos phi)``. The inverse follows from the law of cosines in the triangle
motor axis / knee / foot:

    cos(psi) = (r^2 + l1^2 - l2^2) / (2 r l1),   phi = atan2(x, -z).                (K3)

Both are pure and jittable (``jax.numpy``) and accept arrays of any leading shape.

The motors' Coulomb friction (0.02 N m) is the model's ``frictionloss``: one constraint row a
motor in every Newton solve. A robot with ``smooth_joint_friction`` set applies it instead as a
torque outside the solve (the model's friction loss then 0), smoothed over a motor speed ``v_f``:

    tau_f = -f tanh(qd / v_f)                                                    (Q2)

The seed's foot contact has "both static and dynamic friction" (section II-C); MuJoCo has one
Coulomb coefficient per contact pair, so the robot's per-tick physics (:meth:`Quadruped.act`)
sets each foot's coefficient every tick from the foot's slip speed ``v`` (horizontal speed of the
foot centre over the last tick) by a Stribeck-type curve:

    mu(v) = mu_d + (mu_s - mu_d) exp(-(v / v_s)^2)                                  (Q1)

with the static coefficient ``mu_s`` (``ground.friction``), the dynamic one ``mu_d = ratio mu_s``
(``ground.dynamic_ratio``) and the transition speed ``v_s`` (``ground.stribeck_speed``). The
speed is one tick old (the slip measured between the last two ticks), which at 2 ms is well
inside the transition. Defaults: rubber feet on a dry, "high-friction" floor (section I-A),
mu_s = 1.0, mu_d = 0.8 (rubber on dry concrete in the usual engineering tables); v_s = 0.01 m/s,
above the creep of MuJoCo's soft friction constraint (the pairs' solref 0.02 1; a few mm/s under a
standing load), so that a planted foot reads as sticking.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from gaitjax.params import ParamSpec
from gaitjax.robots.base import DCMotor, ModelParam, Robot

L1 = 0.10  #: upper link length (m), motor axis to knee
L2 = 0.20  #: lower link length (m), knee to foot centre
R_MIN = L2 - L1  #: foot distance with the chains folded (m)
R_MAX = L1 + L2  #: maximal leg extension (m)
#: IK keeps the foot this far (m) inside the reachable annulus, away from the singular poses.
REACH_MARGIN = 0.006
LEGS = ("FL", "FR", "HL", "HR")
STAND_DEPTH = 0.20  #: foot depth below the motor axis in the standing pose (m)
FOOT_RADIUS = 0.02


def foot_fk(theta1, theta2):
    """Foot position (x, z) from the two motor angles, (K1)-(K2). Shapes broadcast."""
    phi = 0.5 * (theta1 + theta2)
    psi = 0.5 * (theta1 - theta2)
    s = jnp.sin(psi)
    r = L1 * jnp.cos(psi) + jnp.sqrt(jnp.maximum(L2**2 - (L1 * s) ** 2, 0.0))
    return r * jnp.sin(phi), -r * jnp.cos(phi)


def leg_ik(x, z):
    """Motor angles (theta1, theta2) that put the foot at (x, z), (K3).

    Points outside the reachable annulus [R_MIN, R_MAX] are pulled radially onto it (with
    REACH_MARGIN), so the result is always finite. Shapes broadcast.
    """
    r = jnp.sqrt(x * x + z * z)
    r = jnp.clip(r, R_MIN + REACH_MARGIN, R_MAX - REACH_MARGIN)
    phi = jnp.arctan2(x, -z)
    c = (r * r + L1**2 - L2**2) / (2.0 * r * L1)
    psi = jnp.arccos(jnp.clip(c, -1.0, 1.0))
    return phi + psi, phi - psi


def knee_angles(theta1, theta2):
    """Passive knee angles (beta1, beta2) that close the loop for the given motor angles.

    Each lower link points from its knee to the common foot; its angle relative to the upper
    link is the knee angle (same sign convention as the motors).
    """
    fx, fz = foot_fk(theta1, theta2)
    out = []
    for th in (theta1, theta2):
        kx, kz = L1 * jnp.sin(th), -L1 * jnp.cos(th)
        alpha = jnp.arctan2(fx - kx, -(fz - kz))
        out.append(alpha - th)
    return tuple(out)


def feet_to_targets(feet):
    """(4, 2) feet in leg order FL, FR, HL, HR -> (8,) motor targets in actuator order."""
    t1, t2 = leg_ik(feet[:, 0], feet[:, 1])
    return jnp.stack([t1, t2], axis=-1).reshape(-1)


def stand_qpos(depth: float = STAND_DEPTH) -> np.ndarray:
    """qpos (23,) of the standing pose: every foot at ``depth`` below its motor axis, loop closed."""
    t1, t2 = (float(v) for v in leg_ik(0.0, -depth))
    b1, b2 = (float(v) for v in knee_angles(t1, t2))
    leg = [t1, b1, t2, b2]
    qpos = np.zeros(7 + 4 * len(LEGS))
    qpos[2] = depth + FOOT_RADIUS + 0.002  # base height: feet just above the floor
    qpos[3] = 1.0
    qpos[7:] = np.tile(leg, len(LEGS))
    return qpos


# ---- the polar "virtual leg" (models/minitaur_polar.xml) ------------------------------------
#: the polar leg's extension stays this far (m) inside [R_MIN, R_MAX] where (K4) is evaluated:
#: at the ends the five-bar is singular (dpsi/dr is unbounded as the chains fold or straighten)
POLAR_MARGIN = 0.002


def leg_spread(r):
    """Half-spread psi (rad) of the motor angles at leg extension ``r`` (m), (K3):
    ``cos psi = (r^2 + l1^2 - l2^2) / (2 r l1)``. ``r`` is clipped into the reach less
    POLAR_MARGIN. Shapes broadcast."""
    r = jnp.clip(r, R_MIN + POLAR_MARGIN, R_MAX - POLAR_MARGIN)
    return jnp.arccos(jnp.clip((r * r + L1**2 - L2**2) / (2.0 * r * L1), -1.0, 1.0))  # (K3)


def leg_spread_rate(r):
    """dpsi/dr (rad/m) of :func:`leg_spread`, (K4):

        dpsi/dr = -c'(r) / sqrt(1 - c^2),   c = (r^2 + l1^2 - l2^2) / (2 r l1),
        c'(r) = (r^2 - l1^2 + l2^2) / (2 r^2 l1)

    negative (the chains close as the leg extends); -9.04 rad/m at r = 0.20 m. Same clipping
    as :func:`leg_spread`."""
    r = jnp.clip(r, R_MIN + POLAR_MARGIN, R_MAX - POLAR_MARGIN)
    c = (r * r + L1**2 - L2**2) / (2.0 * r * L1)
    dc = (r * r - L1**2 + L2**2) / (2.0 * r * r * L1)
    return -dc / jnp.sqrt(jnp.maximum(1.0 - c * c, 1e-12))  # (K4)


def polar_to_motors(phi, r, phi_dot, r_dot):
    """Motor angles and speeds of a polar leg, (K3)-(K4): ``theta1,2 = phi +- psi(r)`` and
    ``theta1,2' = phi' +- psi'(r) r'``. Returns ``(theta1, theta2, theta1_dot, theta2_dot)``;
    shapes broadcast. The exact five-bar map: (phi, r) put the foot where the motor angles
    ``theta1, theta2`` would, :func:`foot_fk`."""
    psi, dpsi = leg_spread(r), leg_spread_rate(r)
    return phi + psi, phi - psi, phi_dot + dpsi * r_dot, phi_dot - dpsi * r_dot  # (K3)-(K4)


def motors_to_polar_forces(tau1, tau2, r):
    """Generalized forces on the polar leg's joints from the two motor torques, through the
    five-bar's Jacobian transpose, (K5): by virtual work
    ``tau1 dtheta1 + tau2 dtheta2 = (tau1 + tau2) dphi + (tau1 - tau2) psi'(r) dr``, so

        Q_phi = tau1 + tau2   (N m, on the leg-angle hinge),
        Q_r   = (tau1 - tau2) dpsi/dr   (N, on the extension slide).

    Shapes broadcast."""
    return tau1 + tau2, (tau1 - tau2) * leg_spread_rate(r)  # (K5)


def reflected_extension_terms(r, inertia, damping, friction):
    """What each of a leg's two motors puts on its extension slide at extension ``r``, (K6):
    a body turning with a motor angle (rotor, upper link, knee) has kinetic energy
    ``I (theta1'^2 + theta2'^2) / 2 = I (phi'^2 + psi'(r)^2 r'^2)``, so the slide carries the
    armature ``2 I psi'^2`` (kg), and a motor's viscous damping ``b`` and Coulomb friction ``f``
    reflect as ``2 b psi'^2`` (N s/m) and ``2 f |psi'|`` (N). Returns ``(armature, damping,
    friction)``; shapes broadcast."""
    k = leg_spread_rate(r)
    return 2.0 * inertia * k * k, 2.0 * damping * k * k, 2.0 * friction * jnp.abs(k)  # (K6)


def polar_stand_qpos(depth: float = STAND_DEPTH) -> np.ndarray:
    """qpos (15,) of the polar Minitaur standing: every leg straight down (phi = 0) at extension
    ``depth``, the base as in :func:`stand_qpos`."""
    qpos = np.zeros(7 + 2 * len(LEGS))
    qpos[2] = depth + FOOT_RADIUS + 0.002
    qpos[3] = 1.0
    qpos[7:] = np.tile([0.0, depth], len(LEGS))
    return qpos


def stribeck_friction(v, mu_s, mu_d, v_s):
    """Friction coefficient at slip speed ``v`` (m/s), (Q1): ``mu_s`` at rest, ``mu_d`` sliding."""
    return mu_d + (mu_s - mu_d) * jnp.exp(-jnp.square(v / jnp.maximum(v_s, 1e-9)))  # (Q1)


class FootSlip(NamedTuple):
    """The quadruped's per-tick physics state."""

    feet: object  #: (n_legs, 3) foot centres at the last tick (m)


@dataclass(frozen=True, eq=False)
class Quadruped(Robot):
    """A :class:`Robot` whose feet have static and dynamic friction, (Q1).

    Attributes:
      foot_pairs: the foot-floor contact pairs, leg order (their friction is set every tick).
    """

    foot_pairs: tuple[str, ...] = ()
    #: Coulomb friction (N m) of the motor joints applied as a smooth torque outside the
    #: constraint solve, (Q2), instead of the model's ``frictionloss`` rows (0: off, the model's
    #: own friction loss acts). A model lever of the speed issue: the solve then has one row a
    #: motor fewer. The robot's model then has no friction loss on those joints
    #: (:meth:`finish_model` sets it to 0; ``minitaur_lean`` is such a robot).
    smooth_joint_friction: float = 0.0
    #: motor speed (rad/s) at which the smooth friction reaches tanh(1) = 76 % of its level, (Q2);
    #: 0.1 rad/s, chosen before any run: a twentieth of the motors' mean speed in the slowest
    #: gait of the studies (about 2.5 rad/s at a 1 s period, estimated from the path)
    smooth_friction_speed: float = 0.1
    #: contact pairs whose ``condim`` the robot sets when it loads its model, as ``((glob, n),
    #: ...)`` over the pair names (() keeps the file's): a lever of the speed issue, a condim-1
    #: pair is one constraint row where a pyramidal condim-3 pair is four
    pair_condims: tuple[tuple[str, int], ...] = ()
    #: the Newton solve's line-search iterations set on loading (0 keeps the file's)
    ls_iterations: int = 0

    def model_spec(self):
        """The model file as an ``MjSpec`` with this robot's edits of its contact pairs."""
        spec = super().model_spec()
        for glob, n in self.pair_condims:
            hit = [p for p in spec.pairs if fnmatch.fnmatch(p.name, glob)]
            if not hit:
                raise ValueError(f"robot {self.name!r}: no contact pair of {self.xml} matches {glob!r}")
            for p in hit:
                p.condim = int(n)
        return spec

    def finish_model(self, m):
        """This robot's edits of a compiled model, in place: the line search, and the motors'
        friction loss set to 0 where (Q2) applies it instead."""
        if self.ls_iterations:
            m.opt.ls_iterations = int(self.ls_iterations)
        if self.smooth_joint_friction > 0:
            ids = [m.jnt_dofadr[m.joint(j).id] for j in self.actuator_joints]
            m.dof_frictionloss[ids] = 0.0
        return m

    @functools.cached_property
    def mj_model(self):
        if not (self.pair_condims or self.ls_iterations or self.smooth_joint_friction > 0):
            return Robot.mj_model.func(self)  # the file as it is
        return self.finish_model(self.model_spec().compile())

    @functools.cached_property
    def friction_dofs(self) -> np.ndarray:
        """The dofs the smooth joint friction acts on: the motor joints."""
        return np.asarray(self.act_qvel)

    @functools.cached_property
    def foot_pair_ids(self) -> np.ndarray:
        m = self.mj_model
        return np.array([m.pair(p).id for p in self.foot_pairs], dtype=np.int32)

    def physics_init(self, mx, d, params):
        from mujoco import mjx

        return FootSlip(mjx.kinematics(mx, d).site_xpos[jnp.asarray(self.foot_site_ids)])

    def act(self, mx, d, params, physics, sensors, targets):
        """(Q1): each foot's Coulomb coefficient from its slip over the last tick."""
        del sensors, targets
        g = params["ground"]
        feet = d.site_xpos[jnp.asarray(self.foot_site_ids)]  # the pose of the last step's start
        dt = mx.opt.timestep
        slip = jnp.sqrt(jnp.sum(jnp.square(feet[:, :2] - physics.feet[:, :2]), axis=-1) + 1e-18) / dt
        mu = stribeck_friction(slip, g["friction"], g["friction"] * g["dynamic_ratio"], g["stribeck_speed"])
        ids = jnp.asarray(self.foot_pair_ids)
        pf = mx.pair_friction.at[ids, 0].set(mu).at[ids, 1].set(mu)
        if self.smooth_joint_friction > 0:  # a static choice of the robot, not a traced value
            d = d.replace(qfrc_applied=self.joint_friction_force(d))
        return mx.replace(pair_friction=pf.astype(mx.pair_friction.dtype)), d, FootSlip(feet)

    def joint_friction_force(self, d):
        """``qfrc_applied`` with the motors' smooth Coulomb friction on their dofs, (Q2):
        ``-f tanh(qd / v_f)``, the level ``f`` of the model's friction loss, smoothed over the
        speed ``v_f`` (a friction loss row holds a joint still up to ``f``; this only slows it)."""
        ids = jnp.asarray(self.friction_dofs)
        qd = d.qvel[ids]
        f = -self.smooth_joint_friction * jnp.tanh(qd / self.smooth_friction_speed)  # (Q2)
        return d.qfrc_applied.at[ids].set(f.astype(d.qfrc_applied.dtype))


@dataclass(frozen=True, eq=False)
class PolarQuadruped(Quadruped):
    """A :class:`Quadruped` whose legs are polar joints (leg angle hinge, extension slide) while
    its motors are the five-bar's: the servo, the motor model and the gait see the two motor
    angles of each leg, (K3)-(K4), and the motor torques act through the Jacobian transpose,
    (K5). ``actuator_joints`` lists each leg's hinge then slide; the actuators take Q_phi, Q_r."""

    #: inertia (kg m^2) that turns with each motor angle and so appears on the extension as
    #: ``2 I psi'(r)^2``, (K6): the rotor (1.5e-4), the upper link about the hip (0.06 kg rod of
    #: 0.10 m, 2e-4) and the half lower link lumped at the knee (0.04 kg at 0.10 m, 4e-4)
    motor_side_inertia: float = 1.5e-4 + 2e-4 + 4e-4
    #: the motors' viscous damping (N m s/rad) and Coulomb friction (N m), as on the five-bar
    motor_damping: float = 0.005
    motor_friction: float = 0.02

    def __post_init__(self):
        if self.smooth_joint_friction > 0:
            raise ValueError("the polar Minitaur's motor friction is reflected onto its joints, (K6): "
                             "smooth_joint_friction is for the five-bar")

    @functools.cached_property
    def ext_dofs(self) -> np.ndarray:
        return np.asarray(self.act_qvel)[1::2]

    def act(self, mx, d, params, physics, sensors, targets):
        """(Q1) for the feet, then (K6): the extension's reflected motor-side inertia, damping
        and friction at this tick's extension."""
        mx, d, physics = super().act(mx, d, params, physics, sensors, targets)
        r = d.qpos[jnp.asarray(self.act_qpos)][1::2]
        arm, damp, fric = reflected_extension_terms(r, self.motor_side_inertia, self.motor_damping,
                                                    self.motor_friction)
        ids = jnp.asarray(self.ext_dofs)
        dt = mx.dof_armature.dtype
        return mx.replace(dof_armature=mx.dof_armature.at[ids].set(arm.astype(dt)),
                          dof_damping=mx.dof_damping.at[ids].set(damp.astype(dt)),
                          dof_frictionloss=mx.dof_frictionloss.at[ids].set(fric.astype(dt))), d, physics

    def motor_state(self, d):
        q, qd = d.qpos[jnp.asarray(self.act_qpos)], d.qvel[jnp.asarray(self.act_qvel)]
        phi, r, phid, rd = q[0::2], q[1::2], qd[0::2], qd[1::2]
        t1, t2, t1d, t2d = polar_to_motors(phi, r, phid, rd)
        return (jnp.stack([t1, t2], axis=-1).reshape(-1),
                jnp.stack([t1d, t2d], axis=-1).reshape(-1))

    def motor_forces(self, d, torque):
        r = d.qpos[jnp.asarray(self.act_qpos)][1::2]
        q_phi, q_r = motors_to_polar_forces(torque[0::2], torque[1::2], r)
        return jnp.stack([q_phi, q_r], axis=-1).reshape(-1)


def _noop(mx, value):
    del value
    return mx


MINITAUR = Quadruped(
    name="minitaur",
    xml="minitaur.xml",
    description="Minitaur-like quadruped, 6.36 kg, four symmetric five-bar legs, 8 direct-drive motors",
    legs=LEGS,
    # The seed gives ellipse radii as multiples of "l_leg". We take the nominal leg length, the
    # lower link (0.20 m, also the standing foot depth): with the maximal extension (0.30 m) the
    # refined path (0.5 x 0.3 l_leg) would span the whole reachable annulus.
    leg_length=L2,
    actuator_joints=tuple(f"{leg}_motor{k}" for leg in LEGS for k in (1, 2)),
    base_body="torso",
    # The seed's "simplified brushless DC motor model, with a time constant delay in torque
    # acquisition and saturation limits given by the motor specs" (section II-C). The Minitaur's
    # motor constants as published for it (Tan et al. 2018, actuator model): torque constant
    # 0.0954 N m/A, winding resistance 0.186 ohm, 16 V supply; the torque saturates at 3.5 N m
    # (about 60 A). The supply bounds the torque by the back-EMF line (R1) (8.2 N m at rest, zero
    # at 168 rad/s). The torque time constant is the servo's ``tau`` (S2): the specs give none,
    # so it is calibrated (sweeps/minitaur_calibration.toml).
    motor=DCMotor(k_t=0.0954, resistance=0.186, torque_limit=3.5, regen=False, voltage=16.0),
    stand_qpos=stand_qpos,
    leg_ik=feet_to_targets,
    foot_sites=tuple(f"{leg}_foot" for leg in LEGS),
    foot_radius=FOOT_RADIUS,
    fall_height=0.10,
    fall_tilt=math.radians(60.0),
    # Soft gains: the legs sag ~5 mm standing and comply visibly in stance; softer gains (kp 6)
    # let the stance legs fold under dynamic loads so that almost every gait falls.
    servo_defaults={"kp": 20.0, "kd": 0.3, "ki": 0.0, "tau": 0.0},
    foot_pairs=tuple(f"{leg}_floor" for leg in LEGS),
)


def _set_ground_friction(mx, mu):
    """Static Coulomb friction of the foot-floor pairs (the tick's (Q1) value replaces it)."""
    ids = jnp.asarray(MINITAUR.foot_pair_ids)
    return mx.replace(pair_friction=mx.pair_friction.at[ids, 0].set(mu).at[ids, 1].set(mu))


object.__setattr__(MINITAUR, "model_params", (
    ModelParam(ParamSpec("ground.friction", 1.0, "1", 0.0, 5.0,
                         "static Coulomb friction coefficient of the foot-floor contacts, (Q1)"),
               _set_ground_friction),
    ModelParam(ParamSpec("ground.dynamic_ratio", 0.8, "1", 0.0, 1.0,
                         "dynamic over static friction of the feet, (Q1)"), _noop),
    ModelParam(ParamSpec("ground.stribeck_speed", 0.01, "m/s", 1e-6, 10.0,
                         "slip speed of the static-to-dynamic transition, (Q1)"), _noop),
))


MINITAUR_POLAR = PolarQuadruped(
    name="minitaur_polar",
    xml="minitaur_polar.xml",
    description=("Minitaur-like quadruped, 6.36 kg, each five-bar leg as its polar virtual leg (leg "
                 "angle, extension) with the exact five-bar map to the 8 motors; no loop constraints"),
    legs=LEGS,
    leg_length=L2,
    actuator_joints=tuple(f"{leg}_{j}" for leg in LEGS for j in ("angle", "ext")),
    base_body="torso",
    motor=MINITAUR.motor,
    stand_qpos=polar_stand_qpos,
    leg_ik=feet_to_targets,
    foot_sites=MINITAUR.foot_sites,
    foot_radius=FOOT_RADIUS,
    fall_height=MINITAUR.fall_height,
    fall_tilt=MINITAUR.fall_tilt,
    servo_defaults=dict(MINITAUR.servo_defaults),
    foot_pairs=MINITAUR.foot_pairs,
)
object.__setattr__(MINITAUR_POLAR, "model_params", MINITAUR.model_params)

#: The five-bar Minitaur with the speed levers that hold its maps (benchmarks/RESULTS.md, "One
#: H100, 2026-12-25", variant ``sflean3``): the motors' 0.02 N m Coulomb friction (the file's
#: ``frictionloss``) applied by (Q2) outside the solve, the four torso corners' floor contacts
#: frictionless (condim 1: the torso touches the floor mostly as the robot falls), and 3
#: line-search iterations instead of the file's 6. 32 constraint rows instead of 52, 1.35x the
#: steps per second of ``minitaur`` on one H100; the same model otherwise.
MINITAUR_LEAN = dataclasses.replace(
    MINITAUR,
    name="minitaur_lean",
    description=("Minitaur-like quadruped, 6.36 kg, closed-chain five-bar legs, 8 motors; the lean "
                 "solve: motor friction as a smooth torque (Q2), frictionless torso corners, 3 "
                 "line-search iterations (32 constraint rows against 52)"),
    smooth_joint_friction=0.02,
    pair_condims=(("torso_*", 1),),
    ls_iterations=3,
)
object.__setattr__(MINITAUR_LEAN, "model_params", MINITAUR.model_params)
