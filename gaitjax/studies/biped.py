"""The biped seed's experiments in batch (sections 5.2 and 6): Table 1, the two courses with the
gait selector, Table 3 and traces like Figs. 7 and 8.

Every experiment is rows of one compiled :class:`~gaitjax.rollout.Evaluator` of the biped
(robot ``biped``, gait ``sbg``), evaluated in chunks of at most :data:`CHUNK` rollouts:

- **Table 1**: each module alone (``sbg.mode`` static / mpg / mlip) on even ground, a 5-degree
  upward slope and yielding ground, ``replicates`` randomised rollouts each: success over 10
  steps, walking speed, supplemented energy per step (sagittal and lateral);
- **courses** (section 6.1): I, a 5-degree upward slope then yielding ground; II, even ground
  then the 5-degree slope; the second surface begins after about five steps
  (:data:`X_SWITCH`). Each single module and the selector, ``replicates`` rollouts each: Table 3's
  success rate, traversal time, total supplemented energy, velocity and efficiency, and the
  evaluation index of section 2.5;
- **traces** (Figs. 7-8): one recorded selector walk of each course, the selected gait, the
  angular momentum and the ZMP over time, raw and averaged over 80 ms, with the thresholds;
- **energy**: the reference motions alone (no physics; the seed's Table 3 energies are "computed
  based on the reference trajectory"), their supplemented energy per steady step split into the
  CoM as a point mass and the links' motion about it (:func:`energy_split`), for the three
  modules and the pendulum gait's ablations.

A rollout's randomness: the initial base velocity (its key, replicate r of condition c has
``replicate_keys(seed, c, r)``), the torso mass (+-10 %) and the sole friction (0.7 to 1.0),
drawn from the seed for every rollout. Every table entry that is measured is printed and stored
as ``value [lo, hi]``, its 95 % interval over the condition's replicate rollouts
(:mod:`gaitjax.studies.intervals`): rates (success, falls, defensive falls) the exact
Clopper-Pearson interval of k in n; means over the successful rollouts (speed, time, energies,
efficiency, steps) the expanded percentile bootstrap of :func:`gaitjax.stats.reduce_replicates`;
the evaluation index (made of the rate and two means) the expanded percentile bootstrap of the
rollouts. Results go to one HDF5 file and PNG figures.
The file is netCDF-4 (HDF5 dimension scales), so each group opens with
``xr.open_dataset(path, group=NAME)``:

- ``table1``, ``courses``: a dataset per metric over ``row`` (one rollout each), with the
  coordinates ``label`` ("gait/terrain" or "course/mode"), ``gait`` and ``terrain`` or
  ``course`` and ``mode``, and ``trial`` (the replicate within its condition); the summary in
  attribute ``summary`` (JSON); ``<group>/params``: the rows' parameters over ``row``;
  ``<group>/intervals``: the table, each entry with ``_lo``, ``_hi`` and ``_n`` over
  ``condition`` (:func:`write_intervals`);
- ``traces``: the recorded walks over (``course``, ``time``, ...), the walks' metrics per course
  and the selector's thresholds in attributes (see :func:`write_traces`).

Run: ``gaitjax study biped -o biped.h5 --png biped`` (``--replicates``, default
:data:`REPLICATES`, sized for a CPU; the seed's tables are of 20 trials, ``--replicates 20``;
``--duration``, ``--only``); ``--only traces --duration 8`` records the two selector walks
alone, in a minute on a CPU.
"""

from __future__ import annotations

import json
import math
import os
import sys

import numpy as np

from gaitjax.errors import OneLineParser, UserError

CHUNK = 60  #: rollouts per batched evaluation (CPU MJX batches stay <= 64)
REPLICATES = 6  #: rollouts per condition by default: Table 1's 9 conditions and Table 3's 8 in one chunk each
DURATION = 22.0  #: s per rollout: 10 static steps (2 s each) after the start, and the stop
SETTLE = 0.5  #: s: start of the usual metrics' window
SLOPE = math.radians(5.0)
X_SWITCH = 0.22  #: m: the torso reaches it after about five steps of 0.05 m
GAITS = {"static": 0.0, "mpg": 1.0, "mlip": 2.0}
TERRAINS = {"even": dict(), "slope": {"course.slope1": SLOPE, "course.slope2": SLOPE},
            "yielding": {"course.soft1": 1.0, "course.soft2": 1.0}}
COURSES = {"I": {"course.slope1": SLOPE, "course.soft2": 1.0, "course.x_switch": X_SWITCH},
           "II": {"course.slope2": SLOPE, "course.x_switch": X_SWITCH}}
MODES = {"static": 0.0, "mpg": 1.0, "mlip": 2.0, "sbg": -1.0, "sbg-alg2": -1.0, "sbg-alg2+": -1.0}
#: each mode's transition (section 4): the single modules' one transition (from the static start
#: into the module) and the selector's "sbg" by algorithm 1; "sbg-alg2" by algorithm 2 whole (the
#: C2 spline and the Fig. 4 stabiliser over the transition); "sbg-alg2+" the same with the
#: stabiliser kept on through the rest of the transition's step (ours, ``sbg.stab_through``)
MODE_PARAMS = {"static": {"sbg.transition": 1.0}, "mpg": {"sbg.transition": 1.0}, "mlip": {"sbg.transition": 1.0},
               "sbg": {"sbg.transition": 1.0}, "sbg-alg2": {"sbg.transition": 2.0},
               "sbg-alg2+": {"sbg.transition": 2.0, "sbg.stab_through": 1.0}}
#: the seed's Table 1 (success of 20 trials) and Table 3, for the comparison printed beside ours
PAPER_TABLE1 = {"mlip": {"even": 18, "slope": 3, "yielding": 2, "speed": 0.062, "e_sag": 0.49},
                "mpg": {"even": 18, "slope": 16, "yielding": 7, "speed": 0.071, "e_lat": 0.70},
                "static": {"even": 18, "slope": 16, "yielding": 16, "speed": 0.025, "e_sag": 0.84}}
PAPER_TABLE3 = {"static": (16, 20.0, 19.4, 0.0250, 0.0258), "mpg": (7, 7.00, 19.0, 0.0714, 0.0263),
                "mlip": (3, 8.00, 9.10, 0.0625, 0.0549), "sbg-I": (10, 12.4, 19.0, 0.0403, 0.0263),
                "sbg-II": (10, 13.2, 15.3, 0.0379, 0.0327)}


def evaluator(duration: float = DURATION):
    from gaitjax.registry import get_evaluator

    return get_evaluator("biped", "sbg", float(duration), SETTLE)


def randomise(n: int, seed: int) -> dict[str, np.ndarray]:
    """Per-trial model randomness: torso mass +-10 %, sole friction 0.7 to 1.0."""
    rng = np.random.default_rng(seed)
    return {"biped.torso_mass": rng.uniform(0.9, 1.1, n), "biped.friction": rng.uniform(0.7, 1.0, n)}


