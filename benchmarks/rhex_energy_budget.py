"""Where a RHex gait's energy goes, and what regeneration would give back (gaitjax/studies/RHEX.md,
"Does the missing regeneration cost the run?").

    python benchmarks/rhex_energy_budget.py SPEC [--vary clock.omega] [--n 4] [--dissipation]

Each value of the ``--vary`` axis of SPEC (every other axis at its first value, SPEC's [fixed]
as given) is recorded ``--n`` times (the spec's seed, one noise key per rollout). Per rollout, over
the window after the settle and from the recorded motor torques tau of every tick and the hip
speeds omega they were computed from: the motors' positive and negative mechanical work (tau omega split by sign), their copper
loss R (tau / k_t)^2, the electrical energy as the metrics count it (each motor's tau omega +
R (tau / k_t)^2 clipped at zero when the robot's motors do not regenerate) and unclipped (ideal
regeneration), and f_e (RHex eq. (5), the electronics' constant power added) both ways. The
clipped f_e is checked against the rollout's own ``f_e`` metric. Printed: a row per value, the
means over its rollouts (and the range of f_e).

With ``--dissipation``, also where the motors' net work goes ("Where does the run's mechanical
work go?" in gaitjax/studies/RHEX.md). Every tick is replayed in the C engine: the state it
started from, the actuator inputs it applied and the model it stepped (the row's model fields,
and the per-tick fields the robot's ``act`` set from that state, e.g. RHex's rolling-contact
margins) go into ``mj_forward``, and each force's work over the tick is its generalized force
times the velocity the tick ended with (the displacement it produced, qvel' dt). Parts: the
motors' work, the dampers' (``dof_damping`` qvel'^2, as the implicit integrator applies them;
slides, unactuated hinges and actuated hinges apart), every floor contact's, split exactly into
its normal part f_n v_n (touchdown) and its tangential part f_t . v_t (slip) from the pyramid's
rows, other contacts, the joint limits and the dofs' friction loss. With the change of the
mechanical energy (kinetic, gravitational, springs') over the window, the residual is what the
integrator itself takes (a semi-implicit step loses (1/2) dv' M dv each tick) plus the pairing's
error. Each part is printed per newton of weight and metre travelled, as f_e."""

from __future__ import annotations

import argparse
import functools
import sys

import numpy as np

from gaitjax.metrics import G


def energy_parts(torque, omega, k_t: float, resistance: float, dt: float) -> dict:
    """Energies (J) over frames of one rollout: ``torque`` and ``omega`` (n, motors). The
    electrical power is the metrics' own (M1), ``motor_power_each``, with and without
    regeneration."""
    from gaitjax.metrics import motor_power_each
    from gaitjax.robots.base import MotorModel

    mech = torque * omega
    copper = resistance * (torque / k_t) ** 2

    def elec(regen: bool) -> float:
        m = MotorModel(k_t=k_t, resistance=resistance, torque_limit=float("inf"), regen=regen)
        return float(np.sum(np.asarray(motor_power_each(torque, omega, m))) * dt)

    return {"positive": float(np.sum(np.maximum(mech, 0.0)) * dt),
            "negative": float(np.sum(np.minimum(mech, 0.0)) * dt),
            "copper": float(np.sum(copper) * dt),
            "clipped": elec(False),
            "unclipped": elec(True)}


def f_e(e_motors: float, p_electronics: float, window_time: float, mass: float, distance: float) -> float:
    """RHex eq. (5): (E_motors + P_electronics T) / (m g d); inf when not moving forward."""
    if not distance > 0:
        return float("inf")
    return (e_motors + p_electronics * window_time) / (mass * G * distance)


#: model fields a robot's per-tick ``act`` may set (the contact pairs' and geoms' margins and
#: properties), replayed tick by tick with --dissipation
TICK_FIELDS = ("pair_margin", "pair_gap", "pair_friction", "pair_solref", "pair_solimp",
               "geom_margin", "geom_gap", "geom_friction", "geom_solref", "geom_solimp")


def copy_changed_fields(m, mx, base) -> None:
    """Into the C model ``m``, every field of the mjx model ``mx`` (and of its ``opt``) that
    differs from ``base`` (the model ``m`` was put from) and that ``m`` has with the same
    shape."""
    import dataclasses

    for tgt, new, old in ((m, mx, base), (m.opt, mx.opt, base.opt)):
        for f in dataclasses.fields(new):
            if not hasattr(tgt, f.name) or f.name == "opt":
                continue
            try:
                a, b = np.asarray(getattr(new, f.name)), np.asarray(getattr(old, f.name))
                cur = getattr(tgt, f.name)
            except (TypeError, ValueError):
                continue
            if a.dtype.kind not in "fiub" or a.shape != b.shape or np.array_equal(a, b):
                continue
            if isinstance(cur, np.ndarray) and cur.shape == a.shape:
                cur[...] = a
            elif np.ndim(cur) == 0 and a.ndim == 0:
                setattr(tgt, f.name, a.item())


