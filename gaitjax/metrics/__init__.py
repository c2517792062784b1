"""Metrics accumulated on line inside the scanned rollout step.

Nothing here stores a trajectory: each rollout carries a small :class:`Acc` of running sums and
flags, updated once per control tick, and :func:`finalize` turns it into the per-rollout
metrics declared in :data:`METRICS`. Everything is a pure function of arrays (vmappable).

Steady-state window: the metrics of motion and energy cover ``settle <= t < duration``; the
fall and divergence flags cover the whole rollout.

Cost of transport, the seed's eq. (1):

    CoT = E_in / (m_sys g d)                                                        (1)

with E_in the electrical input energy over the window, m_sys the total system mass, g = 9.81
and d the distance travelled along the initial heading over the window. A rollout that fell,
diverged, or did not move forward (d <= 0) has CoT = inf.

The RHex seed's performance criteria (section IV), over the same window of length T_w:

    f_e = P_av / (m g v_av)                                                          (5)
    f_s = P_av / (m g v_av^3)                                                        (6)
    f_h = int max{P - P_th, 0} dt                                                    (7)
    f_t = s                                                                          (8)

with P_av the average *total* power (motors' electrical input plus the robot's constant
electronics power, footnote 6), v_av = d / T_w, m the total mass (model-field overrides such as a
payload included). For f_h, P is each hip motor's electrical power and the excess is summed
over motors (a motor overheats from its own power), P_th the parameter ``cost.p_threshold``
of robots that declare it. For f_t, s is the distance the robot ends up off the
constant-elevation path through its start: the displacement along the uphill direction of the
floor (the in-plane direction opposite to gravity's tilt), or, on level ground, sideways to the
initial heading.

The seed's f_h and f_t trials cover a fixed distance (2 m climbs and traversals), ours a fixed
time; both are therefore scaled to a 2 m trial at the window's average progress:
f_h = (D / d) int_window max{P - P_th, 0} dt and f_t = (D / d) s, D = 2 m (:data:`TRIAL_DISTANCE`),
so that standing still is not a cheap way to stay cool or on course. Every cost is inf when the
gait failed or made no forward progress (d <= 0). Costs are minimised.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gaitjax.params import MetricSpec

G = 9.81
#: the seed's trial distance for f_h and f_t (m): 2 m climbs and traversals
TRIAL_DISTANCE = 2.0
#: a joint speed above this (rad/s), or any non-finite state, counts as divergence
DIVERGENCE_SPEED = 1e3

METRICS: tuple[MetricSpec, ...] = (
    MetricSpec("cot", "1", "cost of transport, eq. (1), electrical input energy; inf if failed or no forward progress", cost=True),
    MetricSpec("cot_mech", "1", "cost of transport from positive mechanical work; inf if failed or no forward progress", cost=True),
    MetricSpec("distance", "m", "distance along the initial heading over the window", lower_is_better=False),
    MetricSpec("speed", "m/s", "average speed along the initial heading over the window", lower_is_better=False),
    MetricSpec("lateral", "m", "sideways drift over the window (absolute)"),
    MetricSpec("energy_elec", "J", "electrical input energy over the window (motor model)"),
    MetricSpec("energy_mech", "J", "positive mechanical work of the motors over the window"),
    MetricSpec("power", "W", "average electrical input power over the window"),
    MetricSpec("height", "m", "mean base height over the window", lower_is_better=False),
    MetricSpec("tilt_max", "rad", "largest tilt of the base from upright over the whole rollout"),
    MetricSpec("time_upright", "s", "time until the first fall, or the duration", lower_is_better=False),
    MetricSpec("f_e", "1", "specific resistance, eq. (5), total power; inf if failed or no forward progress", cost=True),
    MetricSpec("f_s", "s^2/m^2", "speed criterion P_av / (m g v^3), eq. (6); inf if failed or no forward progress", cost=True),
    MetricSpec("f_h", "J", "motor power above the threshold, integrated, eq. (7), per 2 m trial; inf if failed or no progress", cost=True),
    MetricSpec("f_t", "m", "deviation from the constant-elevation path, eq. (8), per 2 m trial; inf if failed or no progress", cost=True),
    MetricSpec("energy_total", "J", "total electrical energy over the window: motors plus electronics"),
    MetricSpec("fell", "1", "the base fell below the height or beyond the tilt threshold", kind="flag"),
    MetricSpec("diverged", "1", "the state became non-finite or a joint speed exploded", kind="flag"),
    MetricSpec("invalid", "1", "the gait's parameters were invalid (a tangled PLH)", kind="flag"),
    MetricSpec("failed", "1", "fell, diverged or invalid", kind="flag"),
)


class Acc(NamedTuple):
    """Running state of the metrics of one rollout."""

    e_elec: jax.Array
    e_mech: jax.Array
    pos_start: jax.Array  # (3,) base position at the start of the window
    pos_last: jax.Array  # (3,) last finite base position
    height_sum: jax.Array
    tilt_max: jax.Array
    fell: jax.Array  # bool
    diverged: jax.Array  # bool
    t_fall: jax.Array
    e_over: jax.Array = None  # f_h's integral, eq. (7)


def acc_init(pos0, dtype=jnp.float32) -> Acc:
    z = jnp.zeros((), dtype)
    return Acc(z, z, pos0, pos0, z, z, jnp.array(False), jnp.array(False), jnp.array(jnp.inf, dtype), z)


def metric_params(robot) -> tuple:
    """Parameters of the costs a robot's rollouts take: f_h's threshold, for robots that set one."""
    from gaitjax.params import ParamSpec

    if robot.p_threshold is None:
        return ()
    return (ParamSpec("cost.p_threshold", float(robot.p_threshold), "W", 0.0, 1e4,
                      "per-motor electrical power above which f_h, eq. (7), accumulates"),)


def motor_power_each(torque, qd, motor):
    """Electrical power of each motor (W), clipped at 0 without regeneration, (M1)."""
    elec = torque * qd + motor.resistance * (torque / motor.k_t) ** 2
    return elec if motor.regen else jnp.maximum(elec, 0.0)


def motor_power(torque, qd, motor):
    """Electrical and positive mechanical power (W), summed over motors, (M1)-(M2).

    Electrical: P = tau omega + R (tau / k_t)^2 per motor, clipped at 0 per motor unless the
    motor model allows regeneration (then only the sum is clipped).            (M1)
    Mechanical: sum of max(tau omega, 0).                                      (M2)
    """
    mech = torque * qd
    elec = mech + motor.resistance * (torque / motor.k_t) ** 2
    p_elec = jnp.maximum(jnp.sum(elec), 0.0) if motor.regen else jnp.sum(jnp.maximum(elec, 0.0))
    return p_elec, jnp.sum(jnp.maximum(mech, 0.0))


def up_z(quat):
    """z component of the base's up axis in the world (cosine of the tilt), quat w x y z."""
    return 1.0 - 2.0 * (quat[1] ** 2 + quat[2] ** 2)


