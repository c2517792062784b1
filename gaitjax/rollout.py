"""The rollout: one scanned control tick for every robot, the gait in the loop.

:func:`rollout` is the pure function of one rollout, for a parameter pytree
``{component: {leaf: scalar}}`` and a PRNG key:

1. apply the model-field overrides (``ground.friction``, ``terrain.kind``, ...) to a copy of
   the mjx.Model, and sum the (overridden) mass, so that a payload counts;
2. start from the robot's standing pose with a small random base velocity drawn from the key,
   then let the robot move it (:meth:`Robot.start <gaitjax.robots.base.Robot.start>`);
3. scan ``n_steps`` control ticks; each tick:

   - reads an :class:`~gaitjax.gaits.base.Obs`, the robot's extra sensing in ``obs.sensors``
     (:meth:`Robot.sense`);
   - runs ``gait.step`` (joint targets) and the servo (torques, clipped to the motor's
     torque-speed bounds where its model has them, :meth:`MotorModel.torque_bounds`);
   - lets the robot act on the model or data (:meth:`Robot.act`: grip forces, a course's
     slope and softness, ground bumps), then takes one ``mjx.step``;
   - folds the tick into the common metric accumulator (:mod:`gaitjax.metrics`) and the
     robot's own (:meth:`Robot.metrics_update`);
4. return the common metrics and the robot's own (:meth:`Robot.metrics_finalize`).

A gait that declares ``valid`` (the clock gait: its PLH is not tangled) has its rollout flagged
``invalid`` (and so ``failed``, every cost inf) where ``valid(state)`` is false.

No trajectory is kept unless ``record`` asks for one. The step body has no Python branching on
traced values and no host synchronisation. :class:`Evaluator` is the thin jitted and vmapped
wrapper; it compiles once per batch size, and changing any parameter value reuses the
compiled function.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import types
from typing import Any, Mapping, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax import metrics as M
from gaitjax.protocol import Gait, Obs
from gaitjax.params import ParamSet, nest
from gaitjax.robots.base import Robot, Tick
from gaitjax.servo import servo_init, servo_params, servo_step

#: standard deviation of the random initial base velocity (m/s and rad/s)
INIT_NOISE = 0.01


def _mjx():
    from mujoco import mjx  # noqa: WPS433 (imported lazily: it prints a warning about warp)

    return mjx


def param_set(robot: Robot, gait: Gait) -> ParamSet:
    """Every parameter a rollout of ``robot`` with ``gait`` accepts: gait, servo, model fields."""
    return ParamSet(tuple(gait.params) + servo_params(robot.servo_defaults)
                    + tuple(mp.spec for mp in robot.model_params) + M.metric_params(robot)
                    + M.trial_params(robot))


def metric_specs(robot: Robot) -> tuple:
    """The metrics (``MetricSpec``) a rollout of ``robot`` returns: the common
    :data:`gaitjax.metrics.METRICS`, then the robot's own (:attr:`Robot.extra_metrics`)."""
    feet = M._trial.foot_pair_geoms(robot) is not None  # the aerial phase needs declared foot pairs
    return tuple(m for m in M.METRICS if feet or m.name != "aerial") + tuple(robot.extra_metrics)


class Start(NamedTuple):
    """What a rollout of one robot starts from, built once on the host (static arrays).

    Attributes:
      mx: the ``mjx.Model``; d0: an ``mjx.Data`` of it; qpos0: the standing pose (nq,);
      heading: unit (2,) initial heading in the ground plane (the base's yaw).
    """

    mx: Any
    d0: Any
    qpos0: Any
    heading: Any


def make_start(robot: Robot, device=None) -> Start:
    """The :class:`Start` of ``robot``'s rollouts, on ``device`` (default: this process's first
    local device; MJX's own default, ``jax.devices()[0]``, belongs to process 0 when several
    processes share a sweep and is not addressable here)."""
    mjx = _mjx()
    dev = jax.local_devices()[0] if device is None else device
    mx = mjx.put_model(robot.mj_model, device=dev)
    d0 = mjx.make_data(mx, device=dev)
    qpos0 = jnp.asarray(robot.stand_qpos(), dtype=d0.qpos.dtype)
    q = np.asarray(robot.stand_qpos())[3:7]
    yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
    heading = jnp.array([math.cos(yaw), math.sin(yaw)], dtype=d0.qpos.dtype)
    return Start(mx, d0, qpos0, heading)


