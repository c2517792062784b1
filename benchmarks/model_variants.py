"""Named variants of a robot's MuJoCo model, for the speed issue's levers, one change at a time.

A variant is ``NAME:EDIT[;EDIT...]``; each EDIT is one change to the robot's model, applied to a
copy before anything reads it (so every id the robot looks up by name is the variant's):

  opt.FIELD=VALUE        an ``mjOption`` field: iterations, ls_iterations, timestep, tolerance,
                         ls_tolerance, solver (Newton, CG), cone (pyramidal, elliptic)
  frictionloss=VALUE     every dof's ``frictionloss`` that is above 0 set to VALUE (0 removes
                         the friction-loss constraint rows)
  drop_pairs=GLOB        delete the contact pairs whose names match GLOB (``torso_*``)
  pair_condim=GLOB:N     the matching contact pairs' condim set to N (1: frictionless normal)
  limits_off=GLOB        the matching joints' range limits switched off
  pair_solref=GLOB:TC,DR the matching contact pairs' solref set to (time constant, damping
                         ratio); a pair's own solref is what MuJoCo uses, not its geoms'
  inertia_scale=BODY:F   the body's principal inertia scaled by F (its mass and centre kept)
  torque_limit=N         the motors' saturation (N m): the robot's motor model and every
                         actuator's ctrlrange set to +-N
  smooth_friction=F[,V]  the motor joints' Coulomb friction F (N m) as a smooth torque outside
                         the solve, (Q2) of gaitjax/robots/minitaur.py, over the speed V (rad/s,
                         default the robot's); their friction-loss rows removed
  xla=FLAG[,FLAG...]     XLA flags added to ``XLA_FLAGS`` of the process (only where a driver
                         starts a fresh process per variant; see :func:`xla_flags`)

``base`` (no edits) is the model as shipped. Examples::

    ls3:opt.ls_iterations=3
    notorso:drop_pairs=torso_*
    lean:opt.ls_iterations=3;frictionloss=0
    triton:xla=--xla_gpu_triton_gemm_any=true

:func:`constraint_rows` counts the rows MJX allocates for a model (equality, friction loss,
limits, contacts), which is what the Newton solve's cost grows with.
"""

from __future__ import annotations

import copy
import dataclasses
import fnmatch

OPT_FIELDS = {"iterations": int, "ls_iterations": int, "timestep": float, "tolerance": float,
              "ls_tolerance": float, "solver": str, "cone": str}
KINDS = ("opt", "frictionloss", "drop_pairs", "pair_condim", "limits_off", "pair_solref",
         "inertia_scale", "torque_limit", "smooth_friction", "xla")


class VariantError(ValueError):
    """A variant string that cannot be applied (bad grammar, unknown field, no match)."""


@dataclasses.dataclass(frozen=True)
class Variant:
    name: str
    edits: tuple[tuple[str, str], ...]  # (kind, argument)

    @property
    def label(self) -> str:
        return self.name if not self.edits else f"{self.name} ({'; '.join(f'{k}={a}' for k, a in self.edits)})"


def parse(text: str) -> Variant:
    """``NAME:EDIT;EDIT`` (or a bare ``base``) -> Variant; VariantError on bad grammar."""
    text = text.strip()
    name, _, rest = text.partition(":")
    name = name.strip()
    if not name or not name.replace("_", "").replace("-", "").replace(".", "").isalnum():
        raise VariantError(f"variant {text!r}: a name of letters, digits, '_', '-', '.' comes first")
    edits = []
    for e in (x.strip() for x in rest.split(";")):
        if not e:
            continue
        key, eq, arg = e.partition("=")
        key, arg = key.strip(), arg.strip()
        if not eq or not arg:
            raise VariantError(f"variant {name!r}: edit {e!r} is not KEY=VALUE")
        if key.startswith("opt."):
            field = key[4:]
            if field not in OPT_FIELDS:
                raise VariantError(f"variant {name!r}: unknown option field {field!r} "
                                   f"(known: {', '.join(OPT_FIELDS)})")
            edits.append(("opt." + field, arg))
        elif key in KINDS[1:]:
            edits.append((key, arg))
        else:
            raise VariantError(f"variant {name!r}: unknown edit {key!r} (known: opt.FIELD, "
                               f"{', '.join(KINDS[1:])})")
    return Variant(name, tuple(edits))


def xla_flags(v: Variant) -> list[str]:
    """The XLA flags a variant adds (to be set before JAX starts)."""
    out = []
    for k, a in v.edits:
        if k == "xla":
            out += [f for f in (x.strip() for x in a.split(",")) if f]
    return out


def _spec_edits(v: Variant):
    return [(k, a) for k, a in v.edits if k in ("drop_pairs", "pair_condim", "limits_off", "pair_solref")]