def acc_update(acc: Acc, *, t, in_window, before_window, qpos, qvel, torque, qd, motor,
               dt, fall_height, fall_tilt_cos, p_threshold=jnp.inf) -> Acc:
    """Fold one control tick into the accumulator (all branches are selects: no host syncs)."""
    finite = jnp.all(jnp.isfinite(qpos)) & jnp.all(jnp.isfinite(qvel)) & (jnp.max(jnp.abs(qvel)) < DIVERGENCE_SPEED)
    diverged = acc.diverged | ~finite
    ok = ~diverged
    pos = qpos[:3]
    uz = up_z(qpos[3:7])
    fell_now = ok & ((pos[2] < fall_height) | (uz < fall_tilt_cos))
    t_fall = jnp.where(fell_now & ~acc.fell, t, acc.t_fall)
    p_elec, p_mech = motor_power(torque, qd, motor)
    w = (in_window & ok).astype(acc.e_elec.dtype)
    over = jnp.sum(jnp.maximum(motor_power_each(torque, qd, motor) - p_threshold, 0.0))  # eq. (7)
    tilt = jnp.arccos(jnp.clip(uz, -1.0, 1.0))
    return Acc(
        e_elec=acc.e_elec + w * jnp.where(ok, p_elec, 0.0) * dt,
        e_mech=acc.e_mech + w * jnp.where(ok, p_mech, 0.0) * dt,
        pos_start=jnp.where(before_window & ok, pos, acc.pos_start),
        pos_last=jnp.where(ok, pos, acc.pos_last),
        height_sum=acc.height_sum + w * jnp.where(ok, pos[2], 0.0),
        tilt_max=jnp.where(ok, jnp.maximum(acc.tilt_max, tilt), acc.tilt_max),
        fell=acc.fell | fell_now,
        diverged=diverged,
        t_fall=t_fall,
        e_over=acc.e_over + w * jnp.where(ok, over, 0.0) * dt,
    )


