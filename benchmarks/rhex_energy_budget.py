"""Where a RHex gait's energy goes, and what regeneration would give back (gaitjax/studies/RHEX.md,
"Does the missing regeneration cost the run?").

    python benchmarks/rhex_energy_budget.py SPEC [--vary clock.omega] [--n 4]

Each value of the ``--vary`` axis of SPEC (every other axis at its first value, SPEC's [fixed]
as given) is recorded ``--n`` times (the spec's seed, one noise key per rollout). Per rollout, over
the window after the settle and from the recorded motor torques tau of every tick and the hip
speeds omega they were computed from: the motors' positive and negative mechanical work (tau omega split by sign), their copper
loss R (tau / k_t)^2, the electrical energy as the metrics count it (each motor's tau omega +
R (tau / k_t)^2 clipped at zero when the robot's motors do not regenerate) and unclipped (ideal
regeneration), and f_e (RHex eq. (5), the electronics' constant power added) both ways. The
clipped f_e is checked against the rollout's own ``f_e`` metric. Printed: a row per value, the
means over its rollouts (and the range of f_e)."""

from __future__ import annotations

import argparse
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="rhex_energy_budget", description=__doc__.split("\n\n")[0])
    ap.add_argument("spec")
    ap.add_argument("--vary", default="clock.omega", help="the axis whose values are recorded (default clock.omega)")
    ap.add_argument("--n", type=int, default=4, help="rollouts per value (default 4)")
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