def apply_model_params(robot: Robot, mx, params):
    """``mx`` with the robot's model-field overrides (``robot.model_params``) set from the nested
    parameters ``params``, as a rollout steps it (pure, jittable)."""
    for mp in robot.model_params:
        mx = mp.apply(mx, params[mp.spec.component][mp.spec.leaf])
    return mx


def rollout(robot: Robot, gait: Gait, params, key, *, n_steps: int, n_settle: int,
            record: bool = False, extras: bool = False, start: Start | None = None):
    """One rollout of ``robot`` driven by ``gait``: the single scanned control tick of gaitjax.

    Pure and jittable; vmap it over ``params`` and ``key`` for a batch.

    Args:
      robot, gait: static; a :class:`~gaitjax.robots.base.Robot` and a gait built for it.
      params: nested parameter pytree ``{component: {leaf: scalar}}`` holding every parameter
        of :func:`param_set` (traced).
      key: PRNG key (2,) uint32: the initial base velocity and the gait's own randomness.
      n_steps, n_settle: static; control ticks in all, and ticks before the metrics window.
      record: static; also return the trajectory, one frame per tick.
      extras: static; also return the robot's per-rollout extras (force histograms, ...).
      start: the robot's :class:`Start` (built by :func:`make_start` when omitted, which
        needs a concrete call: pass it when jitting).

    Returns ``metrics`` (a dict of scalars, :func:`metric_specs` names), then ``extras`` (a
    dict) when asked, then the trajectory when ``record``: frames ``qpos``, ``qvel``,
    ``torque`` (the motors'), ``ctrl`` (what the actuators got: the torques, or a robot's
    :meth:`~gaitjax.robots.base.Robot.motor_forces` of them), ``q_des``, ``feet`` (foot sites), ``gait_state`` (the gait's state pytree) and
    what the robot's :meth:`~gaitjax.robots.base.Robot.frame` adds, each (n_steps, ...).
    """
    mjx = _mjx()
    st = make_start(robot) if start is None else start
    mx = st.mx
    mx = apply_model_params(robot, mx, params)  # this rollout's model-field overrides
    mass = jnp.sum(mx.body_mass)
    dtype = st.d0.qpos.dtype
    k_init, k_gait = jax.random.split(key)
    qvel = jnp.zeros_like(st.d0.qvel).at[:6].set(INIT_NOISE * jax.random.normal(k_init, (6,), dtype))
    gstate = gait.init(params[gait.name], k_gait)
    d = robot.start(mx, st.d0.replace(qpos=st.qpos0, qvel=qvel), params, gait, gstate)
    pstate = robot.physics_init(mx, d, params)
    sstate = servo_init(robot.nu, dtype)
    lines = (params["trial"]["distance"], params["trial"]["start"]) if "trial" in params else (0.0, 0.0)
    acc = M.acc_init(d.qpos[:3], dtype, heading=st.heading, trial=lines)  # the [trial], gaitjax.metrics.trial
    foot_pairs = M._trial.foot_pair_geoms(robot)  # static: the declared foot-floor pairs (aerial phase)
    pyramidal = int(robot.mj_model.opt.cone) == 0
    macc = robot.metrics_init(mx, d, params, extras)
    feet = jnp.asarray(robot.foot_site_ids)
    dt = float(robot.mj_model.opt.timestep)
    motor = robot.motor
    cos_tilt = math.cos(robot.fall_tilt)
    p_th = params["cost"]["p_threshold"] if "cost" in params else jnp.inf

    def tick(carry, i):
        d, gstate, sstate, acc, pstate, macc = carry
        t = i.astype(dtype) * dt
        q, qd = robot.motor_state(d)
        sensors = robot.sense(mx, d, params, pstate)
        obs = Obs(t, q, qd, d.qpos[:3], d.qpos[3:7], d.qvel[:3], d.qvel[3:6], sensors)
        gstate, tgt = gait.step(params[gait.name], gstate, obs, dt)
        sstate, torque = servo_step(params["servo"], sstate, tgt.q, tgt.qd, q, qd, dt, motor.torque_limit)
        bounds = motor.torque_bounds(qd)
        if bounds is not None:  # static: the motor's torque-speed line
            torque = jnp.clip(torque, bounds[0], bounds[1])
        d = d.replace(ctrl=robot.motor_forces(d, torque).astype(dtype))
        mxt, d, pstate = robot.act(mx, d, params, pstate, sensors, tgt)
        d = mjx.step(mxt, d)
        in_win = i >= n_settle
        acc = M.acc_update(acc, t=t + dt, in_window=in_win, before_window=i < n_settle,
                           qpos=d.qpos, qvel=d.qvel, torque=torque, qd=qd, motor=motor, dt=dt,
                           fall_height=robot.fall_height, fall_tilt_cos=cos_tilt, p_threshold=p_th,
                           airborne=M._trial.airborne(d, foot_pairs, pyramidal))
        tk = Tick(i, t, dt, in_win, d, mxt, torque, tgt, gstate, sensors, pstate)
        macc, acc = robot.metrics_update(params, macc, acc, tk, extras)
        carry = (d, gstate, sstate, acc, pstate, macc)
        if not record:
            return carry, None
        frame = {"qpos": d.qpos, "qvel": d.qvel, "torque": torque, "ctrl": d.ctrl, "q_des": tgt.q,
                 "feet": d.site_xpos[feet],
                 "gait_state": gstate, **robot.frame(tk)}
        return carry, frame

    carry = (d, gstate, sstate, acc, pstate, macc)
    (d, gstate, sstate, acc, pstate, macc), traj = jax.lax.scan(tick, carry, jnp.arange(n_steps))
    n_win = n_steps - n_settle
    invalid = jnp.array(False) if gait.valid is None else ~gait.valid(gstate)
    out = M.finalize(acc, heading=st.heading, window_time=n_win * dt, n_window=n_win,
                     duration=n_steps * dt, mass=mass, p_electronics=float(robot.p_electronics),
                     uphill=robot.path_direction(mx, st.heading), invalid=invalid)
    if foot_pairs is None:  # static: no foot pairs, no aerial phase (metric_specs leaves it out)
        out.pop("aerial")
    own, ext = robot.metrics_finalize(params, macc, acc, gstate, extras)
    out.update(own)
    res = (out,) + ((ext,) if extras else ()) + ((traj,) if record else ())
    return res[0] if len(res) == 1 else res