def finalize(acc: Acc, *, heading, window_time, n_window, duration, mass, p_electronics=0.0,
             uphill=None, invalid=False) -> dict:
    """Per-rollout metrics from the accumulator; every value finite except the costs, inf on failure.

    ``uphill``: unit (2,) in-plane uphill direction for f_t, or None (level: sideways).
    ``invalid``: the gait's parameters were outside their valid set (a failure like a fall).
    """
    disp = acc.pos_last - acc.pos_start
    hx, hy = heading[0], heading[1]
    distance = disp[0] * hx + disp[1] * hy
    lateral = jnp.abs(disp[1] * hx - disp[0] * hy)
    invalid = jnp.asarray(invalid)
    failed = acc.fell | acc.diverged | invalid
    moving = (distance > 0.0) & ~failed
    denom = mass * G * jnp.where(moving, distance, 1.0)
    cot = jnp.where(moving, acc.e_elec / denom, jnp.inf)
    cot_mech = jnp.where(moving, acc.e_mech / denom, jnp.inf)
    e_total = acc.e_elec + p_electronics * window_time
    f_e = jnp.where(moving, e_total / denom, jnp.inf)  # eq. (5): (E/T) / (m g d/T)
    v = jnp.where(moving, distance, 1.0) / window_time
    f_s = jnp.where(moving, (e_total / window_time) / (mass * G * v**3), jnp.inf)  # eq. (6)
    trial = TRIAL_DISTANCE / jnp.where(moving, distance, 1.0)  # our window scaled to a 2 m trial
    f_h = jnp.where(moving, acc.e_over * trial, jnp.inf)  # eq. (7)
    dev = lateral if uphill is None else jnp.abs(disp[0] * uphill[0] + disp[1] * uphill[1])
    f_t = jnp.where(moving, dev * trial, jnp.inf)  # eq. (8)
    return {
        "cot": cot,
        "cot_mech": cot_mech,
        "distance": distance,
        "speed": distance / window_time,
        "lateral": lateral,
        "energy_elec": acc.e_elec,
        "energy_mech": acc.e_mech,
        "power": acc.e_elec / window_time,
        "height": acc.height_sum / jnp.maximum(n_window, 1),
        "tilt_max": acc.tilt_max,
        "f_e": f_e,
        "f_s": f_s,
        "f_h": f_h,
        "f_t": f_t,
        "energy_total": e_total,
        "time_upright": jnp.minimum(acc.t_fall, duration),
        "fell": acc.fell.astype(jnp.int8),
        "diverged": acc.diverged.astype(jnp.int8),
        "invalid": invalid.astype(jnp.int8),
        "failed": failed.astype(jnp.int8),
    }