def row_model(ev, flat_row: dict):
    """The model one rollout of ``ev`` with the flat parameters ``flat_row`` ({name: value or
    (1,) array}) stepped: its mjx model after the robot's model-field overrides (as
    :func:`gaitjax.rollout.rollout` applies them), its nested parameters (scalars), and a
    C-engine copy with the same fields."""
    import copy

    import jax

    from gaitjax.rollout import apply_model_params

    params = jax.tree.map(lambda x: x[0], ev.full_params({k: np.atleast_1d(v) for k, v in flat_row.items()}, 1))
    mx = apply_model_params(ev.robot, ev.start.mx, params)
    m = copy.deepcopy(ev.robot.mj_model)
    copy_changed_fields(m, mx, ev.start.mx)
    return mx, params, m


@functools.lru_cache(maxsize=None)
def _tick_fields_fn(ev):
    """The jitted per-state :data:`TICK_FIELDS` of ``ev``'s robot (built and compiled once per
    evaluator, whatever the rollout replayed)."""
    import jax
    from mujoco import mjx

    robot = ev.robot
    d0 = ev.start.d0
    names = [n for n in TICK_FIELDS if hasattr(ev.start.mx, n)]

    def one(q, v, u, mx, params):
        d = mjx.kinematics(mx, d0.replace(qpos=q, qvel=v, ctrl=u))
        phys = robot.physics_init(mx, d, params)
        sensors = robot.sense(mx, d, params, phys)
        mxt, _, _ = robot.act(mx, d, params, phys, sensors, None)
        return {n: getattr(mxt, n) for n in names}

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None, None)))


def tick_fields(ev, mx, params, qpos, qvel, ctrl) -> dict:
    """Per state (frames (n, ...) of ``qpos``, ``qvel``, ``ctrl``): the :data:`TICK_FIELDS` of
    the model the robot's ``act`` sets for a tick that starts from that state (its kinematics
    from the state, its physics state from ``physics_init``)."""
    dt = ev.start.d0.qpos.dtype
    out = _tick_fields_fn(ev)(np.asarray(qpos, dt), np.asarray(qvel, dt), np.asarray(ctrl, dt), mx, params)
    return {k: np.asarray(v) for k, v in out.items()}


def contact_work(efc_force, efc_J, efc_address: int, dim: int, v) -> tuple[float, float]:
    """(W2): the power (W) of one contact's force on the velocity ``v`` (nv,), split exactly into its
    normal part f_n v_n and its tangential part f_t . v_t, from its rows of a pyramidal cone:
    ``dim`` (the contact's condim) gives 2 (dim - 1) rows (one row, a frictionless contact,
    when ``dim`` is 1), row 2k and 2k + 1 the edges J_n +- mu_k J_tk with forces f_2k, f_2k+1 >= 0.
    So f_n = sum f, v_n = (J_2k + J_2k+1) v / 2, f_tk = mu_k (f_2k - f_2k+1) and v_tk =
    (J_2k - J_2k+1) v / (2 mu_k); f_n v_n + sum_k f_tk v_tk is the rows' sum_j f_j J_j v."""
    if dim == 1:
        return float(efc_force[efc_address] * (efc_J[efc_address] @ v)), 0.0
    rows = slice(efc_address, efc_address + 2 * (dim - 1))
    f, Jv = np.asarray(efc_force[rows]), np.asarray(efc_J[rows]) @ v
    fn, vn = float(np.sum(f)), float((Jv[0] + Jv[1]) / 2)
    tang = 0.0
    for k in range(dim - 1):
        # mu_k f_tk v_tk = mu_k (f+ - f-) (Jv+ - Jv-) / (2 mu_k): mu cancels
        tang += float((f[2 * k] - f[2 * k + 1]) * (Jv[2 * k] - Jv[2 * k + 1]) / 2)
    return fn * vn, tang


PARTS = ("motors", "damp_slide", "damp_hinge", "damp_actuated", "touchdown", "slip", "contact_other",
         "limits", "friction_loss", "d_energy", "residual")


