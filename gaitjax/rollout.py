"""The batched MJX rollout: ``jit(vmap(lax.scan))`` over control ticks, the gait in the loop.

One rollout, for a parameter pytree ``{component: {leaf: scalar}}`` and a PRNG key:

1. apply the model-field overrides (``ground.friction``, ``terrain.kind``, ...) to a copy of
   the mjx.Model;
2. start from the robot's standing pose, with a small random base velocity drawn from the key;
3. scan ``n_steps`` control ticks; each tick reads an :class:`~gaitjax.gaits.base.Obs`, runs
   ``gait.step`` (joint targets), the servo (torques, clipped to the motor's torque-speed
   bounds where it has a supply voltage), one ``mjx.step``, and folds the tick into the metric
   accumulator; a robot with a ``ground`` (:class:`gaitjax.terrain.Ground`) first raises the
   floor under each foot to this rollout's bumps;
4. return the metrics of :mod:`gaitjax.metrics`, with the mass summed from the (overridden)
   model, so that a payload counts.

A gait whose state has a boolean field ``valid`` (the clock gait: its PLH is not tangled) has
its rollout flagged ``invalid`` (and so ``failed``, every cost inf) where it is false.

No trajectory is kept unless :meth:`Evaluator.record` asks for one. The step body has no
Python branching on traced values and no host synchronisation. A :class:`Evaluator` compiles
once per batch size; changing any parameter value reuses the compiled function.
"""

from __future__ import annotations

import functools
import math
from typing import Mapping

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax import metrics as M
from gaitjax.gaits import get_gait
from gaitjax.gaits.base import Gait, Obs
from gaitjax.params import ParamSet, nest
from gaitjax.robots import Robot, get_robot
from gaitjax.robots.rhex import torque_bounds_or_none
from gaitjax.servo import servo_init, servo_params, servo_step

#: standard deviation of the random initial base velocity (m/s and rad/s)
INIT_NOISE = 0.01


def _mjx():
    from mujoco import mjx  # noqa: WPS433 (imported lazily: it prints a warning about warp)

    return mjx


def param_set(robot: Robot, gait: Gait) -> ParamSet:
    """Every parameter a rollout of ``robot`` with ``gait`` accepts: gait, servo, model fields."""
    return ParamSet(tuple(gait.params) + servo_params(robot.servo_defaults)
                    + tuple(mp.spec for mp in robot.model_params) + M.metric_params(robot))


