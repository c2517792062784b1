"""A recorded rollout of one gait point: the point named by ``--at``, its trajectory and metrics.

A point is named by ``--at``: the spec's fixed values, then any parameter of the robot and gait
(a dotted name, or its leaf when unique: ``period``, ``lag``), numbers in the parameter's unit or
pi strings (``0.9pi``), choice labels (``symmetry=antisymmetric``). A swept parameter that
``--at`` does not name takes its axis's first value (said on stderr).

The same gait as the sweep's cell. A point on the spec's grid (every swept parameter at one of
its axis's values) is recorded with that cell's rollout key (its first replicate's, and that
replicate's ``[randomize]`` draws), so the recording starts as the sweep's rollout of the cell
did: the same initial velocity, the same noise. A point off the grid uses the key of cell 0.

Why the numbers can still differ from the sweep's in the last digits (or more): a recording is
one rollout compiled on its own, with its trajectory as an output, while the sweep evaluated
the cell inside a batched chunk (``chunk_per_device`` rollouts on ``n_devices`` devices, see
the file's root attributes). XLA compiles each batch shape and each program into other fused
kernels whose float32 operations round differently, and the contact dynamics amplify a
difference in the last bit, most where a gait is near a slip or a fall. Only the sweep's own
compiled chunk reproduces its numbers to the bit (a resume does: :mod:`gaitjax.runner`).
:data:`SAME_GAIT_NOTE` says so on the command line.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from gaitjax.errors import UserError


CONTACT_MARGIN = 0.002

#: what ``gaitjax diagram`` and ``render`` say after the metrics of a recording
SAME_GAIT_NOTE = ("a recording is one rollout compiled alone, the sweep evaluated the cell in a "
                  "batched chunk of another shape: XLA rounds the two differently and contacts "
                  "amplify it, so the sweep's numbers for this gait may differ in the last digits "
                  "(more near a slip or fall)")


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


def _named(spec, at: dict[str, str]) -> list[str]:
    """The dotted names ``at`` sets (its keys may be unique leaves)."""
    names = list(spec.params.names)
    out = []
    for k in at:
        m = [n for n in names if n == k or n.split(".", 1)[-1] == k]
        if len(m) == 1:
            out.append(m[0])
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


def grid_cell(spec, vals: dict[str, float]) -> int | None:
    """The flat index of the sweep cell at ``vals`` (every axis at one of its values), or None
    for a point off the grid (or an optimisation spec, whose rollouts are keyed otherwise)."""
    if getattr(spec, "free", ()):
        return None
    index = []
    for ax in spec.axes:
        v = np.asarray(ax.values, dtype=np.float64)
        hit = np.flatnonzero(np.isclose(v, vals[ax.param], rtol=1e-6, atol=1e-9))
        if hit.size == 0:
            return None
        index.append(int(hit[0]))
    return int(np.ravel_multi_index(index, spec.shape)) if index else 0


def record(spec, at: dict[str, str], batch: int = 1, *,
           values: dict[str, float] | None = None) -> Recording:
    """Record the rollout of ``spec`` at ``at`` (its trajectory and metrics); ``values``: the
    point's parameters already resolved by :func:`point_params`. A point of the grid is
    recorded with its sweep cell's key (module doc)."""
    from gaitjax.rollout import rollout_keys
    from gaitjax.registry import get_evaluator

    vals = dict(point_params(spec, at) if values is None else values)
    keys = rollout_keys(spec.seed, np.zeros(batch, np.int64))
    cell = grid_cell(spec, vals)
    if cell is not None:
        from gaitjax.sweep.grid import run_keys, run_params

        run = np.full(batch, cell * spec.n_replicates, np.int64)
        keys = run_keys(spec, run)
        named = set(_named(spec, at))
        for name, draw in run_params(spec, run[:1]).items():
            if name in spec.randomized_names and name not in named:
                vals[name] = float(draw[0])
    ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
    flat = {k: np.full(batch, v, np.float32) for k, v in vals.items()}
    import jax

    metrics, traj = ev.record(flat, keys)
    return Recording(robot=ev.robot, params=vals, t=ev.time, qpos=traj["qpos"][0],
                     feet=traj["feet"][0] if "feet" in traj else None,
                     metrics={k: v[0] for k, v in metrics.items()}, dt=ev.dt, gait=spec.gait,
                     q_des=traj["q_des"][0], gait_state=jax.tree.map(lambda v: v[0], traj["gait_state"]))
