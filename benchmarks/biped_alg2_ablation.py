"""Which part of algorithm 2 makes the selector fall on course I (gaitjax/studies/BIPED.md).

    python benchmarks/biped_alg2_ablation.py [TRIALS] [--set NAME=VALUE ...]
    python benchmarks/biped_alg2_ablation.py --record TRIAL [TRIAL ...] [--set NAME=VALUE ...]

runs course I's "sbg-alg2" trials of `gaitjax study biped` (their draws and keys, seed 0;
TRIALS of them, default 20) once per variant, each variant changing one part of algorithm 2
with everything else (draw, key, course) the same:

- ``alg2``: algorithm 2 whole (the C2 spline of eq. (13) and the Fig. 4 stabiliser);
- ``spline alone``: the stabiliser off (``sbg.stabiliser = 0``);
- ``no start acceleration``: the spline starts at zero acceleration instead of the old gait's
  (``sbg.spline_a0 = 0``);
- ``no end acceleration``: the spline ends at zero acceleration instead of the new gait's
  (``sbg.spline_a1 = 0``);
- ``neither acceleration``: both (a C1 spline of three segments, matching what algorithm 1's
  cubic matches);
- ``alg1``: algorithm 1's cubic (``sbg.transition = 1``).

and prints per variant the successes with their Clopper-Pearson 95 % interval, the falls, and
Fisher's exact p of its success rate against ``alg2``'s. About 2 minutes on 2 CPU cores.
``--set NAME=VALUE`` (repeatable) sets a parameter in every variant, e.g. the servo's gains
(``--set servo.kp=240 --set servo.kd=2``) or the transition period (``--set sbg.t_tr=0.6``).
``--course II`` runs course II's trials instead; ``--seeds 1,2`` the draws of those study seeds
(20 a seed; default 0, the study's own); ``--variants "alg2,alg2 0.60 s,alg1"`` a subset (the
first the reference of the Fisher p; ``alg2 0.60 s`` is algorithm 2 with a 0.60 s transition).
``--record-entry TRIAL ... [--course C --seeds S --variants ...]`` records those draws and
prints, per variant, the state at the end of its first transition into the pendulum gait
(reference and measured CoM, their velocities, the torso's pitch there and at the fall), and
over that transition the fraction of ticks with a joint at its torque limit, the largest
joint tracking error and each sole's lift, edge tilt and travel.
Each variant's line also counts its falls on the course's first surface (the torso's progress
below the surface change, ``course.x_switch``) with Fisher's p against the first variant's.

``--record TRIAL ...`` records those draws with every variant (plus ``C1 spline alone``: the
stabiliser off and neither acceleration matched) and prints per run every gait change as
[time, from, to] (0 static, 1 multi-phase, 2 pendulum, 3 defensive fall, 4 stopped: the
commanded steps walked), the torso's x where it fell, and for its first multi-phase -> static
transition: the reference CoM's sagittal acceleration range and lateral and vertical largest
acceleration over the transition, the fraction of its ticks with a joint at the torque limit,
the reference's cart-table ZMP (x - z x'' / g) margins to the heel and toe edges of the box
over both soles (m, negative: outside), and at the transition's end the measured CoM's x
minus the reference's, the torso's pitch (deg, nose down positive), its forward velocity
against the reference's and the sagittal angular momentum; then, over the 0.8 s after the
change, the measured ZMP's largest heel-ward deviation and the fraction of ticks within 5 mm of
the sole's edge. About 3 minutes.
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

VARIANTS = {
    "alg2": {},
    "spline alone": {"sbg.stabiliser": 0.0},
    "no start acceleration": {"sbg.spline_a0": 0.0},
    "no end acceleration": {"sbg.spline_a1": 0.0},
    "neither acceleration": {"sbg.spline_a0": 0.0, "sbg.spline_a1": 0.0},
    "alg1": {"sbg.transition": 1.0},
}
#: more variants, named with --variants: algorithm 2 given the 0.60 s transition (its spline's
#: accelerations x (0.4 / 0.6)^2)
EXTRA = {"alg2 0.60 s": {"sbg.t_tr": 0.6}}
ALL_VARIANTS = {**VARIANTS, **EXTRA}


HALF_SOLE = 0.040  #: m, the sole's half length
EDGE = HALF_SOLE - 0.005


def _pitch_deg(quat):
    """Pitch (deg) about the world y axis of unit quaternions (..., 4) (w, x, y, z)."""
    w, x, y, z = (quat[..., i] for i in range(4))
    return np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)))


TORQUE_LIMIT = 3.0  #: N m, the biped's servo limit (gaitjax/robots/biped.py)


def _split_sets(argv):
    """(the arguments without ``--set NAME=VALUE`` pairs, {NAME: float(VALUE)})."""
    rest, sets, it = [], {}, iter(argv)
    for a in it:
        if a == "--set":
            name, _, value = next(it).partition("=")
            sets[name] = float(value)
        else:
            rest.append(a)
    return rest, sets


def record(trials, sets):
    from gaitjax.studies import biped as B

    seed = 0
    variants = {**VARIANTS, "C1 spline alone": {"sbg.stabiliser": 0.0, "sbg.spline_a0": 0.0,
                                                 "sbg.spline_a1": 0.0}}
    ev = B.evaluator(B.DURATION)
    rows, labels = B.course_rows(20, seed)
    cells, reps = B.replicate_index(labels)
    for trial in trials:
        i = [k for k, lab in enumerate(labels) if lab == ("I", "sbg-alg2")][trial]
        print(json.dumps({"trial": trial}))
        _record_one(ev, variants, {**rows[i], **sets}, cells[i], reps[i], seed)
    return 0


def _soles(m, qpos):
    """Each sole over the frames ``qpos`` (T, nq) (the C engine's kinematics; the floor level at
    z = 0): the largest lift of its lowest contact ball (mm; a sole off the floor), the largest
    height of its heel balls over its toe balls and of its toes over its heels (mm; a sole on an
    edge), and the largest horizontal travel of its centre from the first frame (mm; a slip or a
    step)."""
    import mujoco

    d = mujoco.MjData(m)
    sides = ("L", "R")
    balls = [[m.geom(f"{side}_{k}").id for k in ("toe_in", "toe_out", "heel_in", "heel_out")] for side in sides]
    centres = [m.site(f"{side}_sole_centre").id for side in sides]
    z, c = [], []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        z.append([d.geom_xpos[g, 2] - m.geom_size[g, 0] for g in balls])  # (2, 4)
        c.append(d.site_xpos[centres, :2].copy())  # (2, 2)
    z, c = 1e3 * np.asarray(z), 1e3 * np.asarray(c)  # (T, 2, 4), (T, 2, 2)
    heel_up = z[..., 2:].mean(-1) - z[..., :2].mean(-1)  # (T, 2)
    travel = np.linalg.norm(c - c[0], axis=-1)
    return {f"{side}_sole_mm": {"lift": round(float(z[:, i].min(-1).max()), 1),
                                "heel_over_toe": round(float(heel_up[:, i].max()), 1),
                                "toe_over_heel": round(float((-heel_up[:, i]).max()), 1),
                                "travel": round(float(travel[:, i].max()), 1)}
            for i, side in enumerate(sides)}


def record_entry(trials, sets, course, seed, names):
    """Each variant on draws ``trials`` of ``course`` (study seed ``seed``), recorded: at the
    end of its first transition into the pendulum gait, the reference CoM and its velocity
    against the measured CoM and the torso's velocity, and how the walk ends."""
    from gaitjax.rollout import replicate_keys
    from gaitjax.studies import biped as B

    variants = {n: ALL_VARIANTS[n] for n in names}
    ev = B.evaluator(B.DURATION)
    t_tr0 = float(ev.param_set.defaults()["sbg.t_tr"])
    rows, labels = B.course_rows(20, seed)
    cells, reps = B.replicate_index(labels)
    dt = float(ev.time[1] - ev.time[0])
    course_trials = [k for k, lab in enumerate(labels) if lab == (course, "sbg-alg2")]
    for trial in trials:
        i = course_trials[trial]
        runs = [{**rows[i], **sets, **ch} for ch in variants.values()]
        n = len(runs)
        out, tr = ev.record(B.row_params(ev, runs), replicate_keys(B.course_seed(seed), np.repeat(cells[i], n),
                                                                   np.repeat(reps[i], n)))
        gs = tr.pop("gait_state")
        g, com, vel = np.asarray(gs.g), np.asarray(gs.com), np.asarray(gs.vel)
        mcom, qpos, qvel = np.asarray(tr["com"]), np.asarray(tr["qpos"]), np.asarray(tr["qvel"])
        torque, q_des = np.asarray(tr["torque"]), np.asarray(tr["q_des"])
        q_act = qpos[..., np.asarray(ev.robot.act_qpos)]
        for j, name in enumerate(variants):
            into = np.nonzero((g[j][:-1] != 2) & (g[j][1:] == 2))[0]
            row = {"course": course, "seed": seed, "trial": trial, "variant": name, "fell": bool(out["fell"][j]),
                   "time_upright": round(float(out["time_upright"][j]), 2)}
            if into.size:
                a = int(into[0]) + 1
                b = min(len(ev.time) - 1, a + int(round(float(runs[j].get("sbg.t_tr", t_tr0)) / dt)))
                end = int(min(len(ev.time) - 1, float(out["time_upright"][j]) / dt - 1))
                row |= {"entry_t": round(float(ev.time[a]), 3), "end_t": round(float(ev.time[b]), 3),
                        "ref_com_xyz_mm": [round(1e3 * float(x), 1) for x in com[j, b]],
                        "meas_com_xyz_mm": [round(1e3 * float(x), 1) for x in mcom[j, b]],
                        "ref_vel_xyz_mm_s": [round(1e3 * float(x), 1) for x in vel[j, b]],
                        "torso_vel_xyz_mm_s": [round(1e3 * float(x), 1) for x in qvel[j, b, :3]],
                        "pitch_deg_at_end_and_fall": [round(float(_pitch_deg(qpos[j, b, 3:7])), 1),
                                                      round(float(_pitch_deg(qpos[j, end, 3:7])), 1)],
                        # over the transition: ticks with a joint at its torque limit, and the
                        # largest joint tracking error (target less measured angle)
                        "saturated_ticks": round(float(np.mean(np.any(
                            np.abs(torque[j, a:b]) >= 0.98 * TORQUE_LIMIT, axis=-1))), 3),
                        "tracking_err_max_deg": round(float(np.degrees(np.abs(q_des[j, a:b] - q_act[j, a:b]).max())), 2)}
                row |= _soles(ev.robot.mj_model, qpos[j, a:b + 1])
            print(json.dumps(row))
    return 0