class Evaluator:
    """Batched rollouts of one robot with one gait over a fixed horizon.

    Args:
      robot, gait: the robot description and a gait built for it.
      duration: simulated time per rollout (s).
      settle: start of the steady-state metrics window (s).

    ``evaluate(params, keys)`` takes flat parameter arrays ``{dotted name: (B,)}`` (missing
    names take their defaults) and ``keys`` (B, 2) uint32, and returns numpy metrics (B,).
    """

    def __init__(self, robot: Robot, gait: Gait, duration: float, settle: float):
        mjx = _mjx()
        self.robot, self.gait = robot, gait
        self.duration, self.settle = float(duration), float(settle)
        m = robot.mj_model
        self.dt = float(m.opt.timestep)
        self.n_steps = max(1, int(round(duration / self.dt)))
        self.n_settle = min(int(round(settle / self.dt)), self.n_steps - 1)
        self.param_set = param_set(robot, gait)
        self.metrics = M.METRICS
        # on this process's first device: MJX's default, jax.devices()[0], belongs to process 0
        # when several processes share a sweep (jax.distributed), and is not addressable here
        dev = jax.local_devices()[0]
        self.mx = mjx.put_model(m, device=dev)
        self.d0 = mjx.make_data(self.mx, device=dev)
        self.qpos0 = jnp.asarray(robot.stand_qpos(), dtype=self.d0.qpos.dtype)
        q = self.qpos0[3:7]
        yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        self._heading = jnp.array([math.cos(yaw), math.sin(yaw)], dtype=self.d0.qpos.dtype)
        self.dtype = self.d0.qpos.dtype
        #: jit(vmap(run)): nested parameter pytree of (B,) arrays and keys (B, 2) -> metrics (B,)
        self.batched = jax.jit(jax.vmap(functools.partial(self.run, record=False)))
        self._record = jax.jit(jax.vmap(functools.partial(self.run, record=True)))

    # ---- the pure rollout -------------------------------------------------------------
    def _start(self, params, key):
        """What every rollout starts from: the model with this rollout's field overrides, its
        total mass, the initial joint velocities (a small random base velocity drawn from
        ``key``) and the key left for the gait."""
        mx = self.mx
        for mp in self.robot.model_params:
            mx = mp.apply(mx, params[mp.spec.component][mp.spec.leaf])
        dtype = self.d0.qpos.dtype
        k_init, k_gait = jax.random.split(key)
        qvel = jnp.zeros_like(self.d0.qvel).at[:6].set(
            INIT_NOISE * jax.random.normal(k_init, (6,), dtype))
        return mx, jnp.sum(mx.body_mass), qvel, k_gait

    def run(self, params, key, record: bool = False):
        robot, gait = self.robot, self.gait
        mx, mass, qvel, k_gait = self._start(params, key)
        dtype = self.d0.qpos.dtype
        d = self.d0.replace(qpos=self.qpos0, qvel=qvel)
        gstate = gait.init(params[gait.name], k_gait)
        sstate = servo_init(robot.nu, dtype)
        acc = M.acc_init(self.qpos0[:3], dtype)
        aq, av = jnp.asarray(robot.act_qpos), jnp.asarray(robot.act_qvel)
        dt, n_settle = self.dt, self.n_settle
        motor = robot.motor
        bounds = torque_bounds_or_none(motor)
        cos_tilt = math.cos(robot.fall_tilt)
        ground = getattr(robot, "ground", None) if "terrain" in params else None
        waves = ground.init(params["terrain"]["patch"], dtype) if ground is not None else None
        p_th = params["cost"]["p_threshold"] if "cost" in params else jnp.inf

        def tick(carry, i):
            d, gstate, sstate, acc = carry
            t = i.astype(dtype) * dt
            q, qd = d.qpos[aq], d.qvel[av]
            obs = Obs(t, q, qd, d.qpos[:3], d.qpos[3:7], d.qvel[:3], d.qvel[3:6])
            gstate, tgt = gait.step(params[gait.name], gstate, obs, dt)
            sstate, torque = servo_step(params["servo"], sstate, tgt.q, tgt.qd, q, qd, dt,
                                        motor.torque_limit)
            if bounds is not None:  # static: the motor's torque-speed line (R1)
                lo, hi = bounds(qd)
                torque = jnp.clip(torque, lo, hi)
            d = d.replace(ctrl=torque.astype(dtype))
            mxt = mx if ground is None else ground.update(mx, d, waves, params["terrain"]["kind"])
            d = _mjx().step(mxt, d)
            acc = M.acc_update(acc, t=t + dt, in_window=i >= n_settle, before_window=i < n_settle,
                               qpos=d.qpos, qvel=d.qvel, torque=torque, qd=qd, motor=motor, dt=dt,
                               fall_height=robot.fall_height, fall_tilt_cos=cos_tilt,
                               p_threshold=p_th)
            if not record:
                return (d, gstate, sstate, acc), None
            frame = {"qpos": d.qpos, "qvel": d.qvel, "torque": torque, "q_des": tgt.q}
            if len(robot.foot_sites):
                frame["feet"] = d.site_xpos[jnp.asarray(robot.foot_site_ids)]
            return (d, gstate, sstate, acc), frame

        carry = (d, gstate, sstate, acc)
        (d, gstate, sstate, acc), traj = jax.lax.scan(tick, carry, jnp.arange(self.n_steps))
        n_win = self.n_steps - n_settle
        valid = getattr(gstate, "valid", None)
        invalid = jnp.array(False) if valid is None else ~valid
        gxy = mx.opt.gravity[:2]
        slope = jnp.sqrt(jnp.sum(gxy**2))
        lateral_dir = jnp.array([-self._heading[1], self._heading[0]])
        uphill = jnp.where(slope > 1e-6, -gxy / jnp.maximum(slope, 1e-12), lateral_dir)
        out = M.finalize(acc, heading=self._heading, window_time=n_win * dt, n_window=n_win,
                         duration=self.n_steps * dt, mass=mass,
                         p_electronics=float(getattr(robot, "p_electronics", 0.0)),
                         uphill=uphill, invalid=invalid)
        return (out, traj) if record else out

    # ---- host-side API ----------------------------------------------------------------
    def full_params(self, flat: Mapping[str, object], batch: int) -> dict:
        """Nested parameter pytree of (batch,) arrays; unknown names raise KeyError."""
        unknown = set(flat) - set(self.param_set.names)
        if unknown:
            raise KeyError(f"unknown parameters {sorted(unknown)}")
        dtype = self.d0.qpos.dtype
        full = {}
        for spec in self.param_set.specs:
            v = flat.get(spec.name, spec.default_number)
            full[spec.name] = jnp.broadcast_to(jnp.asarray(v, dtype), (batch,))
        return nest(full)

    def evaluate(self, flat: Mapping[str, object], keys) -> dict[str, np.ndarray]:
        """Metrics (B,) of a batch of rollouts, as numpy arrays (blocks until done)."""
        keys = jnp.asarray(keys)
        out = self.batched(self.full_params(flat, keys.shape[0]), keys)
        return {k: np.asarray(v) for k, v in out.items()}

    def evaluate_async(self, flat, keys):
        """As :meth:`evaluate`, returning device arrays without waiting."""
        keys = jnp.asarray(keys)
        return self.batched(self.full_params(flat, keys.shape[0]), keys)

    def record(self, flat: Mapping[str, object], keys):
        """Metrics and full trajectories ``{qpos, qvel, torque, q_des, feet}`` (B, n_steps, ...)."""
        keys = jnp.asarray(keys)
        out, traj = self._record(self.full_params(flat, keys.shape[0]), keys)
        return ({k: np.asarray(v) for k, v in out.items()},
                {k: np.asarray(v) for k, v in traj.items()})

    @property
    def time(self) -> np.ndarray:
        """Times (s) of the recorded frames: the end of each control tick."""
        return (np.arange(self.n_steps) + 1) * self.dt