def dissipation(ev, flat_row: dict, qpos, qvel, ctrl) -> dict:
    """(W1): the work (J) of each part of :data:`PARTS` over the metrics window of one recorded rollout
    (frames (n_steps, ...) of ``qpos``, ``qvel``, ``ctrl``; frame f the state after tick f):
    the motors' work (positive: into the robot), each loss as work taken out (positive: lost),
    ``d_energy`` the mechanical energy's change and ``residual`` = motors - losses - d_energy."""
    import mujoco

    mx, params, m = row_model(ev, flat_row)
    if int(m.opt.cone) != int(mujoco.mjtCone.mjCONE_PYRAMIDAL):
        raise ValueError("the contact split (W2) reads a pyramidal cone's rows; this model's cone is elliptic")
    m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    d = mujoco.MjData(m)
    n0, n1 = ev.n_settle, ev.n_steps
    # tick f (n0 <= f < n1) starts from frame f - 1 and ends at frame f
    starts = slice(n0 - 1, n1 - 1)
    tf = tick_fields(ev, mx, params, qpos[starts], qvel[starts], ctrl[n0:n1])
    dt = float(m.opt.timestep)
    floor = {i for i in range(m.ngeom) if m.geom_bodyid[i] == 0}
    dof_jnt = m.dof_jntid
    actuated = set(int(m.actuator_trnid[a, 0]) for a in range(m.nu))
    slide = np.array([m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE for j in dof_jnt])
    act_d = np.array([int(j) in actuated for j in dof_jnt])
    hinge = np.array([m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE for j in dof_jnt]) & ~act_d
    c_lim = [int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)]
    c_fric = [int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF), int(mujoco.mjtConstraint.mjCNSTR_FRICTION_TENDON)]
    W = dict.fromkeys(PARTS, 0.0)

    def energy(k):  # kinetic + gravitational + springs' of frame k (no contact term)
        d.qpos[:], d.qvel[:] = qpos[k], qvel[k]
        mujoco.mj_forward(m, d)
        return float(d.energy[0] + d.energy[1])

    e0 = energy(n0 - 1)
    for j, f in enumerate(range(n0, n1)):
        for name in tf:
            getattr(m, name)[...] = tf[name][j]
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos[f - 1], qvel[f - 1], ctrl[f]
        mujoco.mj_forward(m, d)
        v = np.asarray(qvel[f], float)
        W["motors"] += float(d.qfrc_actuator @ v) * dt
        damp = m.dof_damping * v * v * dt
        W["damp_slide"] += float(np.sum(damp[slide]))
        W["damp_hinge"] += float(np.sum(damp[hinge]))
        W["damp_actuated"] += float(np.sum(damp[act_d]))
        if d.nefc == 0:
            continue
        J = d.efc_J.reshape(d.nefc, m.nv)
        P = d.efc_force * (J @ v)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.efc_address < 0:
                continue
            pn, pt = contact_work(d.efc_force, J, c.efc_address, int(c.dim), v)
            if c.geom1 in floor or c.geom2 in floor:
                W["touchdown"] -= pn * dt
                W["slip"] -= pt * dt
            else:
                W["contact_other"] -= (pn + pt) * dt
        W["limits"] -= float(np.sum(P[np.isin(d.efc_type, c_lim)])) * dt
        W["friction_loss"] -= float(np.sum(P[np.isin(d.efc_type, c_fric)])) * dt
    W["d_energy"] = energy(n1 - 1) - e0
    losses = sum(W[k] for k in PARTS if k not in ("motors", "d_energy", "residual"))
    W["residual"] = W["motors"] - losses - W["d_energy"]
    return W


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="rhex_energy_budget", description=__doc__.split("\n\n")[0])
    ap.add_argument("spec")
    ap.add_argument("--vary", default="clock.omega", help="the axis whose values are recorded (default clock.omega)")
    ap.add_argument("--n", type=int, default=4, help="rollouts per value (default 4)")
    ap.add_argument("--dissipation", action="store_true",
                    help="also where the motors' net work goes, each tick replayed in the C engine")
    a = ap.parse_args(argv)
    from gaitjax.errors import UserError
    from gaitjax.registry import REGISTRY, get_evaluator
    from gaitjax.rollout import rollout_keys
    from gaitjax.sweep.spec import load_spec

    try:
        spec = load_spec(a.spec, REGISTRY)
        axis = next((ax for ax in spec.axes if ax.param == a.vary), None)
        if axis is None:
            raise UserError(f"{a.spec}: no axis {a.vary!r} (axes: {', '.join(ax.param for ax in spec.axes)})")
        if a.n < 1:
            raise UserError(f"--n must be at least 1, got {a.n}")
        if spec.settle <= 0:
            raise UserError(f"{a.spec}: the budget needs a settle of at least one tick (settle = {spec.settle:g})")
    except UserError as e:
        print(f"rhex_energy_budget: error: {e}", file=sys.stderr)
        return 2
    ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
    robot = ev.robot
    fixed = dict(spec.fixed)
    for ax in spec.axes:
        if ax.param != a.vary:
            fixed.setdefault(ax.param, ax.values[0])
    rows = [dict(fixed, **{a.vary: v}) for v in axis.values for _ in range(a.n)]
    out, tr = ev.record(ev.row_params(rows), rollout_keys(spec.seed, range(len(rows))))
    m = robot.mj_model
    mass = float(np.sum(m.body_mass))
    dt = float(ev.dt)
    win = slice(ev.n_settle, ev.n_steps)
    prev = slice(ev.n_settle - 1, ev.n_steps - 1)  # the settle is at least one tick
    t_win = (ev.n_steps - ev.n_settle) * dt
    hips = np.asarray(robot.act_qvel)
    mot = robot.motor
    print(f"{spec.name}: {a.vary} x {a.n} rollouts of {spec.duration:g} s (window {t_win:g} s), mass {mass:.2f} kg, "
          f"k_t {mot.k_t:g} N m/A, R {mot.resistance:g} ohm, regen {mot.regen}, electronics {robot.p_electronics:g} W; "
          f"powers in W over the window, means over the rollouts that did not fail")
    head = ["value", "failed", "speed", "P+ mech", "P- mech", "copper", "P_elec clipped", "P_elec unclipped",
            "f_e clipped [range]", "f_e metric", "f_e regen [range]"]
    print(" | ".join(head))
    for k, v in enumerate(axis.values):
        idx = range(k * a.n, (k + 1) * a.n)
        parts, fc, fu, fm, sp, nf = [], [], [], [], [], 0
        for i in idx:
            if out["failed"][i]:
                nf += 1
                continue
            # each tick's torque against the hip speeds it was computed from (the frame before it),
            # as the rollout's own energy metric pairs them
            e = energy_parts(tr["torque"][i, win], tr["qvel"][i, prev][:, hips], mot.k_t, mot.resistance, dt)
            d = float(out["distance"][i])
            parts.append(e)
            fc.append(f_e(e["clipped"], robot.p_electronics, t_win, mass, d))
            fu.append(f_e(e["unclipped"], robot.p_electronics, t_win, mass, d))
            fm.append(float(out["f_e"][i]))
            sp.append(float(out["speed"][i]))
        if not parts:
            print(f"{v:g} | {nf}/{a.n} | - | - | - | - | - | - | - | - | -")
            continue
        P = {key: np.mean([p[key] for p in parts]) / t_win for key in parts[0]}
        print(f"{v:g} | {nf}/{a.n} | {np.mean(sp):.3f} | {P['positive']:.1f} | {P['negative']:.1f} | {P['copper']:.1f} | "
              f"{P['clipped']:.1f} | {P['unclipped']:.1f} | {np.mean(fc):.3f} [{min(fc):.3f}, {max(fc):.3f}] | "
              f"{np.mean(fm):.3f} | {np.mean(fu):.3f} [{min(fu):.3f}, {max(fu):.3f}]")
    if a.dissipation:
        print_dissipation(ev, axis, a, rows, out, tr, mass)
    return 0


