"""The sweep grid: flat (C-order) indexing and per-rollout parameter arrays.

A spec with axes of sizes ``(n0, n1, ..., nk)`` describes ``n0 * n1 * ... * nk`` rollouts. They
are numbered in C order (the first axis varies slowest, the last fastest), the same order the
results file stores them in. A spec without axes has one rollout, flat index 0.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from gaitjax.errors import UserError
from gaitjax.sweep.spec import Spec, parse_number


def grid_params(spec: Spec, indices: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-rollout values of every parameter, ready to nest and feed to a batched rollout.

    Args:
      spec: the sweep.
      indices: optional flat indices (int array, shape ``(n,)``) of the rollouts wanted, e.g. the
        missing ones of a resumed sweep; default: all ``spec.size`` rollouts in order.

    Returns:
      ``{dotted name: float32 array of shape (n,)}`` for every parameter of ``spec.params``, in
      ParamSet order, with ``n = spec.size`` by default. Swept parameters vary over the grid,
      the others hold their fixed value or default, broadcast. Values are in each parameter's
      unit (``ParamSpec.unit``); choice parameters hold their numeric value.
    """
    if indices is None:
        flat = np.arange(spec.size, dtype=np.int64)
    else:
        flat = _check_indices(indices, spec.size)
    coords = np.unravel_index(flat, spec.shape) if spec.axes else ()
    swept = {ax.param: ax.values[c] for ax, c in zip(spec.axes, coords)}
    given = {k: v for k, v in spec.fixed.items() if k in spec.params} | swept
    return {name: np.broadcast_to(v, flat.shape).copy() if v.ndim == 0 else v
            for name, v in spec.params.fill(given, np.float32).items()}


def _check_indices(indices, size: int) -> np.ndarray:
    flat = np.asarray(indices)
    if flat.ndim != 1 or not (flat.size == 0 or np.issubdtype(flat.dtype, np.integer)):
        raise ValueError(f"flat indices must be a 1-D integer array, got {flat.dtype} {flat.shape}")
    flat = flat.astype(np.int64)
    if flat.size and (flat.min() < 0 or flat.max() >= size):
        raise ValueError(f"flat indices must lie in [0, {size}), got {flat.min()}..{flat.max()}")
    return flat


def unravel(flat_index: int, shape: Sequence[int]) -> tuple[int, ...]:
    """Grid index tuple (one int per axis) of a flat C-order index; ``()`` for no axes."""
    size = math.prod(shape)
    if not 0 <= int(flat_index) < size:
        raise ValueError(f"flat index {flat_index} out of range for grid of shape {tuple(shape)}")
    if not shape:
        return ()
    return tuple(int(i) for i in np.unravel_index(int(flat_index), tuple(shape)))


def ravel(index: Sequence[int], shape: Sequence[int]) -> int:
    """Flat C-order index of a grid index tuple (inverse of :func:`unravel`)."""
    if len(index) != len(shape):
        raise ValueError(f"index {tuple(index)} does not match grid shape {tuple(shape)}")
    if not shape:
        return 0
    return int(np.ravel_multi_index(tuple(int(i) for i in index), tuple(shape)))


def point(spec: Spec, flat_index: int) -> dict[str, float | str]:
    """Axis coordinates of one rollout: ``{axis name: value}`` (label for a choice axis)."""
    idx = unravel(flat_index, spec.shape)
    return {ax.param: (ax.labels[i] if ax.labels is not None else float(ax.values[i]))
            for ax, i in zip(spec.axes, idx)}


def resolve_axis_name(name: str, names: Sequence[str]) -> str:
    """The axis in ``names`` that ``name`` designates: a full dotted name or a unique leaf.

    ``"period"`` resolves to ``"ellipse.period"`` when no other axis ends in ``.period``.

    Raises:
      UserError: if ``name`` matches no axis or several.
    """
    if name in names:
        return name
    matches = [n for n in names if n.split(".", 1)[-1] == name]
    if len(matches) == 1:
        return matches[0]
    valid = ", ".join(names) if names else "none"
    if matches:
        raise UserError(f"axis name {name!r} is ambiguous: {', '.join(matches)}")
    raise UserError(f"unknown axis {name!r} (axes: {valid})")


def nearest_index(spec: Spec, values: Mapping[str, float | str]) -> int:
    """Flat index of the grid point nearest to the given axis coordinates.

    Args:
      spec: the sweep.
      values: axis name (dotted, or its leaf if unique) -> coordinate. Numeric axes take a
        number or a pi string (``"0.9pi"``), in the parameter's unit; choice axes take a label.
        Every axis with more than one point must be given; a size-1 axis may be left out.

    Returns:
      The flat C-order index. Each axis is snapped independently to its nearest value, which is
      the nearest grid point because the grid is a Cartesian product.

    Raises:
      UserError: unknown/ambiguous/repeated axis, missing axis, unknown label, bad number.
    """
    names = spec.axis_names
    given: dict[str, float | str] = {}
    for key, v in values.items():
        name = resolve_axis_name(key, names)
        if name in given:
            raise UserError(f"axis {name!r} given twice")
        given[name] = v
    missing = [ax.param for ax in spec.axes if ax.param not in given and ax.size > 1]
    if missing:
        raise UserError(f"no value given for axis{'es' if len(missing) > 1 else ''} "
                        f"{', '.join(missing)}")
    idx = []
    for ax in spec.axes:
        if ax.param not in given:
            idx.append(0)
            continue
        v = given[ax.param]
        if ax.labels is not None:
            if v not in ax.labels:
                raise UserError(f"axis {ax.param}: unknown value {v!r} "
                                f"(valid: {', '.join(ax.labels)})")
            idx.append(ax.labels.index(v))
        else:
            try:
                x = parse_number(v)
            except ValueError as e:
                raise UserError(f"axis {ax.param}: {e}") from None
            idx.append(int(np.argmin(np.abs(ax.values - x))))
    return ravel(idx, spec.shape)


def parse_point(text: str) -> dict[str, str]:
    """Parse ``"period=0.33,lag=0.9pi,symmetry=symmetric"`` into ``{name: value string}``.

    Values stay strings; :func:`nearest_index` interprets them per axis.

    Raises:
      UserError: for an item without ``=``, an empty name or value, or a repeated name.
    """
    out: dict[str, str] = {}
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise UserError(f"point {text!r}: expected name=value items separated by commas, "
                            f"got {item!r}")
        if key in out:
            raise UserError(f"point {text!r}: {key!r} given twice")
        out[key] = value
    return out
