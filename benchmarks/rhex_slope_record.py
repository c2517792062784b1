"""How RHex's hand-made climbing gait falls on a slope: the rule of gaitjax/studies/RHEX.md ("How
the climb falls").

    python benchmarks/rhex_climb_fall.py [--angles 12.5,20] [--n 16] [--spec sweeps/rhex_climb_limit_cpu.toml]

The gait is the spec's ``[fixed]`` values (its first friction and kp: the shipped 0.9 and 15),
recorded at each angle for ``--n`` rollouts of the spec's duration (keys ``rollout_keys(seed, i)``,
the spec's seed; one compile for all rows). Every recorded frame is put back into the C engine's
``MjData`` (``mj_forward``) for its contacts, and gives:

- the pitch of the chassis relative to the slope, nose up positive (the floor is level and the
  gravity tilted, ``terrain.climb``; uphill is +x);
- the **support margin**: the uphill distance from the rearmost leg contact to the centre of mass
  projected along the tilted gravity onto the floor, x_c - z_c tan(a) - min(x of the contacts)
  (negative: the mass lies behind every foot; no contact: undefined, skipped).

Per angle the script prints each rollout's fall time, its pitch and roll at the fall, the margin's
minimum over the last 0.25 s before it (``--window``), and the rule's verdict; for rollouts that
do not fall, the margin's median and 5th percentile over the window after the settle. Exit
status 2 on bad input.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from gaitjax.errors import UserError  # noqa: E402


def chassis_pitch_roll(quat: np.ndarray) -> tuple[float, float]:
    """(pitch, roll) in rad of a body with orientation ``quat`` (w, x, y, z): pitch nose up
    positive (the body's x axis above the floor), roll left side up positive."""
    import mujoco

    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, float))
    R = R.reshape(3, 3)
    return float(math.asin(np.clip(R[2, 0], -1, 1))), float(math.asin(np.clip(-R[2, 1], -1, 1)))


def support_margin(m, d, body: int, floor_geoms: set, angle: float) -> float:
    """Uphill distance (m) from the rearmost contact with the floor to the centre of mass of the
    subtree of ``body``, projected along gravity tilted by ``angle`` (rad, uphill +x); nan with
    no contact."""
    xs = []
    for i in range(d.ncon):
        c = d.contact[i]
        if c.geom1 in floor_geoms or c.geom2 in floor_geoms:
            xs.append(float(c.pos[0]))
    if not xs:
        return math.nan
    com = d.subtree_com[body]
    return float(com[0] - com[2] * math.tan(angle) - min(xs))


def record_angles(spec_path: str, angles_deg: list[float], n: int):
    from gaitjax.registry import REGISTRY, get_evaluator
    from gaitjax.rollout import rollout_keys
    from gaitjax.sweep.spec import load_spec

    spec = load_spec(spec_path, REGISTRY)
    ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
    fixed = dict(spec.fixed)
    for ax in spec.axes:  # the first value of any axis the study varies (the shipped values)
        if ax.param != "terrain.climb":
            fixed.setdefault(ax.param, ax.values[0])
    rows = []
    for a in angles_deg:
        rows += [dict(fixed, **{"terrain.climb": math.radians(a)})] * n
    names = sorted({k for r in rows for k in r})
    defaults = ev.param_set.fill({}, ev.dtype)
    flat = {k: np.array([r.get(k, defaults[k]) for r in rows], ev.dtype) for k in names}
    out, tr = ev.record(flat, rollout_keys(spec.seed, range(len(rows))))
    return spec, ev, out, tr


