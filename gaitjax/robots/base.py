"""The Python face of a robot model: what the rollout and the gait generators need to know.

A :class:`Robot` bundles the MJCF model with the facts that are not in it: which joints the
motors drive (in actuator order), the leg kinematics a foot-path gait needs, the motor model
behind the electrical energy estimate, the standing pose, the fall thresholds and the default
servo gains. Everything here is static (it selects what is compiled); what a user may sweep is
declared as :class:`~gaitjax.params.ParamSpec` by the servo and the gaits, and by
``model_params`` for batched model-field overrides (ground friction, ...).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple

import numpy as np

from gaitjax.errors import UserError
from gaitjax.params import ModelParam  # noqa: F401 (re-exported: a robot's field overrides)

#: models/ at the root of the source tree; an installed package carries a copy (see pyproject).
_MODELS_DIRS = (Path(__file__).resolve().parents[2] / "models",
                Path(__file__).resolve().parents[1] / "models")


def model_path(filename: str) -> Path:
    """Path of an MJCF file shipped with gaitjax (``models/<filename>``)."""
    for d in _MODELS_DIRS:
        p = d / filename
        if p.is_file():
            return p
    raise UserError(f"model file {filename!r} not found in {', '.join(str(d) for d in _MODELS_DIRS)}")


@dataclass(frozen=True)
class MotorModel:
    """A brushless DC motor behind each actuator, for the electrical energy estimate.

    Electrical input power of one motor (copper losses plus mechanical power):
    ``P = tau * omega + R * (tau / k_t)**2`` with ``tau`` the shaft torque (N m), ``omega`` the
    joint speed (rad/s), ``k_t`` the torque constant (N m/A) and ``R`` the winding resistance
    (ohm) of the equivalent single-phase model. ``regen`` says whether negative power returns
    to the battery; without regeneration each motor's power is clipped at zero.
    """

    k_t: float
    resistance: float
    torque_limit: float
    regen: bool = False

    def torque_bounds(self, omega):
        """Speed-dependent torque bounds ``(lo, hi)`` (N m) at joint speeds ``omega``, or None
        where only the symmetric ``torque_limit`` applies (this base model). Static: a motor
        model either has bounds or not."""
        del omega
        return None


@dataclass(frozen=True)
class DCMotor(MotorModel):
    """A DC motor with a supply voltage: the torque bounds (R1) of RHex, the back-EMF line at joint speed omega."""

    voltage: float = 24.0

    def torque_bounds(self, omega):
        """(lo, hi) torque bounds (N m) at joint speeds ``omega`` (rad/s, any shape), (R1) of RHex, the back-EMF line."""
        hi = self.k_t * (self.voltage - self.k_t * omega) / self.resistance
        lo = self.k_t * (-self.voltage - self.k_t * omega) / self.resistance
        return lo, hi

    @property
    def no_load_speed(self) -> float:
        return self.voltage / self.k_t


def winding_temperature_step(temp, current, resistance, r_th, c_th, t_amb, dt):
    """One tick of a motor winding's first-order thermal model, exact for a current held over the tick.

    ``C_th dT/dt = I^2 R - (T - T_amb) / R_th``                                           (H1)

    with T the winding temperature (degC), I the winding current (A), R the winding resistance
    (ohm), R_th the thermal resistance winding to ambient (K/W), C_th the heat capacity (J/K).
    For I constant over the tick the solution is exact (any dt, no stability limit):

    ``T(t + dt) = T_inf + (T(t) - T_inf) exp(-dt / (R_th C_th)),  T_inf = T_amb + I^2 R R_th``  (H2)

    so a constant current gives the closed-form step response
    ``T(t) = T_amb + I^2 R R_th (1 - exp(-t / (R_th C_th)))`` from ``T(0) = T_amb``.
    Arrays broadcast (one entry per motor); pure and jittable.
    """
    import jax.numpy as jnp

    t_inf = t_amb + current ** 2 * resistance * r_th
    # (H2) as T + (T_inf - T)(1 - exp(-dt/tau)), with expm1: dt/tau is ~1e-5, where 1 - exp(.) in
    # float32 would lose the decay rate to round-off (0.4 % per tick)
    return temp - (t_inf - temp) * jnp.expm1(-dt / (r_th * c_th))


class Tick(NamedTuple):
    """What the rollout hands a robot's per-tick metric hook, after the physics step.

    Attributes:
      i: control tick index (int32 scalar); t: its start time (s); dt: the control step (s).
      in_window: the tick lies in the steady-state metrics window (bool scalar).
      d: ``mjx.Data`` after the step; mx: the ``mjx.Model`` the step used (this tick's).
      torque: (nu,) applied torques (N m); targets: the gait's ``Targets``.
      gait_state: the gait's state after this tick's ``gait.step``.
      sensors: what :meth:`Robot.sense` read before the step.
      physics: the robot's physics state after :meth:`Robot.act`.
    """

    i: Any
    t: Any
    dt: float
    in_window: Any
    d: Any
    mx: Any
    torque: Any
    targets: Any
    gait_state: Any
    sensors: Any
    physics: Any


@dataclass(frozen=True, eq=False)
class Robot:
    """Static description of one robot model.

    Attributes:
      name: registry name (``"minitaur"``).
      xml: file name under ``models/``.
      legs: leg names in the order gaits address them.
      leg_length: the length that foot-path gait parameters are multiples of (m).
      actuator_joints: the joint each actuator drives, in actuator order (length nu).
      base_body: the body whose pose defines position, heading, height and tilt.
      motor: the motor model of every actuator.
      stand_qpos: function () -> qpos (nq,) of the standing pose.
      leg_ik: function (feet (n_legs, 2) in each leg's plane, x forward, z up, relative to the
        motor axis) -> joint targets (nu,) in actuator order. Pure and jittable.
      foot_sites: sites at the foot centres, leg order (for recorded trajectories and footfalls).
      foot_radius: radius of the foot spheres (m); a foot is in contact when its centre is
        within foot_radius + 2 mm of the ground.
      fall_height: a rollout whose base is lower than this (m) has fallen.
      fall_tilt: a rollout whose base tilts more than this from upright (rad) has fallen.
      servo_defaults: default gains of the joint position PID (``kp``, ``kd``, ``ki``, ...).
      model_params: sweepable model-field overrides.
    """

    name: str
    xml: str
    legs: tuple[str, ...]
    leg_length: float
    actuator_joints: tuple[str, ...]
    base_body: str
    motor: MotorModel
    stand_qpos: Callable[[], np.ndarray]
    leg_ik: Callable | None = None
    foot_sites: tuple[str, ...] = ()
    foot_radius: float = 0.0
    fall_height: float = 0.05
    fall_tilt: float = 1.0
    servo_defaults: Mapping[str, float] = field(default_factory=dict)
    model_params: tuple[ModelParam, ...] = ()
    description: str = ""
    #: constant power of everything but the motors (W): part of the total power of f_e
    p_electronics: float = 0.0
    #: default per-motor power threshold (W) of f_h, RHex eq. (7); None: the robot has no f_h
    p_threshold: float | None = None

    # ---- physics hooks ------------------------------------------------------------------
    # The one scanned tick (gaitjax.rollout) calls these; each is pure and jittable and a no-op
    # here, so a robot adds its own physics by overriding them, never by a rollout of its own.
    # ``params`` is the rollout's nested parameter pytree; ``mx``/``d`` are mjx.Model/mjx.Data.
    # Python branching is only on static facts (the robot's fields, ``extras``).

    def start(self, mx, d, params, gait, gait_state):
        """The ``mjx.Data`` a rollout starts from: ``d`` holds the standing pose and the random
        initial base velocity; a robot may move the pose or run ``mjx.forward`` here."""
        del mx, params, gait, gait_state
        return d

    def motor_state(self, d):
        """``(q, qd)``, (nu,) each: the motors' angles and speeds in actuator order, what the
        gait observes, the servo tracks and the motor model's power and torque bounds use.
        Here the actuated joints themselves; a robot whose joints are not its motors' (the
        polar Minitaur) maps them."""
        import jax.numpy as jnp

        return d.qpos[jnp.asarray(self.act_qpos)], d.qvel[jnp.asarray(self.act_qvel)]

    def motor_forces(self, d, torque):
        """``d.ctrl`` (nu,) for the motors' shaft torques ``torque`` (nu,, N m, already within the
        motor's bounds). Here the torques themselves: each motor drives its joint."""
        del d
        return torque

    def physics_init(self, mx, d, params):
        """Initial state (a pytree of arrays) of the robot's own per-tick physics."""
        del mx, d, params
        return ()

    def sense(self, mx, d, params, physics) -> dict:
        """Extra sensing before the gait's step: a dict of arrays, the gait's ``obs.sensors``."""
        del mx, d, params, physics
        return {}

    def act(self, mx, d, params, physics, sensors, targets):
        """What acts on the model or data this tick, before ``mjx.step`` (``d.ctrl`` holds the
        torques already): returns ``(mx for this step, d, physics)``."""
        del params, sensors, targets
        return mx, d, physics

    def path_direction(self, mx, heading):
        """Unit (2,) direction f_t (RHex eq. (8)) measures the deviation along: on a floor
        tilted by gravity the in-plane uphill direction, on level ground sideways."""
        import jax.numpy as jnp

        gxy = mx.opt.gravity[:2]
        slope = jnp.sqrt(jnp.sum(gxy ** 2))
        lateral = jnp.array([-heading[1], heading[0]])
        return jnp.where(slope > 1e-6, -gxy / jnp.maximum(slope, 1e-12), lateral)

    @property
    def extra_metrics(self) -> tuple:
        """:class:`~gaitjax.params.MetricSpec` of the robot's own per-rollout metrics."""
        return ()

    def metrics_init(self, mx, d, params, extras: bool):
        """Initial accumulator (a pytree) of the robot's own metrics; ``extras`` (static) asks
        for the large per-rollout extras (force histograms, ...) as well."""
        del mx, d, params, extras
        return ()

    def metrics_update(self, params, macc, acc, tick: Tick, extras: bool):
        """Fold one tick into the robot's accumulator; may also amend the common accumulator
        ``acc`` (:class:`gaitjax.metrics.Acc`: a robot-specific fall). Returns ``(macc, acc)``."""
        del params, tick, extras
        return macc, acc

    def metrics_finalize(self, params, macc, acc, gait_state, extras: bool):
        """``(metrics, extras)``: the robot's own metrics (its :attr:`extra_metrics`, scalars) and,
        when ``extras``, its per-rollout extras (arrays), from the final accumulators."""
        del params, macc, acc, gait_state, extras
        return {}, {}

    def frame(self, tick: Tick) -> dict:
        """What a recorded frame carries besides the common fields (sensors, forces, ...)."""
        del tick
        return {}

    @functools.cached_property
    def path(self) -> Path:
        return model_path(self.xml)

    @functools.cached_property
    def mj_model(self):
        import mujoco

        return mujoco.MjModel.from_xml_path(str(self.path))

    def model_spec(self):
        """The model file as an ``MjSpec``. A robot that edits its model on loading overrides
        this and :meth:`finish_model`; an edit of the model (a variant) starts from both."""
        import mujoco

        return mujoco.MjSpec.from_file(str(self.path))

    def finish_model(self, m):
        """The robot's edits of its compiled model, in place (none here); returns ``m``."""
        return m

    @functools.cached_property
    def total_mass(self) -> float:
        """Total mass (kg) of the unmodified model, m_sys of Minitaur eq. (1) (the rollouts sum the
        masses of the model they run, overrides included)."""
        return float(np.sum(self.mj_model.body_mass))

    @functools.cached_property
    def act_qpos(self) -> np.ndarray:
        """qpos addresses of the actuated joints, actuator order."""
        m = self.mj_model
        return np.array([m.jnt_qposadr[m.joint(j).id] for j in self.actuator_joints])

    @functools.cached_property
    def act_qvel(self) -> np.ndarray:
        """qvel addresses of the actuated joints, actuator order."""
        m = self.mj_model
        return np.array([m.jnt_dofadr[m.joint(j).id] for j in self.actuator_joints])

    @functools.cached_property
    def base_id(self) -> int:
        return int(self.mj_model.body(self.base_body).id)

    @functools.cached_property
    def foot_site_ids(self) -> np.ndarray:
        return np.array([self.mj_model.site(s).id for s in self.foot_sites], dtype=np.int32)

    @property
    def nu(self) -> int:
        return len(self.actuator_joints)
