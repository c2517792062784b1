"""A robot from a description file: a TOML beside an MJCF names what gaitjax needs to know.

A researcher's own legged robot plugs in without gaitjax code: ``robot = "path/to/robot.toml"``
in a spec (relative to the spec's folder), or ``get_robot("path/to/robot.toml")``. The file::

    name = "quad3"                     # default: the file stem
    description = "..."                # optional
    mjcf = "quad3.xml"                 # relative to this file
    base_body = "torso"                # carries the model's free joint (qpos[0:7])
    leg_length = 0.20                  # m: foot-path gait sizes are multiples of it
    foot_radius = 0.02                 # m: a foot is in contact within foot_radius + 2 mm

    [legs.FL]                          # one table per leg
    joints = ["FL_abd", "FL_hip", "FL_knee"]   # actuated joints, root to tip
    foot = "FL_foot"                   # the site at the foot centre
    role = "FL"                        # optional: FL, FR, HL or HR (the ellipse gait's legs)
                                       # when the leg's own name is not one of them

    [motor]                            # the motor behind every actuator, at the joint
    k_t = 0.45                         # N m/A
    resistance = 0.3                   # ohm
    torque_limit = 8.0                 # N m
    regen = false                      # optional

    [stand]                            # the standing pose: joint angles ...
    joints = [0.0, -0.8411, 1.6821]    # rad, one list for every leg, or a table per leg
    height = 0.222                     # m, base height; default: feet 2 mm above the ground
    # keyframe = "stand"               # ... or a keyframe of the MJCF

    [fall]                             # optional
    height = 0.10                      # m; default half the standing base height
    tilt = 60                          # deg; default 60

    [servo]                            # optional default gains: kp, kd, ki, i_limit, tau
    kp = 30.0

The checks, each a one-line :class:`~gaitjax.errors.UserError` naming the file:

- every key is known and of the right type and sign;
- every joint, site and body exists in the MJCF; an actuated joint is a hinge or a slide, in
  one leg only; the base body carries the model's first joint, a free joint;
- every leg has the same number of joints (the generic IK solves all legs together); the joints
  between the base body and a leg's foot site are exactly that leg's joints (so a foot moves
  with its own leg only and the IK can move it);
- the MJCF's actuators drive exactly the legs' joints, one each, as plain torque motors (gear
  1, no bias, no activation dynamics): the servo's torque is the joint torque. Their order is
  the MJCF's, and the leg IK maps its solution onto it;
- the standing pose is reachable: every joint inside its range, and every foot on the ground
  (its centre within ``STAND_TOL_UP`` above and ``STAND_TOL_DOWN`` below ``foot_radius`` over
  z = 0, the floor of every shipped scene).

The leg IK is :class:`gaitjax.robots.ik.LegIK` (damped least squares through MJX kinematics).
A model with explicit contact pairs gets the sweepable ``ground.friction`` of those pairs.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from gaitjax.errors import UserError
from gaitjax.params import ParamSpec
from gaitjax.robots.base import ModelParam, MotorModel, Robot

#: the ellipse gait's leg names, in its order (gaitjax.gaits.ellipse.LEG_ORDER)
ROLES = ("FL", "FR", "HL", "HR")
TOP_KEYS = ("name", "description", "mjcf", "base_body", "leg_length", "foot_radius", "legs",
            "motor", "stand", "fall", "servo")
LEG_KEYS = ("joints", "foot", "role")
MOTOR_KEYS = ("k_t", "resistance", "torque_limit", "regen")
STAND_KEYS = ("joints", "height", "keyframe")
FALL_KEYS = ("height", "tilt")
SERVO_KEYS = ("kp", "kd", "ki", "i_limit", "tau")
#: standing feet: centre at most this far above foot_radius over the ground (m) ...
STAND_TOL_UP = 0.01
#: ... and at most this far below it (m, into the floor)
STAND_TOL_DOWN = 0.005
#: the base height chosen when [stand] gives none: lowest foot this far above the ground (m)
STAND_GAP = 0.002
FALL_TILT_DEG = 60.0


def load_description(path) -> Robot:
    """The :class:`Robot` described by the TOML file at ``path`` (checks in the module docstring)."""
    p = Path(path)
    fail = _failer(p)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{p}: robot description not found") from None
    except (OSError, UnicodeDecodeError) as e:
        why = getattr(e, "strerror", None) or e
        raise UserError(f"{p}: cannot read robot description ({why})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        fail(f"invalid TOML: {e}")
    _known(doc, TOP_KEYS, "", fail)

    name = _string(doc.get("name", p.stem), "name", fail)
    description = doc.get("description", f"described by {p.name}")
    if not isinstance(description, str):
        fail(f"'description' must be a string, got {description!r}")
    mjcf = (p.parent / _string(_need(doc, "mjcf", fail), "mjcf", fail)).resolve()
    m = _load_mjcf(mjcf, fail)
    where = mjcf.name
    base = _string(_need(doc, "base_body", fail), "base_body", fail)
    base_id = _check_base(m, base, where, fail)
    leg_length = _number(_need(doc, "leg_length", fail), "leg_length", fail, positive=True)
    foot_radius = _number(_need(doc, "foot_radius", fail), "foot_radius", fail)

    legs = _parse_legs(doc.get("legs"), m, base_id, where, fail)
    names = [leg["name"] for leg in legs]
    leg_joints = [leg["joints"] for leg in legs]
    actuator_joints = _check_actuators(m, legs, where, fail)
    motor = _parse_motor(_table(_need(doc, "motor", fail), "motor", MOTOR_KEYS, fail), fail)

    stand = _table(_need(doc, "stand", fail), "stand", STAND_KEYS, fail)
    qpos = _stand_qpos(stand, m, legs, foot_radius, where, fail)
    _check_stand(m, qpos, legs, foot_radius, fail)

    fall = _table(doc.get("fall", {}), "fall", FALL_KEYS, fail)
    fall_height = _number(fall.get("height", 0.5 * qpos[2]), "fall.height", fail)
    fall_tilt = math.radians(_number(fall.get("tilt", FALL_TILT_DEG), "fall.tilt", fail, positive=True))
    servo = _table(doc.get("servo", {}), "servo", SERVO_KEYS, fail)
    servo = {k: _number(v, f"servo.{k}", fail) for k, v in servo.items()}

    from gaitjax.robots.ik import LegIK

    ik = LegIK(m, base, leg_joints, [leg["foot"] for leg in legs], qpos, actuator_joints)
    stand_copy = qpos.copy()
    return Robot(
        name=name,
        xml=str(mjcf),  # absolute: model_path() returns it as it is
        description=description,
        legs=tuple(names),
        leg_length=leg_length,
        actuator_joints=tuple(actuator_joints),
        base_body=base,
        motor=motor,
        stand_qpos=lambda: stand_copy.copy(),
        leg_ik=ik,
        foot_sites=tuple(leg["foot"] for leg in legs),
        foot_radius=foot_radius,
        fall_height=fall_height,
        fall_tilt=fall_tilt,
        servo_defaults=servo,
        model_params=_model_params(m),
    )


# ----------------------------------------------------------------------------------------------
# The parts


def _load_mjcf(path: Path, fail):
    import mujoco

    if not path.is_file():
        fail(f"MJCF file {str(path)!r} not found")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else "invalid model"
        fail(f"cannot load MJCF {path.name}: {first}")


def _check_base(m, base: str, where: str, fail) -> int:
    import mujoco

    bid = _lookup(m, mujoco.mjtObj.mjOBJ_BODY, base, "base body", where, fail)
    if m.njnt == 0 or m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or m.jnt_bodyid[0] != bid:
        fail(f"base body {base!r} must carry the first joint of {where}, a free joint (the "
             "rollout reads the base pose from qpos[0:7])")
    return bid


def _parse_legs(table, m, base_id: int, where: str, fail) -> list[dict]:
    """The legs, in gait order: FL, FR, HL, HR where the names or roles are those four, else
    file order. Each: name (role or own name), key (own name), joints, foot."""
    import mujoco

    if not isinstance(table, dict) or not table:
        fail("'legs' must be a table of legs ([legs.NAME] with joints and foot)")
    legs, owner = [], {}
    for key, leg in table.items():
        ctx = f"leg {key}"
        leg = _table(leg, f"legs.{key}", LEG_KEYS, fail)
        joints = _need(leg, "joints", fail, ctx)
        if (not isinstance(joints, list) or not joints
                or not all(isinstance(j, str) for j in joints)):
            fail(f"{ctx}: 'joints' must be a non-empty list of joint names")
        for j in joints:
            jid = _lookup(m, mujoco.mjtObj.mjOBJ_JOINT, j, f"{ctx}: joint", where, fail)
            if int(m.jnt_type[jid]) not in _LEG_JOINT_TYPES:
                fail(f"{ctx}: joint {j!r} is a {_JOINT_TYPES[int(m.jnt_type[jid])]} joint; an "
                     "actuated leg joint must be a hinge or a slide")
            if j in owner:
                fail(f"{ctx}: joint {j!r} is already in leg {owner[j]}")
            owner[j] = key
        foot = _string(_need(leg, "foot", fail, ctx), f"{ctx}: foot", fail)
        _lookup(m, mujoco.mjtObj.mjOBJ_SITE, foot, f"{ctx}: foot site", where, fail)
        role = leg.get("role", key)
        if "role" in leg and role not in ROLES:
            fail(f"{ctx}: role {role!r} is not one of {', '.join(ROLES)}")
        legs.append({"key": key, "name": role, "joints": list(joints), "foot": foot})
    dofs = {leg["key"]: len(leg["joints"]) for leg in legs}
    if len(set(dofs.values())) > 1:
        fail("legs of unequal DOF (" + ", ".join(f"{k} {n}" for k, n in dofs.items())
             + " joints): the leg IK needs the same number of joints in every leg")
    for leg in legs:
        _check_chain(m, leg["joints"], leg["foot"], int(m.site_bodyid[m.site(leg["foot"]).id]),
                     base_id, f"leg {leg['key']}", fail)
    seen = {}
    for leg in legs:
        if leg["name"] in seen:
            fail(f"legs {seen[leg['name']]} and {leg['key']} are both {leg['name']!r}")
        seen[leg["name"]] = leg["key"]
    if set(seen) == set(ROLES):
        legs.sort(key=lambda leg: ROLES.index(leg["name"]))
    return legs


def _check_chain(m, joints, foot: str, body: int, base_id: int, ctx: str, fail):
    """The joints between the base body and the foot site's body are exactly ``joints``."""
    chain = []
    b = body
    while b != base_id:
        if b == 0:
            fail(f"{ctx}: foot site {foot!r} is not on a body below the base body")
        first = int(m.body_jntadr[b])
        chain += [m.joint(j).name for j in range(first, first + int(m.body_jntnum[b]))]
        b = int(m.body_parentid[b])
    for j in joints:
        if j not in chain:
            fail(f"{ctx}: joint {j!r} does not move foot site {foot!r}")
    extra = [j for j in chain if j not in joints]
    if extra:
        fail(f"{ctx}: joint {extra[0]!r} moves foot site {foot!r} but is not in the leg's joints")


