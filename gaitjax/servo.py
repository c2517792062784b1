"""Joint position PID with a first-order motor torque lag (Minitaur seed, sections II-B, II-C).

Per actuated joint, with error ``e = q* - q``:

    tau_cmd = kp e + kd (qd* - qd) + ki I,     I' = e  (clamped to |I| <= i_limit)      (S1)
    tau' = (tau_cmd - tau) / tau_m                                                     (S2)

and the applied torque saturates at the motor's torque limit. (S2) is the "time constant delay
in torque acquisition" of the seed's motor model, integrated exactly over one control tick
(tau_m = 0 applies the command at once). Soft gains emulate elasticity in the leg actuation.

RHex's leg tracking, RHex eq. (1), theta'' = -k_p (theta - phi) - k_d (theta' - phi'), is (S1)
with ki = 0 (and tau_m = 0): the servo commands a torque rather than an acceleration, and the
leg's inertia turns one into the other (:mod:`gaitjax.gaits.clock` supplies phi and phi').
Lettered tags such as (S1) are gaitjax's own equations, not the papers' (EQUATIONS.md).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gaitjax.params import ParamSpec


class ServoState(NamedTuple):
    integral: jax.Array  #: (nu,) integrated position error (rad s)
    torque: jax.Array  #: (nu,) torque applied at the last tick (N m)


def servo_params(defaults) -> tuple[ParamSpec, ...]:
    """Sweepable servo parameters, with a robot's default gains."""
    return (
        ParamSpec("servo.kp", defaults.get("kp", 5.0), "N m/rad", 0.0, 1e4, "proportional gain"),
        ParamSpec("servo.kd", defaults.get("kd", 0.1), "N m s/rad", 0.0, 1e3, "derivative gain"),
        ParamSpec("servo.ki", defaults.get("ki", 0.0), "N m/(rad s)", 0.0, 1e5, "integral gain"),
        ParamSpec("servo.i_limit", defaults.get("i_limit", 0.2), "rad s", 0.0, 1e3,
                  "anti-windup clamp on the integrated error"),
        ParamSpec("servo.tau", defaults.get("tau", 0.0), "s", 0.0, 1.0,
                  "motor torque time constant (first-order lag)"),
    )


def servo_init(nu: int, dtype=jnp.float32) -> ServoState:
    z = jnp.zeros((nu,), dtype)
    return ServoState(z, z)


def servo_step(p, state: ServoState, q_des, qd_des, q, qd, dt, torque_limit):
    """One control tick of (S1)-(S2): returns (new state, applied torque (nu,) N m).

    ``q_des``, ``qd_des``, ``q``, ``qd``: (nu,) target and measured joint angles (rad) and speeds
    (rad/s); ``dt`` the tick (s); ``torque_limit`` (N m), scalar or (nu,)."""
    e = q_des - q
    integral = jnp.clip(state.integral + e * dt, -p["i_limit"], p["i_limit"])
    cmd = p["kp"] * e + p["kd"] * (qd_des - qd) + p["ki"] * integral  # (S1); RHex eq. (1) when ki = 0
    alpha = 1.0 - jnp.exp(-dt / jnp.maximum(p["tau"], 1e-9))  # (S2) integrated exactly over dt
    torque = jnp.clip(state.torque + alpha * (cmd - state.torque), -torque_limit, torque_limit)  # (S2)
    return ServoState(integral, torque), torque
