"""RHex's hand-made slope gaits recorded: how the climb falls and why the traverse drifts (the
rules of gaitjax/studies/RHEX.md, "How the climb falls" and "Why the hand-made traverse drifts").

    python benchmarks/rhex_slope_record.py climb [--angles 12.5,20] [--n 16] [--spec sweeps/rhex_climb_limit_cpu.toml]
    python benchmarks/rhex_slope_record.py traverse [--angles 0] [--n 16] [--spec sweeps/rhex_slopes_traverse.toml]
    python benchmarks/rhex_slope_record.py turnback --angles 15 --n 4 --spec sweeps/rhex_overheat_climb_15deg.toml
    python benchmarks/rhex_slope_record.py offset --angles 15 --offsets=-10,-5,0,5,10 --n 4 --at 15 --spec sweeps/rhex_climb_yaw_cpu.toml
    python benchmarks/rhex_slope_record.py moment --angles 15 --offsets=-10,-5,5,10 --n 4 --spec sweeps/rhex_climb_yaw_cpu.toml
    python benchmarks/rhex_slope_record.py roll --angles 0 --n 16 --window 0.5 --spec sweeps/rhex_fast_fall_cpu.toml

The gait is the spec's ``[fixed]`` values (the first value of any other axis it sweeps: for the
climb-limit spec the shipped friction 0.9 and kp 15), recorded at each angle (``terrain.climb``
or ``terrain.traverse``) for ``--n`` rollouts of the spec's duration (keys ``rollout_keys(seed,
i)``, the spec's seed; one compile for all rows).

**climb.** Every recorded frame is put back into the C engine's ``MjData`` (``mj_forward``) for
its contacts, and gives:

- the pitch of the chassis relative to the slope, nose up positive (the floor is level and the
  gravity tilted, ``terrain.climb``; uphill is +x);
- the **support margin**: the uphill distance from the rearmost leg contact to the centre of mass
  projected along the tilted gravity onto the floor, x_c - z_c tan(a) - min(x of the contacts)
  (negative: the mass lies behind every foot; no contact: undefined, skipped).

Per angle the script prints each rollout's fall time, its pitch and roll at the fall, the margin's
minimum over the last 0.25 s before it (``--window``), and the rule's verdict; for rollouts that
do not fall, the margin's median and 5th percentile over the window after the settle.

**traverse.** Over the metrics window (the settle to the end) the chassis's sideways displacement
Y (world y) is split exactly into its heading part, the integral of u sin(psi), and its sideways
part, the integral of w cos(psi) (u, w: the chassis's forward and sideways velocity in its own
frame, in the floor plane; psi its heading), by the recorded velocities. Printed per rollout: Y,
both parts, the heading's change, and the rule's verdict (a turn or a crab where one part is at
least 80 % of Y in 12 rollouts or more).

**offset** (the rule "Is the straight climb unstable, or does the gait turn one way?"): the
slope of ``--angles`` (one angle) turned so that the robot starts with its heading ``--offsets``
degrees off uphill, ``delta0`` (positive: left of uphill; uphill then lies at psi0 = -delta0 from
the start heading, +x; ``terrain.climb`` and ``terrain.traverse`` together, (Y1): sin a =
sin(theta) cos(psi0), sin b = sin(theta) sin(psi0) / cos a, the two applied in that order). Per rollout the signed heading off uphill at ``--at`` seconds, and the verdict: an
**unstable** straight climb when at the largest offset of each sign at least 3 of 4 (n - 1 of n)
rollouts have turned further the way they started, by more than 10 deg beyond their start; a
**bias** when at least all but one of the rollouts at those two offsets, and all but one at offset
0 (if run), end on the same side; else mixed.

**moment** (the rule "Which contact forces turn the climb away from uphill?"): the offset
recordings (``--offsets``, no 0: the sign of the heading's error must be defined), and over each
rollout's window, from the settle until its heading is first ``--limit`` deg (45) off uphill, every
``--every``-th tick (2) replayed in the C engine: the state it started from, its actuator inputs
and the model it stepped (the row's model fields and those the robot's ``act`` sets per tick, as
``benchmarks/rhex_energy_budget.py --dissipation`` replays them), then ``mj_forward``. Each floor
contact's force on the robot gives its yaw moment about the centre of mass, (Y2), split by leg
pair (front, middle, rear, the chassis apart) and into the part of the force's uphill and its
across-slope component; each tick's moments are multiplied by the sign of the heading's error
(positive: turning the robot further from uphill) and averaged. Printed per rollout: those
moments (N m), the total, each pair's share of the normal load, where the uphill reaction acts
along the heading from the COM (m, negative: behind it), and the rule's verdict.

**roll** (the rule "Which contact forces roll the fast run over?"): for each rollout that falls,
every ``--every``-th tick of the ``--window`` s before its fall replayed as for **moment**; each
floor contact's roll moment about the horizontal heading axis through the COM, (Y3), split into
its normal and lateral parts and by side (left legs, right legs, chassis), multiplied by the sign
of the roll at the fall (positive: toward the fall) and averaged. Printed per fall: those moments
and the total, and the rule's verdict.

**turnback** (the rule "Why do the climbs turn back?"): per rollout the highest uphill progress
and when, the first time after it that the progress is back below zero, and the chassis's
heading against uphill at both; the rollout turns (beyond 90 deg), slides back (within 45 deg),
goes down sideways, or stays up; a mode is named when at least 3 of 4 (n - 1 of n, at least 3)
share it.

Exit status 2 on bad input.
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
    return float(math.asin(np.clip(R[2, 0], -1, 1))), float(math.asin(np.clip(R[2, 1], -1, 1)))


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


def slope_rotated(theta: float, psi0: float) -> tuple[float, float]:
    """(terrain.climb, terrain.traverse) (rad) whose gravity, R_x(-b) R_y(a) g (climb applied
    first, as the robot's model parameters are), is that of a slope ``theta`` (rad) rising toward
    the floor direction at ``psi0`` (rad, from +x toward +y), (Y1)."""
    a = math.asin(math.sin(theta) * math.cos(psi0))
    b = math.asin(math.sin(theta) * math.sin(psi0) / math.cos(a))  # (Y1)
    return a, b


def signed_off_uphill(qpos: np.ndarray, psi_up: float) -> np.ndarray:
    """The chassis's heading minus uphill's direction ``psi_up`` (rad), unwrapped over the frames
    (n, nq): positive where it points left of uphill."""
    psi = np.unwrap(np.array([heading(q[3:7]) for q in qpos]))
    return psi - psi_up


def offset_verdict(rows: dict, n: int) -> str:
    """The rule on ``rows`` (start offset delta0 in deg -> the signed headings off uphill, deg,
    at the reading time): unstable, bias or mixed."""
    need = max(3, n - 1) if n >= 4 else n
    pos, neg = max(rows), min(rows)
    if pos <= 0 or neg >= 0:
        return "needs offsets of both signs"
    grew = lambda d0, hs: sum(1 for h in hs if h * d0 > 0 and abs(h) > abs(d0) + 10.0)  # noqa: E731
    if grew(pos, rows[pos]) >= need and grew(neg, rows[neg]) >= need:
        return f"unstable: a start off uphill grows on its own side ({grew(pos, rows[pos])} of {n} at {pos:+g} deg, " \
               f"{grew(neg, rows[neg])} of {n} at {neg:+g} deg)"
    ends = list(rows[pos]) + list(rows[neg])
    z = list(rows.get(0.0, []))
    for side, name in ((1, "left"), (-1, "right")):
        k = sum(1 for h in ends if h * side > 0)
        kz = sum(1 for h in z if h * side > 0)
        if k >= len(ends) - 1 and (not z or kz >= len(z) - 1):
            return f"bias: the gait turns {name} ({k} of {len(ends)} at +-offsets" + \
                   (f", {kz} of {len(z)} at 0)" if z else ")")
    return "mixed"


#: leg pairs by the first letter of a leg body's name; the chassis apart
PAIRS = ("front", "middle", "rear", "chassis")


def axis_moment_parts(pos: np.ndarray, force: np.ndarray, com: np.ndarray, axis: np.ndarray,
                      parts: dict, groups: list[str]) -> dict:
    """The moments (N m) about ``axis`` (a unit vector through ``com``) of contact forces
    ``force`` (k, 3, world, on the robot) at ``pos`` (k, 3), each force's component along each
    unit vector of ``parts`` ({name: e}) apart: [(p - c) x (f . e) e] . axis. Returns
    ``{(group, part): moment}`` summed over the contacts of each of ``groups``."""
    r = np.asarray(pos, float) - np.asarray(com, float)
    f = np.asarray(force, float)
    out = {}
    for part, e in parts.items():
        m = np.cross(r, (f @ e)[:, None] * e) @ axis
        for g, m_ in zip(groups, m):
            out[(g, part)] = out.get((g, part), 0.0) + float(m_)
    return out


def yaw_moment_parts(pos: np.ndarray, force: np.ndarray, com: np.ndarray, psi_up: float,
                     groups: list[str]) -> dict:
    """(Y2): the yaw moments (N m, about the axis through ``com`` along the floor's normal, world
    z; positive counter-clockwise, i.e. turning left) of contact forces ``force`` (k, 3, world,
    on the robot) at points ``pos`` (k, 3): M = [(p - c) x f]_z, each force split into its
    component along uphill u = (cos psi_up, sin psi_up, 0) and along w = z x u (across the slope,
    to the left of uphill). Normal (z) components exert no yaw moment. Returns
    ``{(group, "up" | "across"): moment}`` summed over the contacts of each of ``groups``."""
    u = np.array([math.cos(psi_up), math.sin(psi_up), 0.0])
    w = np.array([-u[1], u[0], 0.0])
    return axis_moment_parts(pos, force, com, np.array([0.0, 0.0, 1.0]), {"up": u, "across": w}, groups)  # (Y2)


def uphill_reaction_sums(pos, force, com, psi_up: float, heading: float) -> tuple[float, float]:
    """(sum F_u,i (p_i - c) . h, sum F_u,i): the contacts' uphill force components and their
    first moment along the chassis's ``heading`` (rad) from the COM. Their ratio, over one tick or
    summed over many, is where the uphill reaction acts along the heading (m, negative: behind the
    COM)."""
    u = np.array([math.cos(psi_up), math.sin(psi_up), 0.0])
    h = np.array([math.cos(heading), math.sin(heading), 0.0])
    fu = np.asarray(force, float) @ u
    return float(np.sum(fu * ((np.asarray(pos, float) - np.asarray(com, float)) @ h))), float(np.sum(fu))


def moment_verdict(rows: list[dict]) -> str:
    """The rule on per-rollout window means (dicts of ``yaw_moment_parts`` keys and "total", each
    multiplied by the sign of the heading's error): weathervane, or a description."""
    n = len(rows)
    need = math.ceil(13 * n / 16)
    if n == 0:
        return "no rollouts"
    if sum(r["total"] > 0 for r in rows) * 2 < n:
        return f"void: the total moment is not positive in most rollouts ({sum(r['total'] > 0 for r in rows)} of {n})"
    pair = lambda r, g: r[(g, "up")] + r[(g, "across")]  # noqa: E731
    a = sum(1 for r in rows if sum(r[(g, "up")] for g in PAIRS[:3]) > 0)
    b = sum(1 for r in rows if pair(r, "rear") > 0 and pair(r, "rear") >= max(pair(r, g) for g in PAIRS[:3]))
    if a >= need and b >= need:
        return f"weathervane: the uphill components turn the robot away in {a} of {n}, the rear pair's moment " \
               f"is positive and the largest in {b} of {n}"
    top_pair = [max(PAIRS[:3], key=lambda g: pair(r, g)) for r in rows]
    top_part = ["up" if sum(r[(g, "up")] for g in PAIRS[:3]) >= sum(r[(g, "across")] for g in PAIRS[:3])
                else "across" for r in rows]
    tp = max(PAIRS[:3], key=top_pair.count)
    tc = max(("up", "across"), key=top_part.count)
    return f"not a weathervane by the rule ((a) {a} of {n}, (b) {b} of {n}); described: the {tp} pair's moment " \
           f"is the largest in {top_pair.count(tp)} of {n}, the {tc} components' the larger in {top_part.count(tc)} of {n}"


def replayed_contacts(ev, row, qpos, qvel, ctrl, ticks):
    """Per tick ``f`` of ``ticks`` (each >= 1) of one recorded rollout whose model is ``row``
    (``benchmarks.rhex_energy_budget.row_model`` of its parameters), replayed in the C engine:
    the state it started from (frame f - 1), its actuator inputs (``ctrl[f]``) and the model it
    stepped (the row's model fields and those the robot's ``act`` set for it, as
    ``benchmarks/rhex_energy_budget.py --dissipation`` replays a tick), then ``mj_forward``.
    Yields ``(f, pos (k, 3), force (k, 3), bodies (k names), com (3,), quat (4,))``: each floor
    contact's point, its force on the robot (world frame) and the robot body it touches, the
    centre of mass and the chassis's orientation; ticks with no floor contact are skipped."""
    import mujoco

    from benchmarks.rhex_energy_budget import tick_fields

    ticks = np.asarray(ticks)
    if ticks.size == 0:
        return
    mx, params, m = row
    d = mujoco.MjData(m)
    tf = tick_fields(ev, mx, params, qpos[ticks - 1], qvel[ticks - 1], ctrl[ticks])
    floor = {i for i in range(m.ngeom) if m.geom_bodyid[i] == 0}
    body = {g: m.body(int(m.geom_bodyid[g])).name for g in range(m.ngeom)}
    f6 = np.zeros(6)
    for j, f in enumerate(ticks):
        for name in tf:
            getattr(m, name)[...] = tf[name][j]
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos[f - 1], qvel[f - 1], ctrl[f]
        mujoco.mj_forward(m, d)
        pos, frc, names = [], [], []
        for i in range(d.ncon):
            c = d.contact[i]
            if c.efc_address < 0 or not (c.geom1 in floor or c.geom2 in floor):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            fw = c.frame.reshape(3, 3).T @ f6[:3]  # world: on geom2, from geom1
            robot_geom = c.geom2 if c.geom1 in floor else c.geom1
            pos.append(np.array(c.pos))
            frc.append(fw if c.geom1 in floor else -fw)  # the force on the robot
            names.append(body[int(robot_geom)])
        if pos:
            yield int(f), np.array(pos), np.array(frc), names, np.array(d.subtree_com[1]), np.array(d.qpos[3:7])


def pair_of(body: str) -> str:
    """A RHex body's leg pair by its name's first letter (FL_leg: front), else the chassis."""
    return {"F": "front", "M": "middle", "R": "rear"}.get(body[:1], "chassis") if body[1:2] in ("L", "R") else "chassis"


def side_of(body: str) -> str:
    """A RHex body's side by its name's second letter (ML_arc: left), else the chassis."""
    return {"L": "left", "R": "right"}.get(body[1:2], "chassis") if body[:1] in ("F", "M", "R") and body[2:3] == "_" \
        else "chassis"


def contact_moments(ev, flat_row: dict, qpos, qvel, ctrl, psi_up: float, limit_deg: float = 45.0,
                    every: int = 2) -> dict:
    """One recorded rollout's window means of the (Y2) moments, each tick's multiplied by the
    sign of its heading's error (see the module's **moment**), with ``total``, ``load`` (each
    pair's share of the normal force), ``centre`` (:func:`uphill_reaction_sums`' ratio over the
    window's sums), ``ticks``, ``t_end`` (s, the window's end) and ``weight_check`` (the mean
    normal force over m g cos(theta))."""
    from benchmarks.rhex_energy_budget import row_model

    n0 = max(ev.n_settle, 1)
    err = signed_off_uphill(qpos, psi_up)
    over = np.flatnonzero(np.abs(err[n0:]) > math.radians(limit_deg))
    n1 = n0 + (int(over[0]) if over.size else len(err) - n0)
    ticks = np.arange(n0, n1, every)
    if ticks.size == 0:
        return {"ticks": 0}
    acc = {(g, p): 0.0 for g in PAIRS for p in ("up", "across")}
    load = dict.fromkeys(PAIRS, 0.0)
    centre, nc, fz_sum = 0.0, 0.0, 0.0
    row = row_model(ev, flat_row)  # its model: the replay's, its mass and its tilted gravity
    for f, pos, frc, names, com, quat in replayed_contacts(ev, row, qpos, qvel, ctrl, ticks):
        grp = [pair_of(b) for b in names]
        sgn = math.copysign(1.0, float(err[f - 1]))
        for k, v in yaw_moment_parts(pos, frc, com, psi_up, grp).items():
            acc[k] += sgn * v
        for g, fz in zip(grp, frc[:, 2]):
            load[g] += float(fz)
        fz_sum += float(np.sum(frc[:, 2]))
        m1, m0 = uphill_reaction_sums(pos, frc, com, psi_up, heading(quat))
        centre += m1
        nc += m0
    k = len(ticks)
    res = {key: v / k for key, v in acc.items()}
    res["total"] = sum(res[(g, p)] for g in PAIRS for p in ("up", "across"))
    res["load"] = {g: (load[g] / fz_sum if fz_sum else math.nan) for g in PAIRS}
    res["centre"] = centre / nc if nc else math.nan  # over the window's sums, not a mean of ratios
    res["ticks"] = k
    res["t_end"] = float(ev.time[n1 - 1])
    mrow = row[2]
    g_n = abs(float(mrow.opt.gravity[2]))  # the gravity's normal part, g cos(theta)
    res["weight_check"] = (fz_sum / k) / (float(np.sum(mrow.body_mass)) * g_n) if g_n else math.nan
    return res


def roll_moment_parts(pos: np.ndarray, force: np.ndarray, com: np.ndarray, heading_rad: float,
                      groups: list[str]) -> dict:
    """(Y3): the roll moments (N m) about the horizontal axis h = (cos psi, sin psi, 0) through
    ``com`` (positive about +h: the left side up) of contact forces ``force`` (k, 3, world, on the
    robot) at ``pos`` (k, 3), the floor level: M = [(p - c) x f] . h, of each force's normal part
    f_z e_z and its lateral part (f . l) l, l = e_z x h; its forward part has no moment about h.
    Returns ``{(group, "normal" | "lateral"): moment}`` summed over each of ``groups``."""
    h = np.array([math.cos(heading_rad), math.sin(heading_rad), 0.0])
    lat = np.array([-h[1], h[0], 0.0])
    return axis_moment_parts(pos, force, com, h, {"normal": np.array([0.0, 0.0, 1.0]), "lateral": lat}, groups)  # (Y3)


SIDES = ("left", "right", "chassis")


def roll_verdict(rows: list[dict]) -> str:
    """The rule on per-fall window means (``roll_moment_parts`` keys by side and "total", each
    multiplied by the sign of the roll at the fall): landing, lateral, or the two reported."""
    n = len(rows)
    if n == 0:
        return "no falls"
    if sum(r["total"] > 0 for r in rows) * 2 <= n:
        return f"void: the total moment is not positive in most falls ({sum(r['total'] > 0 for r in rows)} of {n})"
    need = math.ceil(0.8 * n)
    part = lambda r, p: sum(r[(g, p)] for g in SIDES)  # noqa: E731
    nrm = sum(1 for r in rows if part(r, "normal") > 0 and part(r, "normal") > part(r, "lateral"))
    lat = sum(1 for r in rows if part(r, "lateral") > 0 and part(r, "lateral") > part(r, "normal"))
    if nrm >= need:
        return f"landing: the legs' normal forces roll it toward the fall, and more than the lateral, in {nrm} of {n}"
    if lat >= need:
        return f"lateral: the feet's sideways forces roll it toward the fall, and more than the normal, in {lat} of {n}"
    return f"neither by the rule: the normal parts lead in {nrm} of {n}, the lateral in {lat} of {n}"


def roll_moments(ev, flat_row: dict, qpos, qvel, ctrl, t_fall: float, window: float = 0.5,
                 every: int = 2) -> dict:
    """One falling rollout's (Y3) moments over the ``window`` s before its fall (``t_fall``), by
    side and part, each tick's multiplied by the sign of the roll at the fall, averaged; with
    ``total``, ``roll_fall`` (deg) and ``ticks``."""
    t = ev.time
    sel = np.flatnonzero((t > t_fall - window - 1e-9) & (t <= t_fall + 1e-9))
    sel = sel[sel >= 1][::every]
    f_fall = int(sel[-1]) if sel.size else 0
    _, roll = chassis_pitch_roll(qpos[f_fall][3:7])
    sgn = math.copysign(1.0, roll)
    acc = {(g, p): 0.0 for g in SIDES for p in ("normal", "lateral")}
    from benchmarks.rhex_energy_budget import row_model

    for f, pos, frc, names, com, quat in replayed_contacts(ev, row_model(ev, flat_row), qpos, qvel, ctrl, sel):
        for k, v in roll_moment_parts(pos, frc, com, heading(quat), [side_of(b) for b in names]).items():
            acc[k] += sgn * v
    k = max(len(sel), 1)
    res = {key: v / k for key, v in acc.items()}
    res["total"] = sum(res.values())
    res["roll_fall"] = math.degrees(roll)
    res["ticks"] = int(len(sel))
    return res


def record_angles(spec_path: str, angles_deg: list[float], n: int, slope: str = "terrain.climb"):
    from gaitjax.registry import REGISTRY, get_evaluator
    from gaitjax.rollout import rollout_keys
    from gaitjax.sweep.spec import load_spec

    spec = load_spec(spec_path, REGISTRY)
    ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
    fixed = dict(spec.fixed)
    for ax in spec.axes:  # the first value of any axis the study varies (the shipped values)
        if ax.param != slope:
            fixed.setdefault(ax.param, ax.values[0])
    rows = []
    for a in angles_deg:
        if isinstance(a, tuple):  # (theta, psi0) deg: the slope turned, (Y1)
            ca, tb = slope_rotated(math.radians(a[0]), math.radians(a[1]))
            rows += [dict(fixed, **{"terrain.climb": ca, "terrain.traverse": tb})] * n
        else:
            rows += [dict(fixed, **{slope: math.radians(a)})] * n
    out, tr = ev.record(ev.row_params(rows), rollout_keys(spec.seed, range(len(rows))))
    tr["rows"] = rows  # each rollout's parameters (the moment replay's model)
    return spec, ev, out, tr


def analyse_climb(spec, ev, out, tr, angles_deg, n, window=0.25):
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


def heading(quat: np.ndarray) -> float:
    """Yaw (rad) of a body's x axis in the floor plane, from its orientation (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def drift_parts(qpos: np.ndarray, qvel: np.ndarray, dt: float) -> dict:
    """Sideways displacement of a free-floating chassis over recorded frames (n, nq) / (n, nv):
    Y (world y), its heading part int u sin(psi) dt and its sideways part int w cos(psi) dt
    (u, w the velocity along and across the chassis's heading; MuJoCo's free joint gives the
    linear velocity in the world frame), and the heading's change (rad)."""
    psi = np.unwrap(np.array([heading(q[3:7]) for q in qpos]))
    vx, vy = qvel[:, 0], qvel[:, 1]
    u = vx * np.cos(psi) + vy * np.sin(psi)
    w = -vx * np.sin(psi) + vy * np.cos(psi)
    return {"Y": float(np.sum(vy) * dt), "turn": float(np.sum(u * np.sin(psi)) * dt),
            "crab": float(np.sum(w * np.cos(psi)) * dt), "dpsi": float(psi[-1] - psi[0]),
            "Y_pos": float(qpos[-1, 1] - qpos[0, 1])}


def drift_verdict(rows) -> str:
    turn = sum(abs(r["turn"]) >= 0.8 * abs(r["Y"]) for r in rows)
    crab = sum(abs(r["crab"]) >= 0.8 * abs(r["Y"]) for r in rows)
    if turn >= 12:
        return f"a turn ({turn} of {len(rows)})"
    if crab >= 12:
        return f"a crab ({crab} of {len(rows)})"
    return f"mixed: the heading part >= 80 % of Y in {turn}, the sideways part in {crab}"


def analyse_traverse(spec, ev, out, tr, angles_deg, n):
    t = ev.time
    sel = t > float(spec.settle)
    res = []
    for k, a in enumerate(angles_deg):
        rows = []
        for j in range(n):
            i = k * n + j
            r = drift_parts(tr["qpos"][i, sel], tr["qvel"][i, sel], float(ev.dt))
            r.update(fell=bool(out["fell"][i]), f_t=float(out["f_t"][i]))
            rows.append(r)
        res.append((a, rows))
    return res


def climb_verdict(rows) -> str:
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


def turnback(qpos: np.ndarray, t: np.ndarray) -> dict:
    """A climb's way back down over recorded frames (n, nq) at times ``t`` (n,): the highest
    uphill progress (world x from the first frame; uphill is +x on ``terrain.climb``) and when,
    the first time after it that the progress falls below zero (None: never), and the chassis's
    heading against uphill (deg, in [0, 180]) at both."""
    x = np.asarray(qpos[:, 0], np.float64) - float(qpos[0, 0])
    k = int(np.argmax(x))
    after = np.flatnonzero(x[k:] < 0.0)
    j = None if after.size == 0 else k + int(after[0])
    off = lambda f: abs(math.degrees(math.remainder(heading(qpos[f, 3:7]), 2 * math.pi)))  # noqa: E731
    return {"peak": float(x[k]), "t_peak": float(t[k]), "head_peak": off(k),
            "t_back": None if j is None else float(t[j]), "head_back": None if j is None else off(j),
            "end": float(x[-1])}


def turnback_mode(r: dict) -> str:
    """The rule's class of one rollout: turn (heading beyond 90 deg from uphill when it is back
    below its start), slide back (within 45 deg), sideways, or stays up (never back below)."""
    if r["t_back"] is None:
        return "stays up"
    h = r["head_back"]
    return "turn" if h > 90 else "slide back" if h <= 45 else "sideways"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("what", choices=("climb", "traverse", "turnback", "offset", "moment", "roll"))
    p.add_argument("--offsets", default="-10,-5,0,5,10", help="offset: the start heading off uphill (deg, + left)")
    p.add_argument("--at", type=float, default=15.0, help="offset: when the heading is read (s)")
    p.add_argument("--spec", help="the gait's spec (default: sweeps/rhex_climb_limit_cpu.toml for "
                                  "climb, sweeps/rhex_slopes_traverse.toml for traverse)")
    p.add_argument("--angles", help="slopes (deg), comma-separated (default 12.5,20 / 0)")
    p.add_argument("--n", type=int, default=16, help="rollouts an angle")
    p.add_argument("--window", type=float, default=0.25, help="climb, roll: s before the fall")
    p.add_argument("--limit", type=float, default=45.0, help="moment: the window ends at this heading error (deg)")
    p.add_argument("--every", type=int, default=2, help="moment: replay every n-th tick")
    a = p.parse_args(argv)
    climb = a.what in ("climb", "turnback", "offset", "moment", "roll")
    spec_path = a.spec or ("sweeps/rhex_climb_limit_cpu.toml" if climb else "sweeps/rhex_slopes_traverse.toml")
    angles_text = a.angles or ("12.5,20" if climb else "0")
    try:
        try:
            angles = [float(x) for x in angles_text.split(",") if x.strip()]
        except ValueError:
            raise UserError(f"--angles: expected numbers separated by commas, got {angles_text!r}") from None
        if not angles or a.n < 1 or a.window <= 0:
            raise UserError("--angles needs one angle or more, --n and --window must be positive")
        if not os.path.isfile(spec_path):
            raise UserError(f"{spec_path}: no such file")
        offsets = []
        if a.what in ("offset", "moment"):
            try:
                offsets = [float(x) for x in a.offsets.split(",") if x.strip()]
            except ValueError:
                raise UserError(f"--offsets: expected numbers separated by commas, got {a.offsets!r}") from None
            if len(angles) != 1 or not offsets or any(abs(o) >= 90 for o in offsets):
                raise UserError("offset needs one angle and offsets within +-90 deg")
            if a.what == "moment" and (0.0 in offsets or a.every < 1 or not 0 < a.limit < 180):
                raise UserError("moment needs offsets other than 0, --every of 1 or more and --limit within (0, 180) deg")
        runs = [(angles[0], -o) for o in offsets] if offsets else angles  # uphill at -delta0
        if len(runs) * a.n > 64:
            raise UserError(f"{len(runs)} slopes x {a.n} rollouts is over 64, the CPU batch limit")
        spec, ev, out, tr = record_angles(spec_path, runs, a.n,
                                          "terrain.climb" if climb else "terrain.traverse")
        if offsets and not 0 < a.at <= float(ev.time[-1]):
            raise UserError(f"--at must lie within the rollout (0, {float(ev.time[-1]):g}] s")
    except UserError as e:
        print(f"rhex_slope_record: error: {e}", file=sys.stderr)
        return 2
    if not climb:
        for ang, rows in analyse_traverse(spec, ev, out, tr, angles, a.n):
            print(f"\n== {ang:g} deg: {sum(r['fell'] for r in rows)} of {len(rows)} fell; {drift_verdict(rows)}")
            for j, r in enumerate(rows):
                print(f"  {j:2d}: Y {r['Y']:+.3f} m (positions {r['Y_pos']:+.3f}): heading part {r['turn']:+.3f}, "
                      f"sideways part {r['crab']:+.3f}; heading change {math.degrees(r['dpsi']):+.0f} deg; "
                      f"f_t {r['f_t']:.3f} m per 2 m")
        return 0
    if a.what == "offset":
        t = ev.time
        f = int(np.searchsorted(t, a.at))
        f = min(f, len(t) - 1)
        rows = {}
        print(f"== {angles[0]:g} deg, heading off uphill (deg, + left) at {float(t[f]):.1f} s and at the end")
        for k, o in enumerate(offsets):
            hs = []
            for j in range(a.n):
                q = tr["qpos"][k * a.n + j]
                d = np.degrees(signed_off_uphill(q, math.radians(-o)))
                hs.append(float(d[f]))
                up = float((q[-1, 0] - q[0, 0]) * math.cos(math.radians(o)) - (q[-1, 1] - q[0, 1]) * math.sin(math.radians(o)))
                print(f"  start {o:+5.1f} deg, rollout {j}: {d[f]:+6.1f} deg at {float(t[f]):.1f} s, "
                      f"{d[-1]:+6.1f} deg at the end; uphill progress {up:+.2f} m")
            rows[o] = hs
        print("verdict:", offset_verdict(rows, a.n))
        return 0
    if a.what == "moment":
        rows = []
        print(f"== {angles[0]:g} deg: yaw moments about the COM (N m) of the floor contacts' tangential forces, "
              f"times the sign of the heading's error (+: turning further from uphill), mean over the window")
        for k, o in enumerate(offsets):
            for j in range(a.n):
                i = k * a.n + j
                r = contact_moments(ev, tr["rows"][i], tr["qpos"][i], tr["qvel"][i], tr["ctrl"][i],
                                    math.radians(-o), a.limit, a.every)
                if not r.get("ticks"):
                    print(f"  start {o:+5.1f} deg, rollout {j}: no window")
                    continue
                rows.append(r)
                pr = lambda g: r[(g, "up")] + r[(g, "across")]  # noqa: E731
                up = sum(r[(g, "up")] for g in PAIRS)
                ac = sum(r[(g, "across")] for g in PAIRS)
                print(f"  start {o:+5.1f} deg, rollout {j}: window to {r['t_end']:.1f} s ({r['ticks']} ticks); "
                      f"total {r['total']:+.3f}; uphill parts {up:+.3f}, across {ac:+.3f}; front {pr('front'):+.3f}, "
                      f"middle {pr('middle'):+.3f}, rear {pr('rear'):+.3f}, chassis {pr('chassis'):+.3f}; "
                      f"normal load front/middle/rear {r['load']['front']:.2f}/{r['load']['middle']:.2f}/"
                      f"{r['load']['rear']:.2f}; uphill reaction at {1000 * r['centre']:+.0f} mm along the heading; "
                      f"normal force / (m g cos) {r['weight_check']:.2f}")
        print("verdict:", moment_verdict(rows))
        return 0
    if a.what == "roll":
        for k, ang in enumerate(angles):
            rows = []
            print(f"\n== {ang:g} deg: roll moments about the heading axis through the COM (N m) of the floor "
                  f"contacts, times the sign of the roll at the fall (+: toward the fall), mean over the "
                  f"{a.window:g} s before it")
            for j in range(a.n):
                i = k * a.n + j
                if not bool(out["fell"][i]):
                    continue
                r = roll_moments(ev, tr["rows"][i], tr["qpos"][i], tr["qvel"][i], tr["ctrl"][i],
                                 float(out["time_upright"][i]), a.window, a.every)
                rows.append(r)
                items = [f"fell at {float(out['time_upright'][i]):.2f} s, roll {r['roll_fall']:+.0f} deg",
                         f"total {r['total']:+.3f}"]
                items.append(", ".join(f"{p} {sum(r[(g, p)] for g in SIDES):+.3f}" for p in ("normal", "lateral")))
                items.append(", ".join(f"{g} {r[(g, 'normal')] + r[(g, 'lateral')]:+.3f} (normal {r[(g, 'normal')]:+.3f})"
                                       for g in SIDES))
                print(f"  {j:2d}: " + "; ".join(items))
            print("verdict:", roll_verdict(rows))
        return 0
    if a.what == "turnback":
        t = ev.time
        for k, ang in enumerate(angles):
            rows = [turnback(tr["qpos"][k * a.n + j], t) for j in range(a.n)]
            modes = [turnback_mode(r) for r in rows]
            top = max(set(modes), key=modes.count)
            verdict = f"{top} ({modes.count(top)} of {a.n})" if modes.count(top) >= max(3, a.n - 1) else \
                "no mode shared by enough: " + ", ".join(f"{m} {modes.count(m)}" for m in sorted(set(modes)))
            print(f"\n== {ang:g} deg: {verdict}")
            for j, (r, m) in enumerate(zip(rows, modes)):
                back = "never" if r["t_back"] is None else f"at {r['t_back']:.1f} s, heading {r['head_back']:.0f} deg"
                print(f"  {j:2d}: highest {r['peak']:+.2f} m at {r['t_peak']:.1f} s (heading {r['head_peak']:.0f} deg "
                      f"from uphill); back below the start {back}; at the end {r['end']:+.1f} m: {m}")
        return 0
    for ang, rows in analyse_climb(spec, ev, out, tr, angles, a.n, a.window):
        print(f"\n== {ang:g} deg: {sum(r['fell'] for r in rows)} of {len(rows)} fell; {climb_verdict(rows)}")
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