def _check_actuators(m, legs, where: str, fail) -> list[str]:
    """The joint of each MJCF actuator (actuator order): plain torque motors on leg joints."""
    import mujoco

    leg_of = {j: leg["key"] for leg in legs for j in leg["joints"]}
    out = []
    for a in range(m.nu):
        an = m.actuator(a).name or f"#{a}"
        if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            fail(f"actuator {an!r} of {where} does not drive a joint")
        j = m.joint(int(m.actuator_trnid[a, 0])).name
        plain = (m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
                 and m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                 and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
                 and m.actuator_gainprm[a, 0] == 1.0 and m.actuator_gear[a, 0] == 1.0)
        if not plain:
            fail(f"actuator {an!r} of {where} is not a plain torque motor (<motor> with gear 1): "
                 "gaitjax's servo commands joint torques; put gear ratios in [motor]")
        if j not in leg_of:
            fail(f"actuator {an!r} of {where} drives joint {j!r}, which no leg lists")
        if j in out:
            fail(f"joint {j!r} has two actuators in {where}")
        out.append(j)
    missing = [j for j in leg_of if j not in out]
    if missing:
        fail(f"joint {missing[0]!r} of leg {leg_of[missing[0]]} has no actuator in {where}")
    return out


def _parse_motor(t: dict, fail) -> MotorModel:
    regen = t.get("regen", False)
    if not isinstance(regen, bool):
        fail(f"'motor.regen' must be true or false, got {regen!r}")
    return MotorModel(
        k_t=_number(_need(t, "k_t", fail, "motor"), "motor.k_t", fail, positive=True),
        resistance=_number(_need(t, "resistance", fail, "motor"), "motor.resistance", fail),
        torque_limit=_number(_need(t, "torque_limit", fail, "motor"), "motor.torque_limit", fail,
                             positive=True),
        regen=regen)


