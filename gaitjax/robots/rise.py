"""RiSE-like climbing hexapod on a wall whose angle is a parameter (RiSE seed, section V-A).

The model (``models/rise.xml``): a 0.41 m, 2.8 kg body lying on the wall (the plane z = 0),
head up the wall (+x); six legs of two joints, the wing (lifts the foot off the wall) and the
crank (moves it along the wall), legs 1-3 left front to back and 4-6 right (the seed's Fig. 1
numbering). Each foot carries a 3-axis force sensor; the fore-aft traction the gait's force
balancing reads is its component along the body's axis in the wall plane, positive when the
wall holds the foot up (the foot pulls the robot up the wall).

The wall angle is a batched override of gravity, ``rise.wall`` (rad from horizontal; 75 deg
the seed's test wall, 90 deg vertical). The surface friction of the feet is ``rise.friction``
(the six foot-wall contact pairs). The grip (the robot's :meth:`Climber.act` hook applies it each
control tick) is MuJoCo's adhesion actuator done by hand, as MJX lacks adhesion:

- a foot *grips* while its wing is commanded onto the wall (wing target <= 0, i.e. from
  attachment to detachment), it is at the wall (its surface within ``GRIP_GAP`` = 10 mm, the
  reach of the pull, as an adhesion actuator acts within its geom's margin) and its spines have
  not torn out; a gripping foot is pulled onto the wall with ``rise.grip`` newtons
  (``d.xfrc_applied`` on the foot), which the contact's Coulomb friction turns into traction:
  a foot slides once its traction exceeds ``friction x (grip + its share of the normal load)``;
- *overload*: a foot whose traction exceeds ``rise.load_limit`` newtons tears out (the spines
  let go) and stays released, pulled by nothing, until its wing lifts it off the wall and puts
  it down again. Uneven loading thus costs grip: a foot carrying more than its share is lost
  for the rest of its stance and the others take its load.

Falling (besides the usual tilt and divergence flags): the body slides more than
``FALL_SLIDE`` down the wall below where it started, or its centre comes more than ``FALL_OFF``
off the wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax.protocol import Obs
from gaitjax.metrics import rise as MR
from gaitjax.params import ParamSpec
from gaitjax.robots.base import ModelParam, MotorModel, Robot

LEGS = ("leg1", "leg2", "leg3", "leg4", "leg5", "leg6")
BODY_HEIGHT = 0.06  #: body centre off the wall, standing (m)
FOOT_RADIUS = 0.01
LEG_REACH = 0.10  #: hip to foot, in the wall plane (m)
G = 9.81
#: a foot grips only when its centre is within this of touching the wall (m)
GRIP_GAP = 0.010
#: the body has fallen when it slid this far down the wall below its start (m)
FALL_SLIDE = 0.15
#: ... or when its centre is this far off the wall (m) (standing: BODY_HEIGHT)
FALL_OFF = 0.20



class Grip(NamedTuple):
    """The grip's per-tick state (leg order)."""

    torn: jax.Array  #: (6,) bool: spines torn out, until the foot is lifted
    holds: jax.Array  #: (6,) bool: the foot was pulled onto the wall this tick
    new_tear: jax.Array  #: (6,) bool: the foot tore out this tick


class ClimbAcc(NamedTuple):
    """The climber's own metric accumulators."""

    x0: jax.Array  #: where the body started along the wall (m)
    n_tears: jax.Array  #: tear-outs over the rollout, until a fall
    grip_time: jax.Array  #: (6,) time each foot gripped in the window (s)
    profile: Any  #: :class:`gaitjax.metrics.rise.Profile`, or () without extras


def traction_of(robot, d):
    """Fore-aft traction (6,) N of each foot: the sensor force, into the world, along the body's
    axis projected on the wall (z = 0), signed positive when the wall holds the foot up."""
    adr = jnp.asarray(robot.sensor_adr)
    f_site = d.sensordata[adr]  # (6, 3): force on the leg from the foot, in the site frame
    rot = d.site_xmat[jnp.asarray(robot.foot_site_ids)].reshape(-1, 3, 3)
    f_world = jnp.einsum("nij,nj->ni", rot, f_site)
    ax = jnp.asarray(d.xmat[robot.base_id]).reshape(3, 3)[:, 0]
    fwd = ax * jnp.array([1.0, 1.0, 0.0], ax.dtype)
    fwd = fwd / jnp.maximum(jnp.linalg.norm(fwd), 1e-9)
    return -(f_world @ fwd)  # the sensor reads the foot's push on the leg: minus the wall's hold


def wall_gravity(angle):
    """Gravity (3,) for a wall ``angle`` rad from horizontal: 9.81 (-sin a, 0, -cos a)."""
    return G * jnp.stack([-jnp.sin(angle), jnp.zeros_like(angle), -jnp.cos(angle)])