def print_dissipation(ev, axis, a, rows, out, tr, mass: float) -> None:
    """The --dissipation table: per value of the axis, each part of :data:`PARTS` per newton of
    weight and metre travelled (means over the rollouts that did not fail, the range of the
    residual), then each part's difference from the first value's."""
    print(f"\nwhere the motors' net work goes, per newton of weight and metre travelled (work / (m g d)), "
          f"each tick replayed in the C engine; losses positive")
    print(" | ".join(["value", "n"] + list(PARTS)))
    means = []
    for k, v in enumerate(axis.values):
        per = []
        for i in range(k * a.n, (k + 1) * a.n):
            if out["failed"][i]:
                continue
            W = dissipation(ev, ev.row_params([rows[i]]), tr["qpos"][i], tr["qvel"][i], tr["ctrl"][i])
            per.append({p: W[p] / (mass * G * float(out["distance"][i])) for p in PARTS})
        if not per:
            means.append(None)
            print(f"{v:g} | 0 | " + " | ".join("-" for _ in PARTS))
            continue
        mu = {p: float(np.mean([q[p] for q in per])) for p in PARTS}
        means.append(mu)
        res = [q["residual"] for q in per]
        print(f"{v:g} | {len(per)} | " + " | ".join(f"{mu[p]:.3f}" for p in PARTS)
              + f"  (residual {min(res):.3f} to {max(res):.3f})")
    if means and means[0] is not None:
        for k, v in enumerate(axis.values[1:], 1):
            if means[k] is None:
                continue
            print(f"{v:g} minus {axis.values[0]:g} | " + " | ".join(
                f"{p} {means[k][p] - means[0][p]:+.3f}" for p in PARTS))


if __name__ == "__main__":
    sys.exit(main())