def run_rows(ev, rows: list[dict], seed: int, chunk: int = CHUNK, cells=None, replicates=None
             ) -> dict[str, np.ndarray]:
    """Metrics (n,) of every row (a dict of parameter values), in padded chunks of ``chunk``
    rollouts (one compile); row i's rollout key is ``replicate_keys(seed, cells[i],
    replicates[i])`` (replicate r of condition c), or ``rollout_keys(seed, i)`` without them.
    Also returns ``"params"``: the rows' values of every name any row sets (defaults where a
    row has none)."""
    from gaitjax.batch import BatchEvaluator
    from gaitjax.rollout import replicate_keys, rollout_keys

    if chunk > 64:
        raise UserError(f"chunk {chunk} is over 64, the CPU batch limit")
    bev = BatchEvaluator(ev)
    flat = row_params(ev, rows)
    keys = (rollout_keys(seed, range(len(rows))) if cells is None
            else replicate_keys(seed, np.asarray(cells), np.asarray(replicates)))
    done = bev.evaluate(bev.rows(flat, keys),
                        max(1, chunk // bev.n_devices),
                        on_chunk=lambda c: print(f"  rows {c.idx[0]}-{c.idx[-1]}: {c.seconds:.1f} s",
                                                 flush=True))
    return done.metrics | {"params": flat}


def row_params(ev, rows: list[dict]) -> dict[str, np.ndarray]:
    """Flat parameters (n,) of ``rows`` for ``ev`` (:meth:`gaitjax.rollout.Evaluator.row_params`)."""
    return ev.row_params(rows)


def _condition_rows(conditions, trials: int, seed: int):
    """``trials`` rows per ``(label, fixed parameters)`` condition, in order, each with its own
    draw of the randomised parameters."""
    rnd = randomise(len(conditions) * trials, seed)
    rows, labels = [], []
    for label, fixed in conditions:
        for _ in range(trials):
            i = len(rows)
            rows.append({**fixed, **{k: float(v[i]) for k, v in rnd.items()}})
            labels.append(label)
    return rows, labels


def replicate_index(labels) -> tuple[np.ndarray, np.ndarray]:
    """(condition index, replicate index) of every row, conditions numbered in order of first
    appearance: the cell and replicate of its key (:func:`gaitjax.rollout.replicate_keys`)."""
    cond, rep, seen = [], [], {}
    for x in labels:
        c = seen.setdefault(x, [len(seen), 0])
        cond.append(c[0])
        rep.append(c[1])
        c[1] += 1
    return np.asarray(cond, np.int64), np.asarray(rep, np.int64)


def table1_rows(trials: int, seed: int):
    return _condition_rows([((g, t), {"sbg.mode": gv, **tp}) for g, gv in GAITS.items()
                            for t, tp in TERRAINS.items()], trials, seed)


def course_seed(seed: int) -> int:
    """The rollout-key seed of the courses' trials (Table 3) for a study seed: a stream apart from
    Table 1's (which runs on ``seed`` itself)."""
    return seed + 1000


def course_rows(trials: int, seed: int):
    return _condition_rows([((c, mname), {"sbg.mode": mv, **MODE_PARAMS[mname], **cp})
                            for c, cp in COURSES.items() for mname, mv in MODES.items()], trials, seed + 1)


#: the rates of a table, each a flag metric counted over a condition's rollouts: summary key,
#: metric, what
RATES = (("success", "success", "rollouts that walked the commanded steps"),
         ("fell", "fell", "rollouts that fell"),
         ("defensive", "defensive", "rollouts that chose the defensive fall"))


def _index_stat(success, speed, eff):
    """The evaluation index of section 2.5 of weighted rollouts (a function of weights (m, n)):
    success rate, mean speed and mean efficiency over the successful ones (0 where none)."""
    from gaitjax.metrics.biped import evaluation_index

    s = success.astype(np.float64)
    v = np.where(s > 0, speed, 0.0)
    e = np.where(s > 0, eff, 0.0)

    def stat(w):
        n_ok = w @ s
        rate = n_ok / w.sum(1)
        mv = np.where(n_ok > 0, (w @ (s * v)) / np.maximum(n_ok, 1e-300), 0.0)
        me = np.where(n_ok > 0, (w @ (s * e)) / np.maximum(n_ok, 1e-300), 0.0)
        return np.array([evaluation_index(r, a, b) for r, a, b in zip(rate, mv, me)])

    return stat


def summarise(res, labels, keys, *, resamples: int = 2000, seed: int = 0, level: float = 0.95):
    """Per label group: the success count, the rollouts, and the means over the successful ones,
    each measured entry with its interval over the group's rollouts (``<key>_lo``, ``<key>_hi``;
    ``<key>_n`` the rollouts a mean is over): rates by Clopper-Pearson, means by the expanded
    percentile bootstrap (:func:`gaitjax.stats.reduce_replicates`), the evaluation index by the
    expanded percentile bootstrap of the rollouts (see the module docstring)."""
    from gaitjax.metrics.biped import evaluation_index
    from gaitjax.studies import intervals as ci

    out = {}
    lab = np.array(["/".join(x) for x in labels])
    for gi, name in enumerate(dict.fromkeys(lab)):
        m = lab == name
        succ = np.asarray(res["success"])[m] > 0
        n_ok, n = int(succ.sum()), int(m.sum())
        row = {"success": n_ok, "trials": n}
        lo, hi = ci.binomial_interval(n_ok, n, level)
        row["success_rate"] = n_ok / n
        row["success_rate_lo"], row["success_rate_hi"] = float(lo), float(hi)
        if keys:
            vals = np.stack([np.asarray(res[k], np.float64)[m] for k in keys])
            red = ci.mean_interval(vals, np.broadcast_to(succ, vals.shape), resamples=resamples,
                                   seed=[seed, gi, 0], level=level)
            for j, k in enumerate(keys):
                row[k] = float(red["mean"][j])
                row[f"{k}_lo"], row[f"{k}_hi"] = float(red["mean_lo"][j]), float(red["mean_hi"][j])
                row[f"{k}_n"] = int(red["n_ok"][j])
        row["index"] = (evaluation_index(n_ok / n, row.get("walk_speed", 0.0) if n_ok else 0.0,
                                         row.get("efficiency", 0.0) if n_ok else 0.0) if n else float("nan"))
        if n and "walk_speed" in res and "efficiency" in res:
            g = ci.group_interval(_index_stat(succ, np.asarray(res["walk_speed"], np.float64)[m],
                                              np.asarray(res["efficiency"], np.float64)[m]), n,
                                  resamples=resamples, seed=[seed, gi, 1], level=level)
            row["index_lo"], row["index_hi"] = g["lo"], g["hi"]
        for key, metric, _doc in RATES[1:]:
            k = int((np.asarray(res[metric])[m] > 0).sum())
            lo, hi = ci.binomial_interval(k, n, level)
            row[key] = k
            row[f"{key}_rate"] = k / n
            row[f"{key}_rate_lo"], row[f"{key}_rate_hi"] = float(lo), float(hi)
        out[name] = row
    return out


_REFERENCE_SCANS: dict = {}


def reference_motion(values=None, duration: float = DURATION, dt: float = None):
    """The sensor-based gait generator's reference motion alone, no physics: the gait stepped
    tick by tick (``lax.scan``) with its sensors at rest (ZMP offset 0, angular momentum 0), so a
    fixed module walks its own plan. ``values``: ``sbg.*`` parameters by name (defaults
    elsewhere). Returns a dict of numpy arrays over the ticks: ``t`` (n,), ``q``, ``qd`` (n, 12)
    (joint targets, actuator order), ``waist``, ``wvel`` (n, 3), ``g``, ``k`` (n,) (module,
    steps), ``com`` (n, 3) (the planned CoM), and ``t_done`` (s, inf if the steps were not done)."""
    import jax
    import jax.numpy as jnp

    from gaitjax.gaits.selector import sbg
    from gaitjax.protocol import Obs
    from gaitjax.robots.biped import BIPED

    gait = sbg(BIPED)
    dt = float(BIPED.mj_model.opt.timestep) if dt is None else float(dt)
    vals = dict(values or {})
    p = {}
    for spec in gait.params:
        v = vals.pop(spec.name, spec.default)
        p[spec.leaf] = jnp.float32(spec.to_number(v))
    if vals:
        raise UserError(f"not parameters of the sensor-based gait: {', '.join(sorted(vals))}")
    n = int(round(duration / dt))
    z12 = jnp.zeros(12, jnp.float32)

    def tick(p, st, i):
        t = i.astype(jnp.float32) * dt  # the rollout's clock (gaitjax.rollout)
        obs = Obs(t, z12, z12, jnp.zeros(3), jnp.array([1.0, 0, 0, 0]), jnp.zeros(3), jnp.zeros(3),
                  {"zmp_dev": jnp.zeros(2, jnp.float32), "angmom": jnp.float32(0.0)})
        st, tg = gait.step(p, st, obs, dt)
        return st, (t + dt, tg.q, tg.qd, st.waist, st.wvel, st.g, st.k, st.com)

    st0 = gait.init(p, jax.random.PRNGKey(0))
    key = (n, dt)
    if key not in _REFERENCE_SCANS:  # one compile per walk length: the parameters are arguments
        _REFERENCE_SCANS[key] = jax.jit(lambda pp, s0: jax.lax.scan(lambda c, i: tick(pp, c, i), s0, jnp.arange(n)))
    st, out = _REFERENCE_SCANS[key](p, st0)
    keys = ("t", "q", "qd", "waist", "wvel", "g", "k", "com")
    res = {k: np.asarray(v) for k, v in zip(keys, out)}
    res["t_done"] = float(st.t_done)
    return res


def reference_energy(ref, gravity=(0.0, 0.0, -9.81), steps=None) -> dict:
    """Supplemented energy, biped eqs. (1)-(4), of a reference motion (:func:`reference_motion`)
    through the C engine's kinematics (the pose: torso upright at the waist, joints at the
    targets), until the steps are done; split into the whole robot's (``e``), its centre of
    mass as one point mass (``e_com``: |M (g z' + a . v)| of the CoM) and the rest (``e_internal``:
    the links' motion about the CoM, the swing leg's above all, |P - P_com|), each per step
    walked (``*_step``), with ``steps`` and the power traces ``p``, ``p_com`` (n,) (W)."""
    import mujoco

    from gaitjax.metrics.biped import supplemented_power
    from gaitjax.robots.biped import BIPED

    m = BIPED.mj_model
    d = mujoco.MjData(m)
    t = ref["t"]
    n = len(t)
    dt = float(t[1] - t[0])
    links = np.arange(1, m.nbody)
    g_vec = np.asarray(gravity, np.float64)
    vel, ang, inert, com = [], [], [], []
    for i in range(n):
        d.qpos[:3], d.qpos[3:7] = ref["waist"][i], (1.0, 0.0, 0.0, 0.0)
        d.qpos[BIPED.act_qpos] = ref["q"][i]
        d.qvel[:] = 0.0
        d.qvel[:3] = ref["wvel"][i]
        d.qvel[BIPED.act_qvel] = ref["qd"][i]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        cv = d.cvel[links]
        w = cv[:, :3]
        v = cv[:, 3:] + np.cross(w, d.xipos[links] - d.subtree_com[1])
        R = d.ximat[links].reshape(-1, 3, 3)
        vel.append(v)
        ang.append(w)
        inert.append(np.einsum("nij,nj->ni", R * R, m.body_inertia[links]))
        com.append(d.subtree_com[1].copy())
    vel, ang, inert, com = map(np.asarray, (vel, ang, inert, com))
    acc, alpha = np.zeros_like(vel), np.zeros_like(ang)
    acc[1:], alpha[1:] = (vel[1:] - vel[:-1]) / dt, (ang[1:] - ang[:-1]) / dt
    mass = m.body_mass[links]
    import jax

    # in chunks of 1024 ticks: vmapped over 4096 ticks or more, this function came out wrong on
    # XLA's CPU backend (jax 0.10.2; errors as large as the power itself, checked against numpy)
    power = jax.jit(jax.vmap(lambda a, b, c, e, f: supplemented_power(mass, a, b, c, e, f, g_vec)[0]))
    p = np.concatenate([np.asarray(power(inert[j:j + 1024], vel[j:j + 1024], ang[j:j + 1024], acc[j:j + 1024],
                                         alpha[j:j + 1024]), np.float64) for j in range(0, n, 1024)])
    M = float(mass.sum())
    vc = np.zeros_like(com)
    vc[1:-1] = (com[2:] - com[:-2]) / (2 * dt)
    ac = np.zeros_like(com)
    ac[1:] = (vc[1:] - vc[:-1]) / dt
    p_com_signed = M * (-(vc @ g_vec) + np.sum(ac * vc, axis=1))
    p_signed = np.array([-(np.sum(mass * (vel[i] @ g_vec))) + np.sum(mass[:, None] * acc[i] * vel[i])
                         + np.sum(inert[i] * alpha[i] * ang[i]) for i in range(n)])
    on = (t < ref["t_done"]) & (np.arange(n) > 1)
    if steps is None:  # the whole walk, per step
        steps = max(int(ref["k"][t <= ref["t_done"] + dt].max()), 1)
    else:  # the steps k0 <= k < k1 alone (k: steps completed), e.g. the steady ones
        k0, k1 = steps
        on &= (ref["k"] >= k0) & (ref["k"] < k1)
        steps = k1 - k0
    # the links' motion about the CoM, by group: d/dt of 1/2 m |v - v_c|^2 and the rotations
    groups = {"torso": [0]}
    for side in ("R", "L"):
        groups[f"{side} leg"] = [i for i in range(len(links)) if m.body(int(links[i])).name.startswith(side + "_")]
    p_int = {}
    for gname, idx in groups.items():
        idx = np.asarray(idx)
        rel_v = vel[:, idx] - vc[:, None, :]
        rel_a = acc[:, idx] - ac[:, None, :]
        p_int[gname] = (np.sum(mass[idx][None, :, None] * rel_a * rel_v, axis=(1, 2))
                        + np.sum(inert[:, idx] * alpha[:, idx] * ang[:, idx], axis=(1, 2)))
    e, e_com = float(np.sum(p[on]) * dt), float(np.sum(np.abs(p_com_signed[on])) * dt)
    e_int = float(np.sum(np.abs(p_signed - p_com_signed)[on]) * dt)
    # the planned CoM (the modules' point mass) as one point mass, for comparison with the pose's
    cp = ref["com"]
    vp = np.zeros_like(cp)
    vp[1:-1] = (cp[2:] - cp[:-2]) / (2 * dt)
    ap = np.zeros_like(cp)
    ap[1:] = (vp[1:] - vp[:-1]) / dt
    e_plan = float(np.sum(np.abs(M * (-(vp @ g_vec) + np.sum(ap * vp, axis=1)))[on]) * dt)
    com_err = float(np.max(np.linalg.norm(com[on] - cp[on], axis=1))) if on.any() else 0.0
    parts = {f"e_{k.replace(' ', '_')}_step": float(np.sum(np.abs(v[on])) * dt) / steps for k, v in p_int.items()}
    return {**parts, "e_plan_step": e_plan / steps, "com_error": com_err, "e": e, "e_com": e_com, "e_internal": e_int, "steps": steps, "e_step": e / steps,
            "e_com_step": e_com / steps, "e_internal_step": e_int / steps, "p": p, "p_com": np.abs(p_com_signed)}


#: the reference motions of the energy split: the three modules and the pendulum gait's ablations
ENERGY_VARIANTS = {
    "static": {"sbg.mode": "static"},
    "mpg": {"sbg.mode": "mpg"},
    "mlip": {"sbg.mode": "mlip"},
    "mlip, pure arc": {"sbg.mode": "mlip", "sbg.mlip_round": 0.0},
    "mlip, constant height": {"sbg.mode": "mlip", "sbg.mlip_arc": 0.0},
    "mlip, ankle pivot": {"sbg.mode": "mlip", "sbg.mlip_pivot": 0.035},
    "mlip, no lift": {"sbg.mode": "mlip", "sbg.lift": 0.0},
    "static, no lift": {"sbg.mode": "static", "sbg.lift": 0.0},
}
STEADY = (3, 9)  #: the steady steps of the energy split (k completed: steps 4 to 9 of 10)


def energy_split(duration: float = DURATION) -> dict:
    """Per-steady-step supplemented energy of each :data:`ENERGY_VARIANTS` reference motion,
    split (:func:`reference_energy` over :data:`STEADY`), and over the whole walk (``walk_*``)."""
    out = {}
    for name, values in ENERGY_VARIANTS.items():
        ref = reference_motion(values, duration)
        e = {k: v for k, v in reference_energy(ref, steps=STEADY).items() if not k.startswith("p")}
        w = reference_energy(ref)
        e.update(walk_e=w["e"], walk_e_step=w["e_step"], walk_steps=w["steps"])
        out[name] = e
    return out


def _mean_ok_stat(success, values):
    """Mean of ``values`` over the successful trials, as a function of trial weights (m, n)."""
    s = np.asarray(success, np.float64)
    v = np.where(s > 0, np.asarray(values, np.float64), 0.0)

    def stat(w):
        n_ok = w @ s
        return np.where(n_ok > 0, (w @ (s * v)) / np.maximum(n_ok, 1e-300), np.nan)

    return stat


def selector_claims(res, labels, *, resamples: int = 2000, seed: int = 0, level: float = 0.95) -> list[dict]:
    """The seed's Table 3 claim, tested per course and transition algorithm: the selector's energy
    efficiency (walk distance per supplemented energy, measured and of the reference motion) is
    above the static walk's. The test: the ratio of the mean efficiencies over the successful
    rollouts, selector / static, with its bootstrap interval (:func:`~gaitjax.studies.intervals.ratio_interval`,
    each group resampled on its own) and the two-sided permutation p of the ratio
    (:func:`~gaitjax.studies.intervals.permutation_p`); the claim is supported where the interval
    lies above 1, refuted where it lies below 1, and undecided otherwise. Also the success counts
    side by side with Fisher's exact p (:func:`gaitjax.stats.fisher_exact_p`)."""
    from gaitjax.stats import fisher_exact_p
    from gaitjax.studies import intervals as ci

    lab = np.array(["/".join(x) for x in labels])
    succ = np.asarray(res["success"]) > 0
    out = []
    for c in COURSES:
        base = lab == f"{c}/static"
        for m in ("sbg", "sbg-alg2", "sbg-alg2+"):
            sel = lab == f"{c}/{m}"
            if not base.any() or not sel.any():
                continue
            for metric in ("efficiency", "efficiency_ref"):
                v = np.asarray(res[metric], np.float64)
                sa, sb = _mean_ok_stat(succ[base], v[base]), _mean_ok_stat(succ[sel], v[sel])
                r = ci.ratio_interval(sa, int(base.sum()), sb, int(sel.sum()), resamples=resamples,
                                      seed=[seed, len(out)], level=level)
                pooled_s, pooled_v = np.concatenate([succ[base], succ[sel]]), np.concatenate([v[base], v[sel]])
                pst = _mean_ok_stat(pooled_s, pooled_v)
                p = ci.permutation_p(pst, int(base.sum()), int(sel.sum()), r["value"], resamples=resamples,
                                     seed=seed + 17 * len(out))
                verdict = ("supported" if r["lo"] > 1 else "refuted" if r["hi"] < 1 else "undecided") \
                    if np.isfinite(r["lo"]) else "untestable"
                out.append({"course": c, "mode": m, "metric": metric, "ratio": r["value"], "lo": r["lo"],
                            "hi": r["hi"], "static": r["a"], "selector": r["b"], "p": p, "verdict": verdict,
                            "n_static_ok": int(succ[base].sum()), "n_static": int(base.sum()),
                            "n_selector_ok": int(succ[sel].sum()), "n_selector": int(sel.sum()),
                            "success_p": float(fisher_exact_p(int(succ[base].sum()), int(base.sum()),
                                                        int(succ[sel].sum()), int(sel.sum())))})
    return out


def claims_report(claims, level: float = 0.95) -> str:
    from gaitjax.studies.intervals import fmt_ci
    from gaitjax.tables import table

    rows = [[f"{c['course']}/{c['mode']}", c["metric"], fmt_ci(c["static"], None, None),
             fmt_ci(c["selector"], None, None), fmt_ci(c["ratio"], c["lo"], c["hi"]), f"{c['p']:.3g}",
             c["verdict"], f"{c['n_static_ok']}/{c['n_static']} vs {c['n_selector_ok']}/{c['n_selector']}",
             f"{c['success_p']:.3g}"] for c in claims]
    return table(rows, headers=["course/mode", "efficiency", "static", "selector", "ratio [CI]", "perm. p",
                                "claim", "success", "Fisher p"]) + \
        f"\n  (the seed: selector above static; ratio of the mean efficiencies over the successful rollouts, " \
        f"{100 * level:g} % bootstrap interval)"


def write_intervals(g, summary, keys, level: float = 0.95) -> None:
    """The table with its intervals in the subgroup ``intervals`` of ``g`` (replacing it), over
    ``condition`` (the summary's labels): ``success_rate``, ``fell_rate``, ``defensive_rate``
    (with ``_n``, the rollouts), the means of ``keys`` over the successful rollouts (``_n``: how
    many), ``index``; each with ``_lo`` and ``_hi`` in its units."""
    from gaitjax.robots.biped import BIPED
    from gaitjax.rollout import metric_specs
    from gaitjax.studies import intervals as ci

    if "intervals" in g:
        del g["intervals"]
    specs = {m.name: m for m in metric_specs(BIPED)}
    labels = list(summary)
    rows = [summary[x] for x in labels]
    qs = {}
    for key, _metric, doc in RATES:
        rk = "success_rate" if key == "success" else f"{key}_rate"
        qs[rk] = {"value": [r[rk] for r in rows], "lo": [r[f"{rk}_lo"] for r in rows],
                  "hi": [r[f"{rk}_hi"] for r in rows], "n": [r["trials"] for r in rows],
                  "units": "1", "long_name": f"fraction of the {doc}", "method": ci.CI_RATE}
    for k in keys:
        spec = specs.get(k)
        qs[k] = {"value": [r[k] for r in rows], "lo": [r[f"{k}_lo"] for r in rows],
                 "hi": [r[f"{k}_hi"] for r in rows], "n": [r[f"{k}_n"] for r in rows],
                 "units": spec.unit if spec else "1",
                 "long_name": f"mean over the successful rollouts: {spec.doc if spec else k}",
                 "method": ci.CI_MEAN}
    if all("index_lo" in r for r in rows):
        qs["index"] = {"value": [r["index"] for r in rows], "lo": [r["index_lo"] for r in rows],
                       "hi": [r["index_hi"] for r in rows], "n": [r["trials"] for r in rows],
                       "units": "1", "long_name": "evaluation index of section 2.5 (success rate, "
                       "velocity and efficiency, each scaled; larger is better)",
                       "method": ci.CI_POOLED}
    ci.write_table(g.create_group("intervals"), "condition", labels, qs, level,
                   dim_attrs={"long_name": "condition of the table: gait/terrain or course/mode"})


def intervals_report(summary, keys, first: str, paper=None, level: float = 0.95) -> str:
    """The table as text, every measured entry ``value [lo, hi]``: the rates (success ``k/n
    [lo, hi]`` with the seed's count beside it where ``paper`` gives one, falls, defensive
    falls) and the evaluation index; then the means over the successful rollouts."""
    from gaitjax.studies.intervals import fmt_ci, fmt_rate
    from gaitjax.tables import table

    rows = []
    for label, r in summary.items():
        row = [label, fmt_rate(r["success"], r["trials"], r["success_rate_lo"], r["success_rate_hi"])]
        if paper is not None:
            row.append(paper.get(label, "-"))
        row += [fmt_rate(r["fell"], r["trials"], r["fell_rate_lo"], r["fell_rate_hi"]),
                fmt_rate(r["defensive"], r["trials"], r["defensive_rate_lo"], r["defensive_rate_hi"]),
                fmt_ci(r["index"], r.get("index_lo"), r.get("index_hi"))]
        rows.append(row)
    heads = [first, "success [rate CI]"] + (["seed (of 20)"] if paper is not None else []) + \
        ["fell", "defensive", "index"]
    out = [table(rows, headers=heads)]
    for i in range(0, len(keys), 4):  # four means a table keeps the lines readable
        part = keys[i:i + 4]
        means = [[label] + [fmt_ci(r[k], r.get(f"{k}_lo"), r.get(f"{k}_hi")) for k in part]
                 for label, r in summary.items()]
        out.append(table(means, headers=[first, *part]))
    out.append(f"  (means over the successful rollouts; value [lo, hi]: {100 * level:g} % interval over "
               "the condition's rollouts)")
    return "\n".join(out)


def write_group(h5, name, res, labels, summary, label_names=None, attrs=None):
    """Write one experiment's rows to group ``name`` of an open file (``netcdf.open_file``) (replacing what it held),
    as netCDF-4: every dataset over the dimension ``row`` (one rollout each), with the rows'
    condition (``label``, ``"/".join`` of the label tuple, and one coordinate per ``label_names``
    entry) and ``trial`` (the trial's index within its condition) as coordinates, metric units and
    descriptions; the rows' parameters in the subgroup ``params`` (its own ``row``)."""
    from gaitjax.registry import REGISTRY
    from gaitjax.robots.biped import BIPED
    from gaitjax.rollout import metric_specs
    from gaitjax.store import netcdf

    g = h5.require_group(name)
    for k in list(g):
        del g[k]
    n = len(labels)
    specs = {m.name: m for m in metric_specs(BIPED)}
    param_set = REGISTRY.param_set("biped", "sbg")
    row_doc = "rollout: one randomised trial of one condition"
    row = netcdf.scale(g, "row", np.arange(n, dtype=np.int64), long_name=row_doc)
    lab = ["/".join(x) for x in labels]
    names = list(label_names or ())
    netcdf.variable(g, "label", np.array(lab, dtype=object), (row,),
            long_name="condition of the row" + (f" ({'/'.join(names)})" if names else ""))
    for i, ln in enumerate(names):
        netcdf.variable(g, ln, np.array([x[i] for x in labels], dtype=object), (row,), long_name=ln)
    seen: dict[str, int] = {}
    trial = np.zeros(n, np.int64)
    for i, x in enumerate(lab):
        trial[i] = seen[x] = seen.get(x, -1) + 1
    netcdf.variable(g, "trial", trial, (row,), long_name="index of the randomised trial within its condition")
    coords = " ".join(["label", *names, "trial"])
    for k, v in res.items():
        if k == "params":
            p = g.create_group("params")
            prow = netcdf.scale(p, "row", np.arange(n, dtype=np.int64), long_name=row_doc)
            for pn, pv in v.items():
                spec = param_set[pn] if pn in param_set else None
                netcdf.variable(p, pn, pv, (prow,), units=spec.unit if spec else None,
                        description=spec.doc if spec else None)
        else:
            spec = specs.get(k)
            netcdf.variable(g, k, v, (row,), units=spec.unit if spec else None,
                    description=spec.doc if spec else None, coordinates=coords)
    g.attrs["summary"] = netcdf.strict_json(summary)
    for k, v in (attrs or {}).items():
        g.attrs[k] = v


#: the recorded traces (course, time, ...): the dimensions after time, units and what each is
TRACE_LAYOUT = {
    "qpos": (("qpos_entry",), None, "generalised coordinates: torso position (m) and orientation "
             "(quaternion), joint angles (rad)"),
    "torque": (("joint",), "N m", "motor torques"),
    "q_des": (("joint",), "rad", "joint targets of the gait"),
    "zmp": (("xy",), "m", "ZMP in the world from the sole sensors, (B6)"),
    "zmp_dev": (("xy",), "m", "ZMP offset from the loaded soles' centre, (B7); x is the selector's z"),
    "angmom": ((), "kg m^2/s", "angular momentum H about the CoM (sagittal), (B8)"),
    "fz": (("sole",), "N", "normal force on each sole from its sensor"),
    "gait": ((), None, None),  # description from gaitjax.gaits.modules.NAMES
    "step": ((), "1", "steps completed"),
    "selected": ((), None, "a selection was made at this tick (every two steps)"),
    "avg": (("selector_input",), None, "80 ms averages of the selector's inputs at the last selection: "
            "ZMP offset z (m) and angular momentum H (kg m^2/s)"),
    "com_ref": (("xyz",), "m", "CoM reference of the gait"),
    "com": (("xyz",), "m", "CoM of the robot"),
    "feet": (("sole", "xyz"), "m", "sole centres in the world"),
    "slope": ((), "rad", "slope of the ground under the torso"),
}


def qpos_names(mj_model) -> list[str]:
    """A name for each entry of qpos: ``<joint>`` for a hinge or slide, ``<joint>_x`` ... ``_qz``
    for a free joint, ``<joint>_qw`` ... ``_qz`` for a ball."""
    import mujoco

    out = []
    for j in range(mj_model.njnt):
        nm, typ = mj_model.joint(j).name or f"joint{j}", mj_model.jnt_type[j]
        if typ == mujoco.mjtJoint.mjJNT_FREE:
            out += [f"{nm}_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
        elif typ == mujoco.mjtJoint.mjJNT_BALL:
            out += [f"{nm}_{c}" for c in ("qw", "qx", "qy", "qz")]
        else:
            out.append(nm)
    return out


def write_traces(h5, t, out, tr, qpos=None, joints=None, thresholds=None, attrs=None):
    """Write the recorded walks of :func:`traces` to group ``traces`` (replacing what it held), as
    netCDF-4: each trace over (``course``, ``time``, ...) with the dimensions of
    :data:`TRACE_LAYOUT` (``joint`` and ``qpos_entry`` named from ``joints`` / ``qpos`` where
    given, ``xy``, ``xyz``, ``sole`` R/L, ``selector_input`` z/H); the walks' metrics per course
    and the selector's ``thresholds`` in attributes."""
    from gaitjax.gaits.modules import NAMES
    from gaitjax.store import netcdf

    g = h5.require_group("traces")
    for k in list(g):
        del g[k]
    n_course = len(next(iter(tr.values()))) if tr else len(COURSES)
    time_ = netcdf.scale(g, "time", np.asarray(t), units="s", long_name="time at the end of the control tick")
    course = netcdf.scale(g, "course", np.array(list(COURSES)[:n_course], dtype=object),
                       long_name="course of section 6.1: I, a 5-degree slope then yielding ground; "
                                 "II, even ground then the slope")
    labels = {"qpos_entry": qpos, "joint": joints, "xy": ["x", "y"], "xyz": ["x", "y", "z"],
              "sole": ["R", "L"], "selector_input": ["z", "H"]}
    scales = {}

    def scale(dim, size):
        if dim in scales and scales[dim].shape[0] != size:
            dim = f"{dim}_{size}"
        if dim not in scales:
            lab = labels.get(dim)
            vals = np.array(list(lab), dtype=object) if lab is not None and len(lab) == size else np.arange(size)
            scales[dim] = netcdf.scale(g, dim, vals)
        return scales[dim]

    gait_doc = "module walking: " + ", ".join(f"{k} {v}" for k, v in NAMES.items())
    for k, v in tr.items():
        v = np.asarray(v)
        extra, units, doc = TRACE_LAYOUT.get(k, ((), None, None))
        if len(extra) != v.ndim - 2:
            extra = tuple(f"{k}_{i}" for i in range(v.ndim - 2))
        dims = (course, time_, *(scale(d, n) for d, n in zip(extra, v.shape[2:])))
        netcdf.variable(g, k, v, dims, units=units, description=gait_doc if k == "gait" else doc)
    for k, v in out.items():
        g.attrs[k] = np.asarray(v).tolist()
    for k, v in (thresholds or {}).items():
        g.attrs[k] = float(v)
    for k, v in (attrs or {}).items():
        g.attrs[k] = v


def traces(ev, seed: int):
    """One recorded selector walk of each course (batch 2): (time, frames per course)."""
    from gaitjax.rollout import rollout_keys

    rows = [{"sbg.mode": -1.0, **COURSES["I"]}, {"sbg.mode": -1.0, **COURSES["II"]}]
    out, tr = ev.record(row_params(ev, rows), rollout_keys(seed, [0, 1]))
    gs = tr.pop("gait_state")  # the selector's state in each frame: what the traces show of it
    tr.update(gait=gs.g, step=gs.k, selected=gs.selected, avg=gs.avg, com_ref=gs.com)
    return ev.time, out, tr


def plot_traces(t, out, tr, params, png):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gaitjax.gaits.modules import NAMES

    n_avg = max(1, int(round(0.080 / (t[1] - t[0]))))
    kern = np.ones(n_avg) / n_avg
    for b, course in enumerate(("I", "II")):
        fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        sel = tr["selected"][b].astype(bool)
        ax[0].step(t, tr["gait"][b], where="post", color="tab:blue")
        ax[0].set_yticks(range(5))
        ax[0].set_yticklabels([NAMES[i] for i in range(5)], fontsize=7)
        ax[0].set_title(f"course {course}: " + ("5-degree slope, then yielding ground" if course == "I"
                                                  else "even ground, then a 5-degree slope")
                        + f" (success {int(out['success'][b])})")
        H, z = tr["angmom"][b], tr["zmp_dev"][b][:, 0] * 1e3
        ax[1].plot(t, H, color="gold", lw=0.6, label="measured")
        ax[1].plot(t, np.convolve(H, kern)[: len(H)], color="red", lw=1.0, label="80 ms average")
        for v in (params["beta_min"], params["beta_max"]):
            ax[1].axhline(v, color="green", lw=0.8)
        ax[1].set_ylabel("angular momentum\n[kg m^2/s]")
        ax[1].set_ylim(-0.15, 0.15)
        ax[2].plot(t, z, color="gold", lw=0.6)
        ax[2].plot(t, np.convolve(z, kern)[: len(z)], color="red", lw=1.0)
        for v in (params["alpha_min"], params["alpha_max"]):
            ax[2].axhline(v * 1e3, color="green", lw=0.8)
        for v in (params["gamma_min"], params["gamma_max"]):
            ax[2].axhline(v * 1e3, color="green", lw=0.8, ls=":")
        ax[2].set_ylabel("ZMP offset [mm]")
        ax[2].set_ylim(-60, 60)
        ax[2].set_xlabel("time [s]")
        for a in ax:
            for ts in t[sel]:
                a.axvline(ts, color="k", ls="--", lw=0.6)
        ax[1].legend(fontsize=7, loc="upper right")
        fig.tight_layout()
        fig.savefig(f"{png}_course{course}.png", dpi=110)
        plt.close(fig)


def _rate_err(summary, labels):
    """(2, n) error bars (%) of the success rates' intervals, or None without them."""
    rows = [summary[x] for x in labels]
    if not all("success_rate_lo" in r for r in rows):
        return None
    return np.array([[100 * (r["success_rate"] - r["success_rate_lo"]) for r in rows],
                     [100 * (r["success_rate_hi"] - r["success_rate"]) for r in rows]])


def _mean_err(summary, labels, key):
    rows = [summary[x] for x in labels]
    v = np.array([r.get(key, np.nan) for r in rows], float)
    lo = np.array([r.get(f"{key}_lo", np.nan) for r in rows], float)
    hi = np.array([r.get(f"{key}_hi", np.nan) for r in rows], float)
    return v, np.nan_to_num(np.stack([v - lo, hi - v]), nan=0.0)


def plot_tables(s1, s3, png):
    """Tables 1 and 3 beside the seed's: success (ours with Clopper-Pearson intervals, the
    seed's counts of 20 as black marks), the supplemented energy per step on each ground
    (measured and of the reference motion, with the seed's Table 3 total / 10 marked) and the
    courses' energy efficiency (ditto, with the seed's Table 3 efficiencies), log scales where
    the seed's and ours differ by a factor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(12, 8.5))
    gaits, terrains = list(GAITS), list(TERRAINS)
    w = 0.25
    for j, t in enumerate(terrains):
        labels = [f"{g}/{t}" for g in gaits]
        vals = [100 * s1[x]["success"] / s1[x]["trials"] for x in labels]
        x = np.arange(3) + (j - 1) * w
        ax[0, 0].bar(x, vals, w, label=t, yerr=_rate_err(s1, labels), capsize=2, error_kw={"elinewidth": 0.8})
        seed = [100 * PAPER_TABLE1[g][t] / 20 for g in gaits]
        ax[0, 0].plot(x, seed, "k_", ms=14, mew=2, label="seed (of 20)" if j == 0 else None)
    ax[0, 0].set_xticks(range(3))
    ax[0, 0].set_xticklabels(gaits)
    ax[0, 0].set_ylabel("success over 10 steps [%]\n(95 % Clopper-Pearson intervals)")
    ax[0, 0].set_title("Table 1: each module alone")
    ax[0, 0].legend(fontsize=7, ncol=2)
    modes = list(MODES)
    for j, c in enumerate(COURSES):
        labels = [f"{c}/{m}" for m in modes]
        vals = [100 * s3[x]["success"] / s3[x]["trials"] for x in labels]
        x = np.arange(len(modes)) + (j - 0.5) * 0.35
        ax[0, 1].bar(x, vals, 0.35, label=f"course {c}", yerr=_rate_err(s3, labels), capsize=2,
                     error_kw={"elinewidth": 0.8})
        seed = [100 * PAPER_TABLE3[f"sbg-{c}" if m == "sbg" else m][0] / 20 if not m.startswith("sbg-alg2") else np.nan
                for m in modes]
        ax[0, 1].plot(x, seed, "k_", ms=12, mew=2, label="seed (of 20)" if j == 0 else None)
    ax[0, 1].set_xticks(range(len(modes)))
    ax[0, 1].set_xticklabels(modes)
    ax[0, 1].set_title("Table 3: courses of section 6.1 (seed's single gaits: both courses)")
    ax[0, 1].legend(fontsize=7)
    for j, (key, name) in enumerate((("e_step", "measured"), ("e_ref_step", "reference motion"))):
        for k, t in enumerate(terrains):
            labels = [f"{g}/{t}" for g in gaits]
            v, err = _mean_err(s1, labels, key)
            x = np.arange(3) + (k - 1) * w + (j - 0.5) * w / 2
            ax[1, 0].bar(x, v, w / 2, yerr=err, capsize=1.5, color=f"C{k}", alpha=1.0 if j == 0 else 0.45,
                         label=f"{t}, {name}", error_kw={"elinewidth": 0.7})
    ax[1, 0].plot(np.arange(3), [PAPER_TABLE3[g][2] / 10 for g in gaits], "k_", ms=20, mew=2,
                  label="seed (Table 3 total / 10)")
    ax[1, 0].set_yscale("log")
    ax[1, 0].set_xticks(range(3))
    ax[1, 0].set_xticklabels(gaits)
    ax[1, 0].set_ylabel("supplemented energy per step [N m]\n(biped eqs. (1)-(4); dark measured, light reference)")
    ax[1, 0].legend(fontsize=6, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.08))
    for j, (key, name) in enumerate((("efficiency", "measured"), ("efficiency_ref", "reference motion"))):
        for k, c in enumerate(COURSES):
            labels = [f"{c}/{m}" for m in modes]
            v, err = _mean_err(s3, labels, key)
            x = np.arange(len(modes)) + (k - 0.5) * 0.35 + (j - 0.5) * 0.17
            ax[1, 1].bar(x, v, 0.17, yerr=err, capsize=1.5, color=f"C{k}", alpha=1.0 if j == 0 else 0.45,
                         label=f"course {c}, {name}", error_kw={"elinewidth": 0.7})
    for k, c in enumerate(COURSES):
        seed = [PAPER_TABLE3[f"sbg-{c}" if m == "sbg" else m][4] if not m.startswith("sbg-alg2") else np.nan for m in modes]
        ax[1, 1].plot(np.arange(len(modes)) + (k - 0.5) * 0.35, seed, "k_", ms=10, mew=2,
                      label="seed" if k == 0 else None)
    ax[1, 1].set_yscale("log")
    ax[1, 1].set_xticks(range(len(modes)))
    ax[1, 1].set_xticklabels(modes)
    ax[1, 1].set_ylabel("energy efficiency [m / (N m)]\n(mean over the successful trials)")
    ax[1, 1].legend(fontsize=6, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.08))
    fig.tight_layout()
    fig.savefig(f"{png}_tables.png", dpi=110)
    plt.close(fig)


def plot_energy_split(split, png):
    """The reference motions' supplemented energy per steady step (biped eqs. (1)-(4), steps 4
    to 9, no physics), split into the CoM as a point mass and the links' motion about it (torso,
    legs), for the modules and the pendulum gait's ablations: ``split`` {name: reference_energy
    dict}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(split)
    fig, ax = plt.subplots(figsize=(10, 4))
    x = np.arange(len(names))
    tot = [split[n]["e_step"] for n in names]
    com = [split[n]["e_com_step"] for n in names]
    tor = [split[n]["e_torso_step"] for n in names]
    legs = [split[n]["e_R_leg_step"] + split[n]["e_L_leg_step"] for n in names]
    ax.bar(x - 0.3, tot, 0.2, color="k", label="whole robot, |P| (biped eq. (3))")
    ax.bar(x - 0.1, com, 0.2, color="C0", label="CoM as a point mass")
    ax.bar(x + 0.1, tor, 0.2, color="C1", label="torso about the CoM")
    ax.bar(x + 0.3, legs, 0.2, color="C2", label="legs about the CoM")
    ax.set_xticks(x)
    ax.set_xticklabels(names, fontsize=8, rotation=15)
    ax.set_ylabel("supplemented energy per steady step [N m]")
    ax.set_title("reference motions (no physics), steady steps 4-9 on even ground")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(f"{png}_energy_split.png", dpi=110)
    plt.close(fig)