@dataclass(frozen=True, eq=False)
class Climber(Robot):
    """A :class:`Robot` that climbs a wall with gripping feet.

    Attributes:
      foot_bodies: the foot bodies (leg order), where the grip force acts.
      force_sensors: the 3-axis force sensors at the feet (leg order).
      wing_joints: each leg's wing joint (leg order); its target decides whether the foot grips.
    """

    foot_bodies: tuple[str, ...] = ()
    force_sensors: tuple[str, ...] = ()
    wing_joints: tuple[str, ...] = ()

    # ---- physics hooks (called by gaitjax.rollout's one scanned tick) --------------------------
    def start(self, mx, d, params, gait, gait_state):
        """Start in the gait's pose: the joints where the gait puts them at its start (its targets
        once any start-up ramp is over, the clock not advanced), the body lowered onto the wall
        until its lowest foot touches, then ``mjx.forward`` for the first tick's sensors. Starting
        in the gait's pose, rather than blending into it while gripping, spares the feet the
        start-up transient."""
        from mujoco import mjx

        qpos0, dtype = d.qpos, d.qpos.dtype
        n = len(self.legs)
        z = jnp.zeros((self.nu,), dtype)
        obs = Obs(jnp.asarray(1e3, dtype), z, z, qpos0[:3], qpos0[3:7], jnp.zeros(3), jnp.zeros(3),
                  {"traction": jnp.zeros(n), "gripping": jnp.ones(n)})
        _, tgt = gait.step(params[gait.name], gait_state, obs, 0.0)
        qpos = qpos0.at[jnp.asarray(self.act_qpos)].set(tgt.q.astype(dtype))
        dk = mjx.kinematics(mx, d.replace(qpos=qpos))
        gap = jnp.min(dk.site_xpos[jnp.asarray(self.foot_site_ids), 2]) - self.foot_radius
        return mjx.forward(mx, d.replace(qpos=qpos.at[2].add(-gap)))

    def physics_init(self, mx, d, params):
        off = jnp.zeros(len(self.legs), bool)
        return Grip(off, off, off)

    def _touching(self, d):
        return d.site_xpos[jnp.asarray(self.foot_site_ids), 2] - self.foot_radius < GRIP_GAP

    def sense(self, mx, d, params, physics) -> dict:
        """``traction`` (6,) N, positive holding the robot up, ``touching`` (6,) bool (the foot
        is within the grip's reach of the wall) and ``gripping`` (6,) 0/1."""
        touching = self._touching(d)
        return {"traction": traction_of(self, d), "touching": touching,
                "gripping": (touching & ~physics.torn).astype(d.qpos.dtype)}

    def act(self, mx, d, params, physics, sensors, targets):
        """The grip: pressed feet that touch the wall hold on until overloaded."""
        rp = params["rise"]
        touching = sensors["touching"]  # sensed this tick, before the step: the pose act sees
        pressed = targets.q[jnp.asarray(self.wing_act)] <= 0.0
        over = sensors["traction"] > rp["load_limit"]
        new_tear = pressed & ~physics.torn & over & touching
        torn = (physics.torn | new_tear) & pressed  # lifting the foot resets the spines
        holds = pressed & touching & ~torn
        xfrc = jnp.zeros_like(d.xfrc_applied).at[jnp.asarray(self.foot_body_ids), 2].set(
            -rp["grip"] * holds.astype(d.qpos.dtype))
        return mx, d.replace(xfrc_applied=xfrc), Grip(torn, holds, new_tear)

    def path_direction(self, mx, heading):
        """On the wall, f_t measures the drift sideways to the climb (the wall's tilt is not a
        hillside to traverse)."""
        return jnp.array([-heading[1], heading[0]])

    def metrics_init(self, mx, d, params, extras: bool):
        dtype = d.qpos.dtype
        n = len(self.legs)
        prof = MR.profile_init(n, dtype) if extras else ()
        return ClimbAcc(d.qpos[0], jnp.zeros((), dtype), jnp.zeros(n, dtype), prof)

    def metrics_update(self, params, macc, acc, tick, extras: bool):
        """Climbing falls (sliding down, coming off the wall), tear-outs, grip time and, with
        extras, the force profile by leg phase psi_i = phi - rho_i of the offsets gait."""
        dtype = tick.d.qpos.dtype
        pos = tick.d.qpos[:3]
        ok = ~acc.diverged
        slid = ok & ((pos[0] < macc.x0 - FALL_SLIDE) | (pos[2] > FALL_OFF))
        acc = acc._replace(fell=acc.fell | slid, t_fall=jnp.where(slid & ~acc.fell, tick.t + tick.dt, acc.t_fall))
        up = (ok & ~acc.fell).astype(dtype)
        w = tick.in_window.astype(dtype) * up
        g = tick.physics
        prof = macc.profile
        if extras:  # static
            prof = MR.profile_update(prof, tick.gait_state.phi - tick.gait_state.rho, tick.sensors["traction"], w)
        return ClimbAcc(macc.x0, macc.n_tears + up * jnp.sum(g.new_tear.astype(dtype)),
                        macc.grip_time + w * g.holds.astype(dtype) * tick.dt, prof), acc

    def metrics_finalize(self, params, macc, acc, gait_state, extras: bool):
        if not extras:
            return {}, {}
        return {}, dict(macc.profile._asdict(), n_tears=macc.n_tears, grip_time=macc.grip_time,
                         rho=gait_state.rho)

    def frame(self, tick) -> dict:
        return {"traction": tick.sensors["traction"], "grip": tick.physics.holds}

    # ---- static index arrays -----------------------------------------------------------
    @property
    def foot_body_ids(self) -> np.ndarray:
        m = self.mj_model
        return np.array([m.body(b).id for b in self.foot_bodies], dtype=np.int32)

    @property
    def sensor_adr(self) -> np.ndarray:
        """(6, 3) sensordata addresses of each foot's force sensor."""
        m = self.mj_model
        return np.array([m.sensor_adr[m.sensor(s).id] + np.arange(3) for s in self.force_sensors])

    @property
    def wing_act(self) -> np.ndarray:
        return np.array([self.actuator_joints.index(j) for j in self.wing_joints])