#: Test hook: with this environment variable set, building an :class:`Evaluator` (the way to
#: every compile) raises, so a test can prove that a command refused its input before
#: compiling anything (tests/test_bad_inputs.py).
TEST_NO_COMPILE_ENV = "GAITJAX_TEST_NO_COMPILE"


class Evaluator:
    """Batched rollouts of one robot with one gait over a fixed horizon: :func:`rollout`,
    jitted and vmapped.

    Args:
      robot, gait: the robot description and a gait built for it.
      duration: simulated time per rollout (s).
      settle: start of the steady-state metrics window (s).

    ``evaluate(params, keys)`` takes flat parameter arrays ``{dotted name: (B,)}`` (missing
    names take their defaults) and ``keys`` (B, 2) uint32, and returns numpy metrics (B,).
    """

    def __init__(self, robot: Robot, gait: Gait, duration: float, settle: float):
        if os.environ.get(TEST_NO_COMPILE_ENV):
            raise RuntimeError(f"{TEST_NO_COMPILE_ENV} is set: an evaluator was requested, so a "
                               "compile would follow (a check that should have come first)")
        self.robot, self.gait = robot, gait
        self.duration, self.settle = float(duration), float(settle)
        self.dt = float(robot.mj_model.opt.timestep)
        self.n_steps = max(1, int(round(duration / self.dt)))
        self.n_settle = min(int(round(settle / self.dt)), self.n_steps - 1)
        self.param_set = param_set(robot, gait)
        self.metrics = metric_specs(robot)
        self.start = make_start(robot)
        self.mx, self.d0, self.qpos0 = self.start.mx, self.start.d0, self.start.qpos0
        self.dtype = self.d0.qpos.dtype
        run = functools.partial(self.run, record=False)
        #: jit(vmap(run)): nested parameter pytree of (B,) arrays and keys (B, 2) -> metrics (B,)
        self.batched = jax.jit(jax.vmap(run))
        #: as :attr:`batched`, returning ``(metrics, extras)``
        self.batched_extras = jax.jit(jax.vmap(functools.partial(self.run, extras=True)))
        self._record = jax.jit(jax.vmap(functools.partial(self.run, record=True)))

    def run(self, params, key, record: bool = False, extras: bool = False):
        """:func:`rollout` of this evaluator's robot, gait and horizon (pure, one rollout)."""
        return rollout(self.robot, self.gait, params, key, n_steps=self.n_steps, n_settle=self.n_settle,
                       record=record, extras=extras, start=self.start)

    # ---- host-side API ----------------------------------------------------------------
    def row_params(self, rows: list[Mapping[str, float]]) -> dict[str, np.ndarray]:
        """Flat parameters (n,) in ``self.dtype`` of every name any of the ``rows`` (dicts of
        parameter values) sets: each row's value or, where it sets none, the default
        (:meth:`ParamSet.fill <gaitjax.params.ParamSet.fill>`)."""
        names = sorted({k for r in rows for k in r})
        defaults = self.param_set.fill({}, self.dtype)
        return {n: np.array([r.get(n, defaults[n]) for r in rows], self.dtype) for n in names}

    def full_params(self, flat: Mapping[str, object], batch: int) -> dict:
        """Nested parameter pytree of (batch,) arrays, defaults filled by
        :meth:`ParamSet.fill <gaitjax.params.ParamSet.fill>`; unknown names raise KeyError."""
        filled = self.param_set.fill(flat, self.dtype)
        return nest({k: jnp.broadcast_to(jnp.asarray(v), (batch,)) for k, v in filled.items()})

    def evaluate(self, flat: Mapping[str, object], keys) -> dict[str, np.ndarray]:
        """Metrics (B,) of a batch of rollouts, as numpy arrays (blocks until done)."""
        keys = jnp.asarray(keys)
        return _to_host(self.batched(self.full_params(flat, keys.shape[0]), keys))

    def evaluate_async(self, flat, keys):
        """As :meth:`evaluate`, returning device arrays without waiting."""
        keys = jnp.asarray(keys)
        return self.batched(self.full_params(flat, keys.shape[0]), keys)

    def evaluate_extras(self, flat: Mapping[str, object], keys):
        """Metrics (B,) and the robot's per-rollout extras (B, ...) of a batch, as numpy arrays."""
        keys = jnp.asarray(keys)
        out, ext = self.batched_extras(self.full_params(flat, keys.shape[0]), keys)
        return _to_host(out), _to_host(ext)

    def record(self, flat: Mapping[str, object], keys):
        """Metrics and full trajectories (B, n_steps, ...): the frames of :func:`rollout`
        (``gait_state`` a pytree of the gait's state fields)."""
        keys = jnp.asarray(keys)
        out, traj = self._record(self.full_params(flat, keys.shape[0]), keys)
        return _to_host(out), _to_host(traj)

    @property
    def time(self) -> np.ndarray:
        """Times (s) of the recorded frames: the end of each control tick."""
        return (np.arange(self.n_steps) + 1) * self.dt