def rollout_keys(seed: int, indices) -> jax.Array:
    """Per-rollout PRNG keys from the sweep seed and each rollout's flat grid index.

    A rollout's key never depends on how the grid was chunked or ordered.
    """
    base = jax.random.PRNGKey(int(seed))
    idx = jnp.asarray(np.asarray(indices, dtype=np.uint32))
    return jax.vmap(lambda i: jax.random.fold_in(base, i))(idx)


def metrics_for(robot: str) -> tuple:
    """The metrics (``MetricSpec``) the rollout of ``robot`` returns: :data:`gaitjax.metrics.METRICS`,
    plus those a robot's own evaluator class adds (its ``METRICS`` attribute)."""
    r = get_robot(robot)
    cls = r.evaluator_class() if hasattr(r, "evaluator_class") else Evaluator
    return tuple(getattr(cls, "METRICS", M.METRICS))


@functools.lru_cache(maxsize=16)
def get_evaluator(robot: str, gait: str, duration: float, settle: float) -> Evaluator:
    """A shared :class:`Evaluator`, so that one process compiles each configuration once."""
    r = get_robot(robot)
    cls = r.evaluator_class() if hasattr(r, "evaluator_class") else Evaluator  # a robot's own rollout
    return cls(r, get_gait(gait, r), duration, settle)
