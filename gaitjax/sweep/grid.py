"""The sweep grid: flat (C-order) indexing and per-rollout parameter arrays.

A spec with axes of sizes ``(n0, n1, ..., nk)`` describes ``n0 * n1 * ... * nk`` cells. They
are numbered in C order (the first axis varies slowest, the last fastest), the same order the
results file stores them in. A spec without axes has one cell, flat index 0.

With ``[replicates] n`` each cell is evaluated ``n`` times: the rollouts are numbered in C order
over ``spec.run_shape = spec.shape + (n,)``, so rollout ``i`` is replicate ``i % n`` of cell
``i // n``, and the replicates of a cell lie next to each other (in the same chunks). Without
``[replicates]`` a rollout is its cell. :func:`run_params` and :func:`run_keys` give every
rollout's parameters and PRNG key from its run index alone, never from the chunking.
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


def run_params(spec: Spec, indices: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-rollout values of every parameter for run indices over ``spec.run_shape``
    (default: all ``spec.n_runs``): the cell's grid values (:func:`grid_params`) with each
    ``[randomize]`` parameter replaced by its draw for that rollout (:func:`randomized`)."""
    n = spec.n_replicates
    runs = (np.arange(spec.n_runs, dtype=np.int64) if indices is None
            else _check_indices(indices, spec.n_runs))
    out = grid_params(spec, runs // n)
    for name, v in randomized(spec, runs).items():
        out[name] = v.astype(np.float32)
    return out


def run_keys(spec: Spec, indices: np.ndarray | None = None) -> np.ndarray:
    """PRNG keys (uint32 (m, 2)) of run indices (default: all ``spec.n_runs``).

    Without ``[replicates]`` a rollout's key is ``rollout_keys(seed, cell)``, as ever. With
    them, replicate 0 of a cell keeps that key (a replicated sweep extends the single-draw map
    of the same spec and seed) and replicate ``r > 0`` folds ``r`` into it.
    """
    from gaitjax.rollout import replicate_keys, rollout_keys

    runs = (np.arange(spec.n_runs, dtype=np.int64) if indices is None
            else _check_indices(indices, spec.n_runs))
    if not spec.replicated:
        return np.asarray(rollout_keys(spec.seed, runs))
    n = spec.n_replicates
    return np.asarray(replicate_keys(spec.seed, runs // n, runs % n))


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser (Steele et al. 2014), elementwise on uint64: a counter-based hash,
    so the draw of any rollout is computed from its index alone."""
    with np.errstate(over="ignore"):
        z = x + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def _uniforms(seed: int, name: str, runs: np.ndarray, stream: int = 0) -> np.ndarray:
    """Uniform draws in [0, 1) (float64), one per run index, for parameter ``name``."""
    import zlib

    tag = np.uint64((int(seed) << 32) | zlib.crc32(f"{name}#{stream}".encode()))
    with np.errstate(over="ignore"):
        z = _splitmix64(_splitmix64(np.full(runs.shape, tag, np.uint64)) ^ runs.astype(np.uint64))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def randomized(spec: Spec, indices: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Each ``[randomize]`` parameter's draw (float64, one per run index; default all).

    Draws are a pure function of the spec seed, the parameter's name and the run index (a
    counter-based hash), so they never depend on the chunking or on a resume. Distributions:
    see :class:`gaitjax.sweep.spec.Randomized`; a normal draw is clipped to the parameter's
    range.
    """
    runs = (np.arange(spec.n_runs, dtype=np.int64) if indices is None
            else _check_indices(indices, spec.n_runs))
    return draws(spec.randomize, spec.seed, runs)


def draws(randomize, seed: int, runs: np.ndarray) -> dict[str, np.ndarray]:
    """The draws of ``[randomize]`` entries for any run numbers ``runs`` (int (m,)) under
    ``seed`` (:func:`randomized`; optimisations number their rollouts by archive row)."""
    runs = np.asarray(runs, dtype=np.int64)
    out = {}
    for r in randomize:
        u = _uniforms(seed, r.param, runs)
        if r.dist == "uniform":
            v = r.a + (r.b - r.a) * u
        elif r.dist == "loguniform":
            v = np.exp(np.log(r.a) + (np.log(r.b) - np.log(r.a)) * u)
        elif r.dist == "integers":
            v = r.a + np.minimum(np.floor(u * (r.b - r.a + 1)), r.b - r.a)
        elif r.dist == "choice":
            vals = np.asarray(r.values, np.float64)
            v = vals[np.minimum((u * len(vals)).astype(np.int64), len(vals) - 1)]
        else:  # normal: Box-Muller from two streams, clipped to the parameter's range
            u2 = _uniforms(seed, r.param, runs, stream=1)
            v = r.a + r.b * np.sqrt(-2.0 * np.log1p(-u)) * np.cos(2.0 * np.pi * u2)
            lo = -np.inf if r.spec is None or r.spec.lo is None else r.spec.lo
            hi = np.inf if r.spec is None or r.spec.hi is None else r.spec.hi
            v = np.clip(v, lo, hi)
        out[r.param] = v
    return out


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