def check_args(a) -> None:
    """Validate the command's options (raises UserError, before anything is compiled)."""
    if a.replicates < 1:
        raise UserError(f"--replicates must be at least 1, got {a.replicates}")
    if a.resamples < 1 or not 0 < a.level < 1:
        raise UserError(f"need --resamples >= 1 and 0 < --level < 1, got {a.resamples}, {a.level:g}")
    if a.seed < 0:
        raise UserError(f"--seed must be non-negative, got {a.seed}")
    if not (math.isfinite(a.duration) and a.duration > SETTLE):
        raise UserError(f"--duration must be a number of seconds above {SETTLE:g} (the settle time), "
                        f"got {a.duration:g}")
    folder = os.path.dirname(os.path.abspath(a.out))
    if not os.path.isdir(folder):
        raise UserError(f"{a.out}: no such directory {folder}")
    from gaitjax import preflight

    preflight.results_output(a.out, option="-o")
    if a.png is not None:  # a prefix: its figures are PNG files beside it
        if os.path.splitext(a.png)[1].lower() not in ("", ".png"):
            raise UserError(f"--png {a.png}: a prefix of PNG figures (e.g. out/biped), not a "
                            f"{os.path.splitext(a.png)[1]} file")
        pdir = os.path.dirname(os.path.abspath(a.png))
        if not os.path.isdir(pdir):
            raise UserError(f"--png {a.png}: no such directory {pdir}")