def stand_qpos() -> np.ndarray:
    """qpos (25,): body flat on the wall at BODY_HEIGHT, every foot touching it, joints at 0
    (crank, wing and the passive lateral slide of each leg)."""
    q = np.zeros(7 + 3 * len(LEGS))
    q[2] = BODY_HEIGHT
    q[3] = 1.0
    return q


def _make() -> Climber:
    r = Climber(
        name="rise",
        xml="rise.xml",
        description="RiSE-like climbing hexapod, 2.8 kg, 0.41 m, two-joint legs with gripping feet, on a wall",
        legs=LEGS,
        leg_length=LEG_REACH,
        actuator_joints=tuple(f"{leg}_{j}" for leg in LEGS for j in ("crank", "wing")),
        base_body="body",
        # a small geared DC motor per joint: 2.5 N m at the joint, 0.5 N m/A, 3 ohm
        motor=MotorModel(k_t=0.5, resistance=3.0, torque_limit=2.5, regen=False),
        stand_qpos=stand_qpos,
        foot_sites=tuple(f"{leg}_foot" for leg in LEGS),
        foot_radius=FOOT_RADIUS,
        fall_height=-1.0,  # the wall is z = 0: falls are sliding down or coming off it (below)
        fall_tilt=math.radians(60.0),
        # soft joints (800 N/m at the foot, the stand-in for RiSE's compliant legs), damping
        # ratio 0.7 with the reflected inertia ~2.6e-3 kg m^2
        servo_defaults={"kp": 8.0, "kd": 0.2, "ki": 0.0, "tau": 0.0},
        foot_bodies=tuple(f"{leg}_foot" for leg in LEGS),
        force_sensors=tuple(f"{leg}_force" for leg in LEGS),
        wing_joints=tuple(f"{leg}_wing" for leg in LEGS),
    )
    m = r.mj_model
    pair_ids = np.array([m.pair(f"{leg}_wall").id for leg in LEGS], dtype=np.int64)

    def wall(mx, a):
        return mx.replace(opt=mx.opt.replace(gravity=wall_gravity(a).astype(mx.opt.gravity.dtype)))

    def friction(mx, mu):
        return mx.replace(pair_friction=mx.pair_friction.at[pair_ids, 0].set(mu).at[pair_ids, 1].set(mu))

    mps = (
        ModelParam(ParamSpec("rise.wall", round(math.radians(75.0), 6), "rad", 0.0, math.radians(100.0),
                             "wall angle from horizontal (75 deg: the seed's test wall; 90 deg: vertical)",
                             display=(math.pi / 180, "degree")), wall),
        ModelParam(ParamSpec("rise.friction", 1.0, "1", 0.0, 5.0, "Coulomb friction of the feet on the wall"),
                   friction),
        ModelParam(ParamSpec("rise.grip", 18.0, "N", 0.0, 200.0,
                             "grip: force pulling each gripping foot onto the wall (adhesion stand-in)"),
                   lambda mx, v: mx),
        ModelParam(ParamSpec("rise.load_limit", 18.0, "N", 0.0, 500.0,
                             "traction above which a foot's spines tear out until it is placed again"),
                   lambda mx, v: mx),
    )
    object.__setattr__(r, "model_params", mps)
    return r


RISE = _make()

__all__ = ["ClimbAcc", "Climber", "Grip", "LEGS", "RISE", "traction_of", "wall_gravity"]