def _record_one(ev, variants, base, cell, rep, seed):
    from gaitjax.rollout import replicate_keys
    from gaitjax.studies import biped as B

    runs = [{**base, **ch} for ch in variants.values()]
    n = len(runs)
    out, tr = ev.record(B.row_params(ev, runs), replicate_keys(B.course_seed(seed), np.repeat(cell, n), np.repeat(rep, n)))
    gs = tr.pop("gait_state")
    dt = float(ev.time[1] - ev.time[0])
    t_tr = float(base.get("sbg.t_tr", ev.param_set.defaults()["sbg.t_tr"]))
    g, com, acc = np.asarray(gs.g), np.asarray(gs.com), np.asarray(gs.acc)
    rear, stance = np.asarray(gs.rear), np.asarray(gs.stance)
    qpos, qvel = np.asarray(tr["qpos"]), np.asarray(tr["qvel"])
    zdev = np.asarray(tr["zmp_dev"])
    angmom = np.asarray(tr["angmom"])
    torque, mcom = np.asarray(tr["torque"]), np.asarray(tr["com"])
    for j, name in enumerate(variants):
        ch = [c + 1 for c in np.nonzero((g[j][:-1] == 1) & (g[j][1:] == 0))[0]]
        changes = [[round(float(ev.time[c + 1]), 3), int(g[j][c]), int(g[j][c + 1])]
                   for c in np.nonzero(np.diff(g[j]) != 0)[0]]
        row = {"variant": name, "fell": bool(out["fell"][j]), "time_upright": round(float(out["time_upright"][j]), 2),
               "changes_t_from_to": changes, "x_at_fall_m": round(float(qpos[j, min(len(ev.time) - 1, int(
                   float(out["time_upright"][j]) / dt) - 1), 0]), 3)}
        if ch:
            a = ch[0]
            b = a + int(round(t_tr / dt))
            w = slice(a, b)
            p_ref = com[j, w, 0] - com[j, w, 2] / 9.81 * acc[j, w, 0]
            lo = np.minimum(rear[j, w, 0], stance[j, w, 0]) - HALF_SOLE
            hi = np.maximum(rear[j, w, 0], stance[j, w, 0]) + HALF_SOLE
            post = slice(a, min(len(ev.time), a + int(0.8 / dt)))
            row |= {"change_t": round(float(ev.time[a]), 3),
                    "ref_acc_x_min_max": [round(float(acc[j, w, 0].min()), 3), round(float(acc[j, w, 0].max()), 3)],
                    "ref_acc_yz_absmax": [round(float(np.abs(acc[j, w, k]).max()), 3) for k in (1, 2)],
                    "saturated_ticks": round(float(np.mean(np.any(np.abs(torque[j, w]) >= 0.98 * TORQUE_LIMIT,
                                                                  axis=-1))), 3),
                    "end_com_x_minus_ref_m": round(float(mcom[j, b, 0] - com[j, b, 0]), 4),
                    "ref_zmp_heel_margin_min_m": round(float(np.min(p_ref - lo)), 4),
                    "ref_zmp_toe_margin_min_m": round(float(np.min(hi - p_ref)), 4),
                    "end_pitch_deg": round(float(_pitch_deg(qpos[j, b, 3:7])), 2),
                    "end_vx_measured_ref": [round(float(qvel[j, b, 0]), 4), round(float(gs.vel[j, b, 0]), 4)],
                    "end_angmom": round(float(angmom[j, b]), 5),
                    "post_min_zmp_dev_x_m": round(float(zdev[j, post, 0].min()), 4),
                    "post_ticks_near_edge": round(float(np.mean(np.abs(zdev[j, post, 0]) > EDGE)), 3)}
        print(json.dumps(row))