def analyse(spec, ev, out, tr, angles_deg, n, window=0.25):
    import mujoco

    m = ev.robot.mj_model
    d = mujoco.MjData(m)
    body = 1  # the chassis, the tree's root
    floor = {i for i in range(m.ngeom) if m.geom_bodyid[i] == 0}
    t = ev.time
    settle = float(spec.settle)
    res = []
    for k, a in enumerate(angles_deg):
        ang = math.radians(a)
        rows = []
        for j in range(n):
            i = k * n + j
            tu = float(out["time_upright"][i])
            fell = bool(out["fell"][i])
            if fell:
                sel = np.flatnonzero((t > tu - window - 1e-9) & (t <= tu + 1e-9))
            else:
                sel = np.flatnonzero(t > settle)[::5]
            marg, pitch, roll = [], [], []
            for f in sel:
                d.qpos[:] = tr["qpos"][i, f]
                d.qvel[:] = tr["qvel"][i, f]
                mujoco.mj_forward(m, d)
                marg.append(support_margin(m, d, body, floor, ang))
                p, r = chassis_pitch_roll(d.qpos[3:7])
                pitch.append(p)
                roll.append(r)
            marg = np.array(marg)
            row = {"fell": fell, "t_fall": tu if fell else None}
            if fell:
                row.update(pitch=math.degrees(pitch[-1]), roll=math.degrees(roll[-1]),
                           margin_min=float(np.nanmin(marg)) if np.isfinite(marg).any() else math.nan)
            else:
                fin = marg[np.isfinite(marg)]
                row.update(margin_median=float(np.median(fin)), margin_p5=float(np.percentile(fin, 5)),
                           pitch_max=math.degrees(max(pitch)))
            rows.append(row)
        res.append((a, rows))
    return res


def verdict(rows) -> str:
    falls = [r for r in rows if r["fell"]]
    if len(falls) < 12:
        return f"{len(falls)} of {len(rows)} fall: the rule needs 12"
    up = [r for r in falls if r["pitch"] > 0]
    static = [r for r in up if r["margin_min"] < 0]
    dyn = [r for r in up if not (r["margin_min"] < 0)]
    if len(static) >= 12:
        return f"a static backward tip ({len(static)} of {len(rows)})"
    if len(dyn) >= 12:
        return f"a dynamic pitch-over ({len(dyn)} of {len(rows)})"
    return (f"neither: {len(static)} nose up with the mass behind the feet, {len(dyn)} nose up with "
            f"it ahead, {len(falls) - len(up)} nose down")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spec", default="sweeps/rhex_climb_limit_cpu.toml")
    p.add_argument("--angles", default="12.5,20", help="slopes (deg), comma-separated")
    p.add_argument("--n", type=int, default=16, help="rollouts an angle")
    p.add_argument("--window", type=float, default=0.25, help="s before the fall")
    a = p.parse_args(argv)
    try:
        try:
            angles = [float(x) for x in a.angles.split(",") if x.strip()]
        except ValueError:
            raise UserError(f"--angles: expected numbers separated by commas, got {a.angles!r}") from None
        if not angles or a.n < 1 or a.window <= 0:
            raise UserError("--angles needs one angle or more, --n and --window must be positive")
        if not os.path.isfile(a.spec):
            raise UserError(f"{a.spec}: no such file")
        if len(angles) * a.n > 64:
            raise UserError(f"{len(angles)} angles x {a.n} rollouts is over 64, the CPU batch limit")
        spec, ev, out, tr = record_angles(a.spec, angles, a.n)
    except UserError as e:
        print(f"rhex_climb_fall: error: {e}", file=sys.stderr)
        return 2
    for ang, rows in analyse(spec, ev, out, tr, angles, a.n, a.window):
        print(f"\n== {ang:g} deg: {sum(r['fell'] for r in rows)} of {len(rows)} fell; {verdict(rows)}")
        for j, r in enumerate(rows):
            if r["fell"]:
                print(f"  {j:2d}: fell at {r['t_fall']:.2f} s, pitch {r['pitch']:+.0f} deg, roll "
                      f"{r['roll']:+.0f} deg, margin min over the last {a.window:g} s {1000 * r['margin_min']:+.0f} mm")
            else:
                print(f"  {j:2d}: upright; margin median {1000 * r['margin_median']:+.0f} mm, 5th percentile "
                      f"{1000 * r['margin_p5']:+.0f} mm, pitch max {r['pitch_max']:+.0f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