def _stand_qpos(t: dict, m, legs, foot_radius: float, where: str, fail) -> np.ndarray:
    """qpos (nq,) of the standing pose: a keyframe, or joint angles and a base height."""
    import mujoco

    if "keyframe" in t:
        if set(t) - {"keyframe"}:
            fail("[stand] takes either 'keyframe' or 'joints' (and 'height'), not both")
        key = _string(t["keyframe"], "stand.keyframe", fail)
        kid = _lookup(m, mujoco.mjtObj.mjOBJ_KEY, key, "keyframe", where, fail)
        return np.array(m.key_qpos[kid], dtype=np.float64)
    joints = _need(t, "joints", fail, "stand")
    dof = len(legs[0]["joints"])
    keys = [leg["key"] for leg in legs]
    if isinstance(joints, list):
        per_leg = {k: joints for k in keys}
    elif isinstance(joints, dict):
        _known(joints, keys, "stand.joints", fail)
        per_leg = {k: _need(joints, k, fail, "stand.joints") for k in keys}
    else:
        fail("'stand.joints' must be a list of angles (every leg) or a table leg -> list")
    qpos = np.array(m.qpos0, dtype=np.float64)
    qpos[0:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # upright, heading +x
    for leg in legs:
        q = per_leg[leg["key"]]
        if not isinstance(q, list) or len(q) != dof:
            fail(f"stand.joints of leg {leg['key']}: expected a list of {dof} angles, got {q!r}")
        for j, v in zip(leg["joints"], q):
            qpos[m.jnt_qposadr[m.joint(j).id]] = _number(v, f"stand.joints ({j})", fail, sign=False)
    if "height" in t:
        qpos[2] = _number(t["height"], "stand.height", fail, positive=True)
    else:  # lowest foot centre STAND_GAP above foot_radius
        qpos[2] = foot_radius + STAND_GAP - float(np.min(_feet_z(m, qpos, legs)))
    return qpos


def _check_stand(m, qpos, legs, foot_radius: float, fail):
    """The standing pose is reachable: joints in their ranges and every foot on the ground."""
    for leg in legs:
        for j in leg["joints"]:
            jid = m.joint(j).id
            v = qpos[m.jnt_qposadr[jid]]
            lo, hi = m.jnt_range[jid]
            if m.jnt_limited[jid] and not lo - 1e-9 <= v <= hi + 1e-9:
                fail(f"standing pose unreachable: joint {j!r} at {v:g} is outside its range "
                     f"[{lo:g}, {hi:g}]")
    for leg, z in zip(legs, _feet_z(m, qpos, legs)):
        gap = z - foot_radius
        if gap > STAND_TOL_UP:
            fail(f"standing pose unreachable: foot {leg['foot']!r} is {gap:.3g} m above the "
                 f"ground (every foot must touch it, within {STAND_TOL_UP:g} m)")
        if gap < -STAND_TOL_DOWN:
            fail(f"standing pose unreachable: foot {leg['foot']!r} is {-gap:.3g} m into the "
                 f"ground (every foot must touch it, within {STAND_TOL_DOWN:g} m)")


def _feet_z(m, qpos, legs) -> np.ndarray:
    import mujoco

    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    return np.array([d.site_xpos[m.site(leg["foot"]).id][2] for leg in legs])


def set_pair_friction(mx, mu):
    """Coulomb friction of the model's explicit contact pairs (their sliding components)."""
    pf = mx.pair_friction
    return mx.replace(pair_friction=pf.at[:, 0].set(mu).at[:, 1].set(mu))


def _model_params(m) -> tuple[ModelParam, ...]:
    if m.npair == 0:
        return ()
    mu = float(m.pair_friction[0, 0])
    return (ModelParam(ParamSpec("ground.friction", mu, "1", 0.0, 5.0,
                                 "Coulomb friction coefficient of the contact pairs"),
                       set_pair_friction),)


# ----------------------------------------------------------------------------------------------
# Small checks, each failing with one line

_JOINT_TYPES = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}  # mjtJoint
_LEG_JOINT_TYPES = (2, 3)  # slide, hinge