def _option(argv, name, default):
    """(argv without ``name VALUE``, VALUE or default)."""
    if name in argv:
        i = argv.index(name)
        return argv[:i] + argv[i + 2:], argv[i + 1]
    return argv, default


def main(argv):
    argv, sets = _split_sets(argv)
    argv, course = _option(argv, "--course", "I")
    argv, seeds = _option(argv, "--seeds", "0")
    argv, names = _option(argv, "--variants", None)
    from gaitjax.studies import biped as B

    entry = argv[:1] == ["--record-entry"]
    default = ["alg2", "neither acceleration", "alg1"] if entry else list(VARIANTS)
    names = [n.strip() for n in names.split(",")] if names else default
    bad = [n for n in names if n not in ALL_VARIANTS]
    if bad or course not in B.COURSES:
        print(f"biped_alg2_ablation: error: unknown variant {bad[0]!r} (valid: {', '.join(ALL_VARIANTS)})" if bad
              else f"biped_alg2_ablation: error: unknown course {course!r} (valid: {', '.join(B.COURSES)})",
              file=sys.stderr)
        return 2
    if sets:
        print(json.dumps({"set in every variant": sets}))
    if argv[:1] == ["--record"]:
        return record([int(a) for a in argv[1:]] or [2], sets)
    if entry:
        return record_entry([int(a) for a in argv[1:]] or [0], sets, course, int(seeds.split(",")[0]), names)
    from gaitjax.stats import fisher_exact_p
    from gaitjax.studies.intervals import binomial_interval

    variants = {n: ALL_VARIANTS[n] for n in names}
    trials = int(argv[0]) if argv else 20
    x_switch = float(B.COURSES[course]["course.x_switch"])
    ev = B.evaluator(B.DURATION)
    succ, fell, first, up = [], [], [], []
    for seed in (int(x) for x in seeds.split(",")):
        rows, labels = B.course_rows(20, seed)
        cells, reps = B.replicate_index(labels)
        want = [i for i, lab in enumerate(labels) if lab == (course, "sbg-alg2")][:trials]
        sub, c, r = [], [], []
        for change in variants.values():
            sub += [{**rows[i], **sets, **change} for i in want]
            c += [cells[i] for i in want]
            r += [reps[i] for i in want]
        res = B.run_rows(ev, sub, B.course_seed(seed), cells=np.asarray(c), replicates=np.asarray(r))
        shape = (len(variants), len(want))
        succ.append(np.asarray(res["success"]).reshape(shape) > 0)
        fell.append(np.asarray(res["fell"]).reshape(shape) > 0)
        first.append(fell[-1] & (np.asarray(res["walk_distance"]).reshape(shape) < x_switch))
        up.append(np.asarray(res["time_upright"]).reshape(shape))
    succ, fell, first, up = (np.concatenate(a, axis=1) for a in (succ, fell, first, up))
    n = succ.shape[1]
    base, base_first = int(succ[0].sum()), int(first[0].sum())
    for j, name in enumerate(variants):
        k = int(succ[j].sum())
        lo, hi = binomial_interval(k, n)
        print(json.dumps({"variant": name, "course": course, "seeds": seeds, "success": k, "trials": n,
                          "ci95": [round(float(lo), 3), round(float(hi), 3)], "fell": int(fell[j].sum()),
                          "fell_on_first_surface": int(first[j].sum()),
                          "failed_trials": [int(i) for i in np.nonzero(~succ[j])[0]],
                          "fall_times_s": [round(float(x), 2) for x in up[j][~succ[j]]],
                          "fisher_p_vs_first": float(fisher_exact_p(k, n, base, n)),
                          "fisher_p_first_surface_falls_vs_first": float(
                              fisher_exact_p(int(first[j].sum()), n, base_first, n))}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