def _to_host(tree):
    return jax.tree.map(np.asarray, tree)


def rollout_keys(seed: int, indices) -> jax.Array:
    """Per-rollout PRNG keys from the sweep seed and each rollout's flat grid index.

    A rollout's key never depends on how the grid was chunked or ordered.
    """
    base = jax.random.PRNGKey(int(seed))
    idx = jnp.asarray(np.asarray(indices, dtype=np.uint32))
    return jax.vmap(lambda i: jax.random.fold_in(base, i))(idx)


def replicate_keys(seed: int, cells, replicates) -> jax.Array:
    """Keys of replicate ``r`` of grid cell ``c``: replicate 0 has the cell's single-draw key
    ``rollout_keys(seed, c)``; replicate ``r > 0`` folds ``r`` into it. Never depends on the
    chunking."""
    cell_keys = rollout_keys(seed, cells)
    r = jnp.asarray(np.asarray(replicates, dtype=np.uint32))
    folded = jax.vmap(jax.random.fold_in)(cell_keys, r)
    return jnp.where((r == 0)[:, None], cell_keys, folded)


class _RolloutModule(types.ModuleType):
    """``gaitjax.rollout`` is this module and, called, the function :func:`rollout` itself:
    ``gaitjax.rollout(robot, gait, params, key, n_steps=..., n_settle=...)``."""

    def __call__(self, *args, **kwargs):
        return rollout(*args, **kwargs)


sys.modules[__name__].__class__ = _RolloutModule
