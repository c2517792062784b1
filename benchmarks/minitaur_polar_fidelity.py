"""Where the polar Minitaur's survival parts from the five-bar's (gaitjax/studies/MINITAUR.md).

    python benchmarks/minitaur_polar_fidelity.py [--save OUT.npz] [--reuse IN.npz]
        [--polar-model FILE.xml] [--polar-inertia I] [FALL_HEIGHT ...]

records every rollout of the CPU-sized fidelity pair (`sweeps/minitaur_fidelity_cpu.toml` and
`sweeps/minitaur_polar_fidelity_cpu.toml`: the same grid, keys and values; 1024 rollouts of 5 s
each, chunks of 64) and keeps, per rollout, its lowest torso height, whether it tilted past the
fall rule's 60 degrees, and its shortest leg extension (the polar slide's r; the five-bar's foot
distance from the motor axis, from its motor angles by (K1)-(K2)). From these it applies the
rollout's fall rule (torso below the fall height, or the tilt) at each FALL_HEIGHT (m; default
0.10, the robot's own, and 0.095) and prints, per fall height, the cells whose survival agrees
(Fisher's exact p >= 0.05, as `gaitjax compare`) and, for the cells that disagree at 0.10 m,
both models' survival, lowest torso heights and shortest extensions. A rollout that diverged
counts as failed in both. Then the fold: how the cells where the five-bar's legs reach their
folded extension R_MIN (the five-bar's singular configuration, which the polar leg meets as its
slide's lower limit) agree, against the others, and how many five-bar rollouts pass through the
fold (a half-spread psi = (theta1 - theta2) / 2 above pi: the chain turned inside out) among
those that fail and those that survive. ``--save`` keeps the per-rollout arrays; ``--reuse``
takes the five-bar's from such a file instead of running them again; ``--polar-model`` runs the
polar side on a variant of models/minitaur_polar.xml (a probe of one of its settings, e.g. the
slide limit's solreflimit), ``--polar-inertia`` with another motor-side inertia of (K6) (kg m^2,
the robot's ``motor_side_inertia``; with a model that lumps the links otherwise). About 8
minutes on 2 CPU cores (3 with --reuse).
"""
import json
import os
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)

SPECS = {"five-bar": "sweeps/minitaur_fidelity_cpu.toml", "polar": "sweeps/minitaur_polar_fidelity_cpu.toml"}
CHUNK = 64
KEYS = ("z_min", "tilted", "r_min", "diverged", "psi_max")
FOLD_TOL = 0.0005  #: m: a five-bar leg within this of R_MIN has reached its fold


def lowest(spec_path, model=None, inertia=None):
    """Per rollout (n_runs,): lowest torso height (m), tilted past the fall tilt (bool),
    shortest leg extension (m), diverged (bool); and the spec."""
    import jax.numpy as jnp

    from gaitjax.metrics import up_z
    from gaitjax.registry import REGISTRY, get_evaluator
    from gaitjax.robots.minitaur import foot_fk
    from gaitjax.sweep.grid import run_keys, run_params
    from gaitjax.sweep.spec import load_spec

    spec = load_spec(os.path.join(ROOT, spec_path), REGISTRY)
    ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
    robot = ev.robot
    if model or inertia:
        import dataclasses

        from gaitjax.gaits import get_gait
        from gaitjax.rollout import Evaluator

        if model:
            robot = dataclasses.replace(robot, xml=os.path.abspath(model))
        if inertia:
            robot = dataclasses.replace(robot, motor_side_inertia=float(inertia))
        ev = Evaluator(robot, get_gait(spec.gait, robot), spec.duration, spec.settle)
    flat, keys = run_params(spec), run_keys(spec)
    cos_tilt = np.cos(robot.fall_tilt)
    z_min, tilted, r_min, bad, psi_max = [], [], [], [], []
    act = np.asarray(robot.act_qpos)
    for a in range(0, spec.n_runs, CHUNK):
        sl = slice(a, a + CHUNK)
        out, tr = ev.record({k: v[sl] for k, v in flat.items()}, keys[sl])
        q = np.asarray(tr["qpos"])
        z = q[:, :, 2]
        uz = up_z(np.moveaxis(q[:, :, 3:7], -1, 0))
        legs = q[:, :, act]
        if spec.robot == "minitaur_polar":
            r = legs[:, :, 1::2]
            psi_max.append(np.full(r.shape[0], np.nan))
        else:
            psi = np.abs(0.5 * (legs[:, :, 0::2] - legs[:, :, 1::2]))
            psi_max.append(np.nanmax(psi.reshape(psi.shape[0], -1), axis=1))
            x, zf = foot_fk(jnp.asarray(legs[:, :, 0::2]), jnp.asarray(legs[:, :, 1::2]))
            r = np.hypot(np.asarray(x), np.asarray(zf))
        z_min.append(np.nanmin(z, axis=1))
        tilted.append(np.any(uz < cos_tilt, axis=1))
        r_min.append(np.nanmin(r.reshape(r.shape[0], -1), axis=1))
        bad.append(np.asarray(out["diverged"]) > 0)
        print(f"  {spec_path}: {a + CHUNK}/{spec.n_runs}", flush=True)
    return tuple(np.concatenate(x) for x in (z_min, tilted, r_min, bad, psi_max)), spec