def main(argv=None, prog: str = "gaitjax study biped") -> int:
    ap = OneLineParser(prog=prog, description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--out", required=True, help="HDF5 results file")
    ap.add_argument("--png", default=None, help="prefix of the PNG figures")
    ap.add_argument("--replicates", "--trials", dest="replicates", type=int, default=REPLICATES,
                    help=f"randomised rollouts per condition, each with its own key and draws (default "
                         f"{REPLICATES}, sized for a CPU; the seed's tables are of 20 trials)")
    ap.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples of the intervals")
    ap.add_argument("--level", type=float, default=0.95, help="confidence level of the intervals")
    ap.add_argument("--duration", type=float, default=DURATION,
                    help=f"simulated seconds per rollout (default {DURATION:g}: ten static steps fit; in a "
                         "shorter rollout a walk that has not done its steps is not a success)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", choices=("table1", "courses", "traces", "energy"), action="append")
    a = ap.parse_args(argv)
    try:
        check_args(a)
        from gaitjax.runtime import setup

        setup()  # as the gaitjax command does: quiet logs, GAITJAX_CACHE (default ~/.cache/gaitjax)
        _run(a)
    except UserError as e:
        print(f"gaitjax: error: {e}", file=sys.stderr)
        return 2
    return 0


def _paper_success(kind: str) -> dict[str, str]:
    """The seed's success counts (of 20 trials) by label, for the column beside ours."""
    if kind == "table1":
        return {f"{g}/{t}": f"{PAPER_TABLE1[g][t]}/20" for g in GAITS for t in TERRAINS if t in PAPER_TABLE1[g]}
    out = {}
    for c in COURSES:
        for m in MODES:
            key = f"sbg-{c}" if m == "sbg" else m
            if key in PAPER_TABLE3:
                out[f"{c}/{m}"] = f"{PAPER_TABLE3[key][0]}/20"
    return out


def _run(a) -> None:
    from gaitjax.store import netcdf
    from gaitjax.studies.intervals import info as ci_info

    only = set(a.only or ("table1", "courses", "traces", "energy"))
    keys1 = ["walk_speed", "walk_time", "e_step", "e_sup_sag", "e_sup_lat", "e_sup", "efficiency",
             "e_ref_step", "e_ref_sag", "e_ref_lat", "e_ref", "efficiency_ref"]
    keys3 = keys1 + ["steps_static", "steps_mpg", "steps_mlip", "transitions", "stab_clipped"]
    run_attrs = {"duration": a.duration, "trials": a.replicates, "replicates": a.replicates, "seed": a.seed,
                 **ci_info(a.resamples, a.seed, a.level)}
    opts = dict(resamples=a.resamples, seed=a.seed, level=a.level)
    s1 = s3 = None
    try:
        h5 = netcdf.open_file(a.out, "a")
    except OSError as e:
        raise UserError(f"{a.out}: cannot open for writing ({' '.join(str(e).split())})") from None
    with h5:
        ev = evaluator(a.duration)
        for k, v in run_attrs.items():
            h5.attrs[k] = v
        netcdf.describe(h5, "gaitjax study biped: the sensor-based gait generator's walks and courses",
                        history=f"gaitjax study biped: {', '.join(sorted(only))}")
        if "table1" in only:
            print(f"Table 1 ({a.replicates} rollouts per condition)", flush=True)
            rows, labels = table1_rows(a.replicates, a.seed)
            cells, reps = replicate_index(labels)
            res = run_rows(ev, rows, a.seed, cells=cells, replicates=reps)
            s1 = summarise(res, labels, keys1, **opts)
            write_group(h5, "table1", res, labels, s1, label_names=("gait", "terrain"), attrs=run_attrs)
            write_intervals(h5["table1"], s1, keys1, a.level)
            print(intervals_report(s1, keys1, "gait/terrain", _paper_success("table1"), a.level))
        if "courses" in only:
            print(f"Courses (Table 3, {a.replicates} rollouts per condition)", flush=True)
            rows, labels = course_rows(a.replicates, a.seed)
            cells, reps = replicate_index(labels)
            res = run_rows(ev, rows, course_seed(a.seed), cells=cells, replicates=reps)
            s3 = summarise(res, labels, keys3, **opts)
            write_group(h5, "courses", res, labels, s3, label_names=("course", "mode"), attrs=run_attrs)
            write_intervals(h5["courses"], s3, keys3, a.level)
            print(intervals_report(s3, keys3, "course/mode", _paper_success("courses"), a.level))
            claims = selector_claims(res, labels, resamples=a.resamples, seed=a.seed, level=a.level)
            h5["courses"].attrs["claims"] = json.dumps(claims)
            print(claims_report(claims, a.level))
        if "traces" in only:
            print("Traces (Figs. 7-8)", flush=True)
            t, out, tr = traces(ev, a.seed)
            p = {k: ev.param_set[f"sbg.{k}"].default_number for k in
                 ("alpha_min", "alpha_max", "beta_min", "beta_max", "gamma_min", "gamma_max")}
            write_traces(h5, t, out, tr, qpos=qpos_names(ev.robot.mj_model), joints=ev.robot.actuator_joints,
                         thresholds=p, attrs={"duration": a.duration, "seed": a.seed})
            if a.png:
                plot_traces(t, out, tr, p, a.png)
        if "energy" in only:
            print("Energy split of the reference motions (no physics; steady steps "
                  f"{STEADY[0] + 1}-{STEADY[1]})", flush=True)
            split = energy_split(a.duration)
            h5.require_group("energy").attrs["split"] = json.dumps(split)
            from gaitjax.tables import table

            cols = ("e_step", "e_com_step", "e_internal_step", "e_torso_step", "e_R_leg_step", "e_L_leg_step",
                    "e_plan_step", "walk_e_step")
            print(table([[n] + [f"{e[c]:.4f}" for c in cols] for n, e in split.items()],
                        headers=["reference motion", *cols]))
            print("  (N m per step, biped eqs. (1)-(4) of the planned pose; walk_e_step: the whole walk "
                  "over its steps, the start included)")
            if a.png:
                plot_energy_split(split, a.png)
    if a.png and s1 is not None and s3 is not None:
        plot_tables(s1, s3, a.png)


if __name__ == "__main__":
    sys.exit(main())
