"""The gait protocol: what a gait generator is, reads and returns.

It lives below the robots and the gaits, which both speak it (a robot's start hook may ask
the gait where it begins).

A gait generator is a named pair of pure functions, shaped like optax's GradientTransformation,
so that it composes, jits and vmaps like any JAX value:

    init(params, key) -> state
    step(params, state, obs, dt) -> (state, Targets)

``params`` is the generator's own dict of traced scalars (``{"period": ..., "lag": ...}``); every
swept value arrives there as an argument and is never captured by the factory. Discrete choices
that change the computation's structure (which legs form a group, the rotation vector of a
clock) are arguments of the factory and select what is compiled.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, NamedTuple, Protocol, runtime_checkable

import jax

from gaitjax.params import ParamSpec


class Obs(NamedTuple):
    """What a gait generator may read at each control tick.

    Attributes:
      t: time since the start of the rollout (s), scalar.
      q: actuated joint angles (nu,), rad, actuator order.
      qd: actuated joint velocities (nu,), rad/s.
      base_pos: base position (3,), m, world frame.
      base_quat: base orientation (4,), w x y z.
      base_vel: base linear velocity (3,), m/s, world frame.
      base_angvel: base angular velocity (3,), rad/s, local frame.
      sensors: what the robot senses besides (:meth:`gaitjax.robots.base.Robot.sense`), a
        dict of arrays by name: RiSE's ``traction`` (6,) N and ``gripping`` (6,); the biped's
        ``zmp`` (2,), ``zmp_dev`` (2,) m, ``angmom`` () kg m^2/s and ``fz`` (2,) N. Empty for
        robots that sense nothing more. A gait reads what it needs and says so.
    """

    t: jax.Array
    q: jax.Array
    qd: jax.Array
    base_pos: jax.Array
    base_quat: jax.Array
    base_vel: jax.Array
    base_angvel: jax.Array
    sensors: Mapping[str, jax.Array] = {}


class Targets(NamedTuple):
    """Joint position and velocity targets for the servo, (nu,) each, actuator order."""

    q: jax.Array
    qd: jax.Array


class Gait(NamedTuple):
    """A gait generator: its name (the parameter component), parameters and pure functions."""

    name: str
    params: tuple[ParamSpec, ...]
    init: Callable[[dict, jax.Array], Any]
    step: Callable[[dict, Any, Obs, float], tuple[Any, Targets]]
    #: ``valid(state) -> bool``: whether the parameters are valid (a clock gait's PLH is not
    #: tangled); a rollout of an invalid gait is flagged ``invalid`` and fails. None: always.
    valid: Callable[[Any], jax.Array] | None = None


@runtime_checkable
class HumanoidLegs(Protocol):
    """What a biped gait family needs of its robot (the sensor-based gait generator): the leg
    dimensions (m), the analytic leg IK and the multi-link centre-of-mass model, all with the
    torso upright and the soles flat. Points are in the world frame, ankles (2, 3) (R, L)."""

    stand_height: float  #: waist (hip points) above the floor, standing
    ankle_height: float  #: ankle point above the sole's contact plane
    hip_y: float  #: hip points at y = +-hip_y in the torso frame

    def legs_ik(self, waist, ankles): ...  # joint targets (nu,), actuator order

    def com_model(self, waist, ankles): ...  # centre of mass (3,)

    def waist_for_com(self, com, ankles): ...  # the waist (3,) that puts the CoM at ``com``