def main(argv):
    from gaitjax.stats import fisher_exact_p
    from gaitjax.sweep.grid import point

    opts = {}
    while argv[:1] and argv[0] in ("--save", "--reuse", "--polar-model", "--polar-inertia"):
        opts[argv[0]], argv = argv[1], argv[2:]
    heights = [float(x) for x in argv] or [0.10, 0.095]
    save, reuse = opts.get("--save"), opts.get("--reuse")
    res = {}
    if reuse:
        from gaitjax.registry import REGISTRY
        from gaitjax.sweep.spec import load_spec

        f = np.load(reuse)
        res["five-bar"] = (tuple(f[f"five-bar_{k}"] for k in KEYS),
                           load_spec(os.path.join(ROOT, SPECS["five-bar"]), REGISTRY))
    else:
        res["five-bar"] = lowest(SPECS["five-bar"])
    res["polar"] = lowest(SPECS["polar"], opts.get("--polar-model"), opts.get("--polar-inertia"))
    rp = res["polar"][0][2]
    print(json.dumps({"polar_rollouts_below_slide_limit_0.102": int((rp < 0.102).sum()),
                      "below_five_bar_fold_0.100": int((rp < 0.100).sum()), "shortest_m": round(float(rp.min()), 4)}))
    if save:
        np.savez(save, **{f"{name}_{k}": v for name, (arrs, _) in res.items()
                          for k, v in zip(KEYS, arrs)})
    spec = res["five-bar"][1]
    n = spec.n_replicates
    cells = spec.n_runs // n

    def survival(name, h):
        (z, tilt, _, bad, _), _ = res[name]
        ok = ~((z < h) | tilt | bad)
        return ok.reshape(cells, n).sum(axis=1)

    for h in heights:
        a, b = survival("five-bar", h), survival("polar", h)
        agree = sum(fisher_exact_p(int(x), n, int(y), n) >= 0.05 for x, y in zip(a, b))
        print(json.dumps({"fall_height_m": h, "cells": cells, "survival_agrees": int(agree),
                          "percent": round(100.0 * agree / cells, 1),
                          "survivors_five_bar_polar": [int(a.sum()), int(b.sum())]}))
    a, b = survival("five-bar", 0.10), survival("polar", 0.10)
    for c in range(cells):
        if fisher_exact_p(int(a[c]), n, int(b[c]), n) < 0.05:
            row = {"cell": {k: (round(v, 3) if isinstance(v, float) else v) for k, v in point(spec, c).items()},
                   "survivors_five_bar_polar": [int(a[c]), int(b[c])]}
            for name in SPECS:
                (z, tilt, r, _, _), _ = res[name]
                s = slice(c * n, (c + 1) * n)
                row[name] = {"z_min_m": [round(float(np.min(z[s])), 4), round(float(np.max(z[s])), 4)],
                             "tilted": int(tilt[s].sum()),
                             "r_min_m": [round(float(np.min(r[s])), 4), round(float(np.max(r[s])), 4)]}
            print(json.dumps(row))
    from gaitjax.robots.minitaur import R_MIN

    (z, tilt, r, bad, psi), _ = res["five-bar"]
    fold = (r <= R_MIN + FOLD_TOL).reshape(cells, n).any(axis=1)
    dis = np.array([fisher_exact_p(int(x), n, int(y), n) < 0.05 for x, y in zip(a, b)])
    failed = (z < 0.10) | tilt | bad
    through = psi > np.pi
    print(json.dumps({"fold_tolerance_m": FOLD_TOL,
                      "cells_five_bar_reaches_fold": int(fold.sum()),
                      "of_them_disagree": int((fold & dis).sum()),
                      "cells_not_reaching_fold": int((~fold).sum()),
                      "of_those_disagree": int((~fold & dis).sum()),
                      "five_bar_rollouts_through_fold_failed_survived": [int((through & failed).sum()),
                                                                         int((through & ~failed).sum())],
                      "five_bar_rollouts_failed_survived": [int(failed.sum()), int((~failed).sum())]}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