def _failer(p: Path):
    def fail(msg: str):
        raise UserError(f"{p}: {msg}") from None

    return fail


def _lookup(m, obj, name: str, what: str, where: str, fail) -> int:
    import mujoco

    i = mujoco.mj_name2id(m, obj, name)
    if i < 0:
        kind = {mujoco.mjtObj.mjOBJ_BODY: ("nbody", "body"),
                mujoco.mjtObj.mjOBJ_JOINT: ("njnt", "joint"),
                mujoco.mjtObj.mjOBJ_SITE: ("nsite", "site"),
                mujoco.mjtObj.mjOBJ_KEY: ("nkey", "key")}[obj]
        valid = [mujoco.mj_id2name(m, obj, k) for k in range(getattr(m, kind[0]))]
        valid = [v for v in valid if v]
        shown = ", ".join(valid[:12]) + (", ..." if len(valid) > 12 else "")
        fail(f"{what} {name!r} is not in {where} (its {kind[1]}s: {shown or 'none'})")
    return int(i)


def _known(t: dict, keys, table: str, fail):
    unknown = sorted(set(t) - set(keys))
    if unknown:
        at = f" in [{table}]" if table else ""
        fail(f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}{at} "
             f"(valid: {', '.join(keys)})")


def _table(t, name: str, keys, fail) -> dict:
    if not isinstance(t, dict):
        fail(f"'{name}' must be a table, got {t!r}")
    _known(t, keys, name, fail)
    return t


def _need(t: dict, key: str, fail, ctx: str = ""):
    if key not in t:
        fail(f"{ctx + ': ' if ctx else ''}missing {key!r}")
    return t[key]


def _string(v, what: str, fail) -> str:
    if not isinstance(v, str) or not v.strip():
        fail(f"'{what}' must be a non-empty string, got {v!r}")
    return v


def _number(v, what: str, fail, positive: bool = False, sign: bool = True) -> float:
    """A finite float; > 0 if ``positive``, else >= 0 unless ``sign`` is False."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        fail(f"'{what}' must be a finite number, got {v!r}")
    if positive and not v > 0:
        fail(f"'{what}' must be > 0, got {v!r}")
    if sign and not v >= 0:
        fail(f"'{what}' must be >= 0, got {v!r}")
    return float(v)


__all__ = ["ROLES", "load_description", "set_pair_friction"]
