"""Elliptical foot paths with a two-parameter gait timing (Minitaur seed, sections II-A, II-B).

Every foot follows the same ellipse in its leg plane, with the same period and its own phase
offset. In the leg frame (x forward, z up, origin on the motor axis), with the leg phase
``theta_i = 2 pi t / period + offset_i``:

    x = a cos(theta),   z = -depth - b sin(theta)                                (E1)

then rotated by ``tilt`` about the ellipse centre. The foot is lowest at theta = pi/2, where it
moves backward at speed ``2 pi a / period``: that is the stance half, which drives the body
forward. ``a`` and ``b`` are the semi-major (along the direction of travel) and semi-minor
(vertical) radii, given as multiples of the robot's leg length.

Phase offsets from two parameters (section II-A), hind left first:

    offset_HL = 0,   offset_HR = pi * s,   offset_FL = -lag,   offset_FR = pi * s - lag     (E2)

with ``s = 0`` for left/right symmetric gaits and ``s = 1`` for antisymmetric ones (the sides
180 degrees apart), and ``lag`` in [0, 2 pi) how far each fore foot lags behind the hind foot
on its side. Symmetric with lag 0 is a pronk, with lag pi a bound; antisymmetric with lag pi a
trot, with lag 0 a pace, with lag near pi/2 or 3 pi/2 a four-beat walk.

The path amplitude ramps up from zero over ``ramp`` seconds (smoothstep), so every rollout
starts from the standing pose without a jump. Joint targets come from the robot's analytic leg
IK; their velocities are the exact time derivative (forward-mode ``jax.jvp``).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from gaitjax.gaits.base import Gait, Obs, Targets
from gaitjax.params import ParamSpec
from gaitjax.robots.base import Robot

#: leg order of the phase offsets (E2); the robot's legs must carry these names.
LEG_ORDER = ("FL", "FR", "HL", "HR")

SYMMETRY = {"symmetric": 0.0, "antisymmetric": 1.0}


def phase_offsets(lag, s):
    """Phase offsets (rad) of FL, FR, HL, HR from the fore-leg lag and the symmetry flag, (E2)."""
    return jnp.stack([-lag, jnp.pi * s - lag, jnp.zeros_like(lag), jnp.pi * s])


def foot_on_ellipse(theta, a, b, depth, tilt):
    """Foot (x, z) at leg phase ``theta`` on the tilted ellipse (E1); a, b, depth in metres."""
    ex = a * jnp.cos(theta)
    ez = -b * jnp.sin(theta)
    c, s = jnp.cos(tilt), jnp.sin(tilt)
    return c * ex - s * ez, -depth + s * ex + c * ez


def _smoothstep(u):
    u = jnp.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def ellipse(robot: Robot) -> Gait:
    """The elliptical foot-path generator for a four-legged robot with analytic leg IK."""
    if robot.leg_ik is None or tuple(robot.legs) != LEG_ORDER:
        raise ValueError(f"the ellipse gait needs a quadruped with legs {LEG_ORDER} and leg_ik")
    L = robot.leg_length
    params = (
        ParamSpec("ellipse.period", 0.5, "s", 0.05, 20.0, "time for one pass of the ellipse"),
        ParamSpec("ellipse.lag", math.pi, "rad", 0.0, 2 * math.pi,
                  "phase lag of each fore foot behind the hind foot on its side",
                  display=(math.pi, "pi rad")),
        ParamSpec("ellipse.symmetry", "antisymmetric", "1", doc="left/right sides in phase or 180 deg apart",
                  choices=SYMMETRY),
        # radii in leg lengths: a pure number (unit "1"), the doc says of what
        ParamSpec("ellipse.a", 0.5, "1", 0.0, 1.0,
                  f"semi-major radius along the direction of travel, in leg lengths ({L:g} m)"),
        ParamSpec("ellipse.b", 0.3, "1", 0.0, 1.0,
                  f"semi-minor radius, vertical, in leg lengths ({L:g} m)"),
        ParamSpec("ellipse.depth", 0.20, "m", 0.0, 1.0, "ellipse centre below the motor axis"),
        ParamSpec("ellipse.tilt", 0.0, "rad", -math.pi / 2, math.pi / 2,
                  "tilt of the major axis, positive raises its front"),
        ParamSpec("ellipse.ramp", 0.5, "s", 0.0, 10.0, "time over which the path grows from the stance point"),
    )

    def init(p, key):
        del p, key
        return ()

    def targets_at(p, t):
        amp = _smoothstep(t / jnp.maximum(p["ramp"], 1e-6))
        theta = 2.0 * jnp.pi * t / p["period"] + phase_offsets(p["lag"], p["symmetry"])
        x, z = foot_on_ellipse(theta, amp * p["a"] * L, amp * p["b"] * L, p["depth"], p["tilt"])
        return robot.leg_ik(jnp.stack([x, z], axis=-1))

    def step(p, state, obs: Obs, dt):
        del dt
        q, qd = jax.jvp(lambda t: targets_at(p, t), (obs.t,), (jnp.ones_like(obs.t),))
        return state, Targets(q, qd)

    return Gait("ellipse", params, init, step)


def gait_name(symmetry: float, lag: float) -> str:
    """Name of the footfall pattern that the timing (E2) prescribes, after Hildebrand (1965).

    Classified from the phase offsets alone (the commanded timing, not the observed footfalls):
    with the fore-leg lag wrapped to [0, 2 pi) and a tolerance of pi/4 around the pure patterns,

    - symmetric sides: lag ~ 0 pronk, lag ~ pi bound, otherwise a half-bound (the fore pair
      strikes between the hind strikes);
    - antisymmetric sides: lag ~ pi trot (diagonal pairs in phase), lag ~ 0 pace (lateral
      pairs in phase), lag in (pi/4, 3pi/4) a diagonal-sequence four-beat walk (hind left,
      fore right, hind right, fore left), lag in (5pi/4, 7pi/4) a lateral-sequence walk.
    """
    lag = float(lag) % (2 * math.pi)
    near = lambda target: abs((lag - target + math.pi) % (2 * math.pi) - math.pi) <= math.pi / 4  # noqa: E731
    if float(symmetry) < 0.5:
        if near(0.0):
            return "pronk"
        if near(math.pi):
            return "bound"
        return "half-bound"
    if near(math.pi):
        return "trot"
    if near(0.0):
        return "pace"
    return "walk (diagonal sequence)" if lag < math.pi else "walk (lateral sequence)"
