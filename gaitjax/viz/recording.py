"""A recorded rollout of one gait point: the point named by ``--at``, its trajectory and metrics.

A point is named by ``--at``: the spec's fixed values, then any parameter of the robot and gait
(a dotted name, or its leaf when unique: ``period``, ``lag``), numbers in the parameter's unit or
pi strings (``0.9pi``), choice labels (``symmetry=antisymmetric``). A swept parameter that
``--at`` does not name takes its axis's first value (said on stderr).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from gaitjax.errors import UserError


CONTACT_MARGIN = 0.002


@dataclass
class Recording:
    """One recorded rollout."""

    robot: object
    params: dict  #: {dotted name: value} of every parameter
    t: np.ndarray  #: (T,) s, the end of each control tick
    qpos: np.ndarray  #: (T, nq)
    feet: np.ndarray | None  #: (T, n_legs, 3) foot centres, world frame
    metrics: dict
    dt: float
    gait: str | None = None  #: registry name of the gait (``"clock"``)
    q_des: np.ndarray | None = None  #: (T, nu) the joint targets the gait commanded
    gait_state: object = None  #: the gait's state after each tick, its fields (T, ...)


def parse_at(text: str | None) -> dict[str, str]:
    """``"period=0.33,lag=0.9pi"`` -> ``{"period": "0.33", "lag": "0.9pi"}``."""
    out: dict[str, str] = {}
    for item in filter(None, (s.strip() for s in (text or "").split(","))):
        if "=" not in item:
            raise UserError(f"--at: expected NAME=VALUE, got {item!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        if not k or not v:
            raise UserError(f"--at: expected NAME=VALUE, got {item!r}")
        out[k] = v
    return out


def point_params(spec, at: dict[str, str]) -> dict[str, float]:
    """Every parameter's value at the point ``at`` of ``spec`` (see module doc)."""
    from gaitjax.sweep.spec import parse_number

    params = spec.params
    names = list(params.names)
    vals = {s.name: float(s.default_number) for s in params.specs}
    vals.update(spec.fixed)
    given: dict[str, float] = {}
    for k, v in at.items():
        matches = [n for n in names if n == k or n.split(".", 1)[-1] == k]
        if len(matches) != 1:
            what = "ambiguous" if matches else "unknown"
            raise UserError(f"--at: {what} parameter {k!r} (valid: {', '.join(sorted(names))})")
        ps = params[matches[0]]
        try:
            x = v if ps.choices is not None else parse_number(v)
            given[ps.name] = float(ps.to_number(x))
        except ValueError as e:
            raise UserError(f"--at: {ps.name}: {e}") from None
    for ax in spec.axes:
        if ax.param not in given:
            shown = ax.labels[0] if ax.labels is not None else f"{ax.values[0]:g}"
            print(f"gaitjax: --at does not name {ax.param}: using its first value {shown}",
                  file=sys.stderr)
            given[ax.param] = float(ax.values[0])
    for fr in getattr(spec, "free", ()):
        given.setdefault(fr.param, fr.init)
    vals.update(given)
    return vals


def record(spec, at: dict[str, str], batch: int = 1) -> Recording:
    """Record the rollout of ``spec`` at ``at`` (its trajectory and metrics)."""
    from gaitjax.rollout import rollout_keys
    from gaitjax.registry import get_evaluator

    vals = point_params(spec, at)
    ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
    flat = {k: np.full(batch, v, np.float32) for k, v in vals.items()}
    import jax

    metrics, traj = ev.record(flat, rollout_keys(spec.seed, np.zeros(batch, np.int64)))
    return Recording(robot=ev.robot, params=vals, t=ev.time, qpos=traj["qpos"][0],
                     feet=traj["feet"][0] if "feet" in traj else None,
                     metrics={k: v[0] for k, v in metrics.items()}, dt=ev.dt, gait=spec.gait,
                     q_des=traj["q_des"][0], gait_state=jax.tree.map(lambda v: v[0], traj["gait_state"]))