def build_model(robot, v: Variant):
    """The robot's MjModel with the variant's edits (a new object; the robot's is not touched)."""
    import mujoco
    import numpy as np

    spec_edits = _spec_edits(v)
    if spec_edits:
        spec = robot.model_spec()  # the robot's own edits of its file (minitaur_lean's) included
        for k, a in spec_edits:
            if k == "drop_pairs":
                hit = [p for p in spec.pairs if fnmatch.fnmatch(p.name, a)]
                if not hit:
                    raise VariantError(f"variant {v.name!r}: no contact pair matches {a!r}")
                for p in hit:
                    spec.delete(p)
            elif k == "pair_condim":
                glob, _, n = a.rpartition(":")
                hit = [p for p in spec.pairs if fnmatch.fnmatch(p.name, glob)]
                if not hit or not n.isdigit():
                    raise VariantError(f"variant {v.name!r}: pair_condim needs GLOB:N matching a pair, got {a!r}")
                for p in hit:
                    p.condim = int(n)
            elif k == "pair_solref":
                glob, _, vals = a.rpartition(":")
                hit = [p for p in spec.pairs if fnmatch.fnmatch(p.name, glob)]
                try:
                    tc, dr = (float(x) for x in vals.split(","))
                except ValueError:
                    tc = dr = None
                if not hit or tc is None or not (tc > 0 and dr > 0):
                    raise VariantError(f"variant {v.name!r}: pair_solref needs GLOB:TC,DR (both > 0) "
                                       f"matching a pair, got {a!r}")
                for p in hit:
                    p.solref = [tc, dr]
            elif k == "limits_off":
                hit = [j for j in spec.joints if fnmatch.fnmatch(j.name, a)]
                if not hit:
                    raise VariantError(f"variant {v.name!r}: no joint matches {a!r}")
                for j in hit:
                    j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        m = robot.finish_model(spec.compile())  # what the robot sets after compiling, replayed
    else:
        m = copy.deepcopy(robot.mj_model)
    for k, a in v.edits:
        if k.startswith("opt."):
            field = k[4:]
            if field == "solver":
                table = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG}
            elif field == "cone":
                table = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
            else:
                table = None
            try:
                val = table[a.lower()] if table is not None else OPT_FIELDS[field](a)
            except (KeyError, ValueError):
                raise VariantError(f"variant {v.name!r}: bad value {a!r} for opt.{field}") from None
            setattr(m.opt, field, val)
        elif k == "inertia_scale":
            body, _, f = a.rpartition(":")
            try:
                bid = m.body(body).id
                f = float(f)
            except (KeyError, ValueError):
                raise VariantError(f"variant {v.name!r}: inertia_scale needs BODY:FACTOR with a body "
                                   f"of the model, got {a!r}") from None
            if not f > 0:
                raise VariantError(f"variant {v.name!r}: inertia_scale's factor must be > 0, got {f:g}")
            m.body_inertia[bid] *= f
        elif k == "torque_limit":
            n = _torque_limit(v, a)
            lim = m.actuator_ctrllimited.astype(bool)
            if not np.any(lim):
                raise VariantError(f"variant {v.name!r}: the model has no actuator with a ctrlrange")
            m.actuator_ctrlrange[lim] = [-n, n]
        elif k == "smooth_friction":
            _smooth_friction(robot, v, a)
            ids = np.asarray(robot.act_qvel)
            if not np.any(m.dof_frictionloss[ids] > 0):
                raise VariantError(f"variant {v.name!r}: the motor joints have no friction loss to move")
            m.dof_frictionloss[ids] = 0.0
        elif k == "frictionloss":
            try:
                val = float(a)
            except ValueError:
                raise VariantError(f"variant {v.name!r}: frictionloss needs a number, got {a!r}") from None
            on = m.dof_frictionloss > 0
            if not np.any(on):
                raise VariantError(f"variant {v.name!r}: the model has no friction loss to change")
            m.dof_frictionloss[on] = val
    return m


def _torque_limit(v: Variant, a: str) -> float:
    try:
        n = float(a)
    except ValueError:
        n = float("nan")
    if not n > 0:
        raise VariantError(f"variant {v.name!r}: torque_limit needs a number > 0, got {a!r}")
    return n


def _smooth_friction(robot, v: Variant, a: str) -> dict:
    if not hasattr(robot, "smooth_joint_friction"):
        raise VariantError(f"variant {v.name!r}: robot {robot.name!r} has no smooth joint friction")
    try:
        vals = [float(x) for x in a.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (1, 2) or not all(x > 0 for x in vals):
        raise VariantError(f"variant {v.name!r}: smooth_friction needs F or F,V (both > 0), got {a!r}")
    out = {"smooth_joint_friction": vals[0]}
    if len(vals) == 2:
        out["smooth_friction_speed"] = vals[1]
    return out


def apply(robot, v: Variant):
    """A copy of ``robot`` whose model is the variant's (its cached ``mj_model`` filled first)."""
    changes = {}
    for k, a in v.edits:
        if k == "torque_limit":
            if robot.motor is None or not hasattr(robot.motor, "torque_limit"):
                raise VariantError(f"variant {v.name!r}: robot {robot.name!r} has no motor model")
            changes["motor"] = dataclasses.replace(robot.motor, torque_limit=_torque_limit(v, a))
        elif k == "smooth_friction":
            changes.update(_smooth_friction(robot, v, a))
    try:
        clone = dataclasses.replace(robot, **changes)
    except ValueError as e:  # the robot refuses the change
        raise VariantError(f"variant {v.name!r}: {e}") from None
    clone.__dict__["mj_model"] = build_model(robot, v)
    return clone


def install(name: str, v: Variant):
    """Register the variant of robot ``name`` under the same name, for the CLI in this process."""
    from gaitjax import robots

    r = robots.get_robot(name)
    robots.ROBOTS[name] = apply(r, v)
    return robots.ROBOTS[name]


def constraint_rows(m) -> dict:
    """Constraint rows MJX allocates for ``m``: by type and in all (a fixed size per step)."""
    import numpy as np
    from mujoco import mjx

    d = mjx.make_data(m)
    ne = int(3 * np.sum(m.eq_type == 0) + 6 * np.sum(m.eq_type == 1) + np.sum(m.eq_type == 2))
    nf = int(np.sum(m.dof_frictionloss > 0))
    total = int(d.efc_J.shape[0]) if hasattr(d, "efc_J") else int(d._impl.efc_J.shape[0])
    return {"total": total, "equality": ne, "friction": nf, "limits+contacts": total - ne - nf}
