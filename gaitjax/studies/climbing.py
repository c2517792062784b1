"""The climbing rollout: grip, traction sensing, climbing falls and force profiles by leg phase.

:class:`ClimbingEvaluator` is the :class:`gaitjax.rollout.Evaluator` of a
:class:`gaitjax.robots.rise.Climber` (``get_evaluator("rise", "offsets", ...)`` returns one, so
``gaitjax sweep`` runs it). Each control tick, in addition to the plain rollout:

1. the traction of each foot is read from its force sensor (rotated into the world, projected
   on the body's axis in the wall plane) and handed to the gait in a
   :class:`~gaitjax.robots.rise.ForceObs`;
2. the grip of :mod:`gaitjax.robots.rise` is applied: a foot commanded onto the wall that
   touches it and has not torn out is pulled onto it with ``rise.grip`` newtons
   (``d.xfrc_applied``); a foot whose traction exceeds ``rise.load_limit`` tears out and stays
   released until its wing lifts it;
3. a body that slid ``FALL_SLIDE`` below its start or came ``FALL_OFF`` off the wall has
   fallen (into the usual ``fell`` flag, so a fall fails the rollout and costs inf).

The climb progress is the usual ``distance`` metric: the heading is +x, up the wall.

Force profiles (Figs. 8-9) need quartiles, which running sums cannot give. Recording every
rollout's forces (B x steps x 6) would break the on-line design for sweeps of thousands of
rollouts, so the profile variant (:meth:`ClimbingEvaluator.profile`) folds each tick into a
fixed-size per-rollout histogram instead: for each leg, each 0.1 of leg phase psi_i = phi - rho_i
and each force bin of ``FORCE_BIN`` N over ``FORCE_RANGE``, a count, plus exact per (leg, phase
bin) sums, sums of squares, minimum and maximum. Histograms of many rollouts add, so pooled
statistics over any set of trials come out of :func:`profile_stats`: exact means, quartiles to
within one force bin (interpolated in the bin), and Tukey's bounds (the most extreme values
within 1.5 IQR of the quartiles, the seed's "bounds excluding outliers"). The sweep path
(``evaluate``) compiles without the histograms, so a sweep carries only its metrics.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax import metrics as M
from gaitjax import phase
from gaitjax.robots.rise import FALL_OFF, FALL_SLIDE, GRIP_GAP, ForceObs
from gaitjax.rollout import Evaluator, _mjx
from gaitjax.servo import servo_init, servo_step

#: phase bins per cycle of leg phase (the seed marks bounds every 0.1 of phase)
N_PHASE = 10
#: force histogram range (N) and bin width; values outside land in the end bins (min/max exact)
FORCE_RANGE = (-15.0, 35.0)
FORCE_BIN = 0.25
N_FORCE = int(round((FORCE_RANGE[1] - FORCE_RANGE[0]) / FORCE_BIN))


class Grip(NamedTuple):
    torn: jax.Array  #: (6,) bool: spines torn out, until the foot is lifted
    traction: jax.Array  #: (6,) last measured traction (N)
    n_tears: jax.Array  #: tear-outs over the rollout, until a fall
    grip_time: jax.Array  #: (6,) time each foot gripped in the window (s)


class Profile(NamedTuple):
    """Per-rollout force-profile accumulators, (6 legs, N_PHASE) unless noted."""

    hist: jax.Array  #: (6, N_PHASE, N_FORCE) tick counts
    n: jax.Array
    sum: jax.Array
    sumsq: jax.Array
    lo: jax.Array
    hi: jax.Array


def profile_init(n_legs, dtype) -> Profile:
    z = jnp.zeros((n_legs, N_PHASE), dtype)
    return Profile(jnp.zeros((n_legs, N_PHASE, N_FORCE), dtype), z, z, z,
                   jnp.full((n_legs, N_PHASE), jnp.inf, dtype), jnp.full((n_legs, N_PHASE), -jnp.inf, dtype))


def profile_update(pr: Profile, psi, f, w) -> Profile:
    """Fold one tick (leg phases ``psi`` (6,) turns, traction ``f`` (6,) N, weight ``w`` 0/1)."""
    legs = jnp.arange(psi.shape[0])
    pb = jnp.clip(jnp.floor(phase.wrap(psi) * N_PHASE).astype(jnp.int32), 0, N_PHASE - 1)
    fb = jnp.clip(jnp.floor((f - FORCE_RANGE[0]) / FORCE_BIN).astype(jnp.int32), 0, N_FORCE - 1)
    on = (w > 0) & jnp.isfinite(f)
    w = jnp.where(on, w, 0.0)
    f = jnp.where(on, f, 0.0)  # 0 * NaN is NaN: a diverged rollout's forces must not reach the sums
    return Profile(
        hist=pr.hist.at[legs, pb, fb].add(w),
        n=pr.n.at[legs, pb].add(w),
        sum=pr.sum.at[legs, pb].add(w * f),
        sumsq=pr.sumsq.at[legs, pb].add(w * f * f),
        lo=pr.lo.at[legs, pb].min(jnp.where(on, f, jnp.inf)),
        hi=pr.hi.at[legs, pb].max(jnp.where(on, f, -jnp.inf)),
    )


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


class ClimbingEvaluator(Evaluator):
    """Batched rollouts of a climber; :meth:`evaluate` gives the usual metrics, :meth:`profile`
    adds the force-profile histograms and grip counts."""

    def __init__(self, robot, gait, duration, settle):
        super().__init__(robot, gait, duration, settle)
        self.batched_extras = jax.jit(jax.vmap(functools.partial(self.run, record=False, profile=True)))

    def run(self, params, key, record: bool = False, profile: bool = False):
        robot, gait = self.robot, self.gait
        mx, mass, qvel, k_gait = self._start(params, key)
        dtype = self.d0.qpos.dtype
        gstate = gait.init(params[gait.name], k_gait)
        qpos0 = self.start_pose(mx, params, gstate)
        d = self.d0.replace(qpos=qpos0, qvel=qvel)
        d = _mjx().forward(mx, d)  # sensors and site frames of the initial state
        sstate = servo_init(robot.nu, dtype)
        acc = M.acc_init(qpos0[:3], dtype)
        n_legs = len(robot.legs)
        grip0 = Grip(jnp.zeros(n_legs, bool), jnp.zeros(n_legs, dtype), jnp.zeros((), dtype),
                     jnp.zeros(n_legs, dtype))
        prof = profile_init(n_legs, dtype) if profile else None
        aq, av = jnp.asarray(robot.act_qpos), jnp.asarray(robot.act_qvel)
        wing = jnp.asarray(robot.wing_act)
        feet_b, feet_s = jnp.asarray(robot.foot_body_ids), jnp.asarray(robot.foot_site_ids)
        dt, n_settle = self.dt, self.n_settle
        motor = robot.motor
        cos_tilt = math.cos(robot.fall_tilt)
        rp = params["rise"]
        x0 = qpos0[0]

        def tick(carry, i):
            d, gstate, sstate, acc, grip, prof = carry
            t = i.astype(dtype) * dt
            q, qd = d.qpos[aq], d.qvel[av]
            f_m = traction_of(robot, d)
            touching = d.site_xpos[feet_s, 2] - robot.foot_radius < GRIP_GAP
            gripping = touching & ~grip.torn
            obs = ForceObs(t, q, qd, d.qpos[:3], d.qpos[3:7], d.qvel[:3], d.qvel[3:6], f_m,
                           gripping.astype(dtype))
            gstate, tgt = gait.step(params[gait.name], gstate, obs, dt)
            sstate, torque = servo_step(params["servo"], sstate, tgt.q, tgt.qd, q, qd, dt, motor.torque_limit)
            # the grip: pressed feet that touch the wall hold on until overloaded
            pressed = tgt.q[wing] <= 0.0
            over = f_m > rp["load_limit"]
            new_tear = pressed & ~grip.torn & over & touching
            torn = (grip.torn | new_tear) & pressed  # lifting the foot resets the spines
            holds = pressed & touching & ~torn
            xfrc = jnp.zeros_like(d.xfrc_applied).at[feet_b, 2].set(-rp["grip"] * holds.astype(dtype))
            d = d.replace(ctrl=torque.astype(dtype), xfrc_applied=xfrc)
            d = _mjx().step(mx, d)
            in_win = i >= n_settle
            acc = M.acc_update(acc, t=t + dt, in_window=in_win, before_window=i < n_settle,
                               qpos=d.qpos, qvel=d.qvel, torque=torque, qd=qd, motor=motor, dt=dt,
                               fall_height=robot.fall_height, fall_tilt_cos=cos_tilt)
            pos = d.qpos[:3]
            ok = ~acc.diverged
            slid = ok & ((pos[0] < x0 - FALL_SLIDE) | (pos[2] > FALL_OFF))
            acc = acc._replace(fell=acc.fell | slid, t_fall=jnp.where(slid & ~acc.fell, t + dt, acc.t_fall))
            up = (ok & ~acc.fell).astype(dtype)
            w = in_win.astype(dtype) * up
            grip = Grip(torn, f_m, grip.n_tears + up * jnp.sum(new_tear.astype(dtype)),
                        grip.grip_time + w * holds.astype(dtype) * dt)
            if profile:  # static
                prof = profile_update(prof, gstate.phi - gstate.rho, f_m, w)
            carry = (d, gstate, sstate, acc, grip, prof)
            if not record:
                return carry, None
            frame = {"qpos": d.qpos, "qvel": d.qvel, "torque": torque, "q_des": tgt.q,
                     "feet": d.site_xpos[feet_s], "traction": f_m, "grip": holds,
                     "phi": gstate.phi, "rho": gstate.rho}
            return carry, frame

        carry = (d, gstate, sstate, acc, grip0, prof)
        (d, gstate, sstate, acc, grip, prof), traj = jax.lax.scan(tick, carry, jnp.arange(self.n_steps))
        n_win = self.n_steps - n_settle
        out = M.finalize(acc, heading=self._heading, window_time=n_win * dt, n_window=n_win,
                         duration=self.n_steps * dt, mass=mass, uphill=None, invalid=jnp.array(False))
        if profile:
            extra = dict(prof._asdict(), n_tears=grip.n_tears, grip_time=grip.grip_time,
                         rho=gstate.rho)
            return out, extra
        return (out, traj) if record else out

    def start_pose(self, mx, params, gstate):
        """qpos (nq,) to start from: the joints where the gait puts them at its start (its targets
        once any start-up ramp is over, the clock not advanced), the body lowered onto the wall
        until its lowest foot touches. Starting in the gait's pose, rather than blending into it
        while gripping, spares the feet the start-up transient."""
        robot = self.robot
        d = self.d0.replace(qpos=self.qpos0)
        nu = robot.nu
        z = jnp.zeros((nu,), self.qpos0.dtype)
        t_late = jnp.asarray(1e3, self.qpos0.dtype)
        obs = ForceObs(t_late, z, z, self.qpos0[:3], self.qpos0[3:7], jnp.zeros(3), jnp.zeros(3),
                       jnp.zeros(len(robot.legs)), jnp.ones(len(robot.legs)))
        _, tgt = self.gait.step(params[self.gait.name], gstate, obs, 0.0)
        qpos = self.qpos0.at[jnp.asarray(robot.act_qpos)].set(tgt.q.astype(self.qpos0.dtype))
        d = _mjx().kinematics(mx, d.replace(qpos=qpos))
        gap = jnp.min(d.site_xpos[jnp.asarray(robot.foot_site_ids), 2]) - robot.foot_radius
        return qpos.at[2].add(-gap)

    def evaluate_extras(self, flat, keys):
        """Metrics and force-profile accumulators of a batch: ``(metrics (B,), extras)`` with
        extras ``hist`` (B, 6, N_PHASE, N_FORCE), ``n``/``sum``/``sumsq``/``lo``/``hi``
        (B, 6, N_PHASE), ``n_tears`` (B,), ``grip_time`` (B, 6) s, final offsets ``rho`` (B, 6)."""
        keys = jnp.asarray(keys)
        out, extra = self.batched_extras(self.full_params(flat, keys.shape[0]), keys)
        return ({k: np.asarray(v) for k, v in out.items()}, {k: np.asarray(v) for k, v in extra.items()})


def force_edges() -> np.ndarray:
    """Edges (N_FORCE + 1,) of the force bins (N)."""
    return FORCE_RANGE[0] + FORCE_BIN * np.arange(N_FORCE + 1)


def _quantile(cdf_row, counts_row, total, q, edges):
    """Quantile q of one histogram from its cumulative counts, linear within the bin."""
    target = q * total
    k = int(np.searchsorted(cdf_row, target, side="left"))
    k = min(max(k, 0), len(counts_row) - 1)
    before = cdf_row[k] - counts_row[k]
    frac = 0.0 if counts_row[k] <= 0 else (target - before) / counts_row[k]
    return edges[k] + np.clip(frac, 0.0, 1.0) * (edges[k + 1] - edges[k])


def profile_stats(extra, select=None) -> dict[str, np.ndarray]:
    """Pooled force-profile statistics (6, N_PHASE) over the rollouts ``select`` (bool (B,) or
    indices; default all) of :meth:`ClimbingEvaluator.profile`'s extras.

    Returns ``mean``, ``std``, ``q1``, ``median``, ``q3``, ``lower``, ``upper`` (Tukey bounds: the
    most extreme data within 1.5 IQR of the quartiles, to within one force bin), ``min``,
    ``max`` (N) and ``count`` (ticks). Bins without data are NaN."""
    sel = slice(None) if select is None else select
    hist = np.asarray(extra["hist"])[sel].sum(axis=0).astype(np.float64)
    n = np.asarray(extra["n"])[sel].sum(axis=0).astype(np.float64)
    s = np.asarray(extra["sum"])[sel].sum(axis=0).astype(np.float64)
    ss = np.asarray(extra["sumsq"])[sel].sum(axis=0).astype(np.float64)
    lo = np.asarray(extra["lo"])[sel].min(axis=0)
    hi = np.asarray(extra["hi"])[sel].max(axis=0)
    edges = force_edges()
    centres = 0.5 * (edges[:-1] + edges[1:])
    shape = n.shape
    out = {k: np.full(shape, np.nan) for k in ("mean", "std", "q1", "median", "q3", "lower", "upper",
                                               "min", "max")}
    out["count"] = n
    for leg in range(shape[0]):
        for b in range(shape[1]):
            tot = n[leg, b]
            if tot <= 0:
                continue
            h = hist[leg, b]
            cdf = np.cumsum(h)
            mean = s[leg, b] / tot
            out["mean"][leg, b] = mean
            out["std"][leg, b] = math.sqrt(max(ss[leg, b] / tot - mean * mean, 0.0))
            q1, med, q3 = (_quantile(cdf, h, tot, q, edges) for q in (0.25, 0.5, 0.75))
            q1, med, q3 = (float(np.clip(v, lo[leg, b], hi[leg, b])) for v in (q1, med, q3))
            out["q1"][leg, b], out["median"][leg, b], out["q3"][leg, b] = q1, med, q3
            iqr = q3 - q1
            inside = (h > 0) & (centres >= q1 - 1.5 * iqr) & (centres <= q3 + 1.5 * iqr)
            idx = np.flatnonzero(inside)
            lower = centres[idx[0]] if idx.size else q1
            upper = centres[idx[-1]] if idx.size else q3
            out["lower"][leg, b] = max(min(lower, q1), lo[leg, b])
            out["upper"][leg, b] = min(max(upper, q3), hi[leg, b])
            out["min"][leg, b], out["max"][leg, b] = lo[leg, b], hi[leg, b]
    return out


__all__ = ["ClimbingEvaluator", "FORCE_BIN", "FORCE_RANGE", "N_FORCE", "N_PHASE", "Profile", "force_edges",
           "profile_stats", "traction_of"]
