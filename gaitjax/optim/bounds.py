"""Box bounds per parameter through a smooth, periodic "fold" of the real line.

The optimisers search an unbounded *genotype* ``x`` in R^n; the cost function only ever sees the
*phenotype* ``y = to_pheno(x)``, which always lies in the box ``lo <= y <= hi``. This is the
approach of pycma's ``BoundTransform`` (sample freely, evaluate a transformed point, tell the
untransformed one); the transformation below is gaitjax's own, (F1)-(F2) (lettered tags are
gaitjax's equations, not a paper's).

Per coordinate with both bounds finite, range ``r = hi - lo`` and margin ``a = margin * r``
(``margin = 0.05``):

1. fold: the genotype axis is reflected back and forth onto the extended interval
   ``[lo - a, hi + a]`` of length ``L = r + 2a`` (a triangle wave of period 2L), giving ``u``
   (F1);
2. squash: ``y = u`` in the interior ``[lo + a, hi - a]``, and in the two margin zones

   ``y = lo + (u - (lo - a))^2 / (4a)``   for ``u < lo + a``,
   ``y = hi - (u - (hi + a))^2 / (4a)``   for ``u > hi - a``                            (F2).

``y`` is then continuous with a continuous first derivative (the quadratic meets the identity
with slope 1 at ``lo + a`` and has slope 0 at ``lo - a``, where the fold mirrors it), it is the
identity on 90 % of the range, so ``x0`` and ``sigma0`` keep their meaning there, and a minimum
*on* a bound becomes a smooth minimum of the genotype cost at ``lo - a`` instead of a point the
search can only approach. With one bound infinite, the margin is ``a = margin * max(1, |b|)``
and the axis is mirrored once at ``b -+ a`` instead of folded; with none, ``y = x``.

``to_geno`` is the inverse on the box (it returns the representative in ``[lo - a, hi + a]``).
Both functions take an ``xp`` module (``numpy`` or ``jax.numpy``), so the same code runs in the
host-side driver and inside a jitted, vmapped GPU loop.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from gaitjax.errors import UserError

#: width of the quadratic zone next to each bound, as a fraction of the range (see module doc)
MARGIN = 0.05


class Box(NamedTuple):
    """Per-coordinate bounds, ``(n,)`` float arrays; ``-inf`` / ``inf`` where a side is open.

    ``a_lo``/``a_hi`` are the margin widths (1.0 where the side is open, unused there).
    """

    lo: np.ndarray
    hi: np.ndarray
    a_lo: np.ndarray
    a_hi: np.ndarray

    @property
    def n(self) -> int:
        return int(self.lo.shape[0])


def _label(i: int, names: Sequence[str] | None) -> str:
    return f"{names[i]!r}" if names is not None else f"parameter {i}"


def make_box(bounds, n: int, names: Sequence[str] | None = None,
             margin: float = MARGIN) -> Box | None:
    """Validate ``bounds`` and build a :class:`Box` (``None`` for no bounds at all).

    Args:
      bounds: ``None``, or a pair ``(lo, hi)`` of scalars or length-``n`` sequences; ``None``,
        ``-inf`` and ``inf`` entries leave that side open.
      n: dimension.
      names: optional parameter names, used in error messages.

    Raises:
      UserError: a malformed pair, a length other than ``n``, a NaN, or ``lo >= hi``.
    """
    if bounds is None:
        return None
    try:
        lo_in, hi_in = bounds
    except (TypeError, ValueError):
        raise UserError("bounds must be a pair (lower, upper) of numbers or of one number "
                        "per parameter") from None

    def side(v, default: float, what: str) -> np.ndarray:
        if v is None:
            return np.full(n, default)
        vals = [default if e is None else e for e in np.ravel(np.asarray(v, dtype=object))]
        try:
            arr = np.asarray(vals, dtype=np.float64)
        except (TypeError, ValueError):
            raise UserError(f"bounds: the {what} bounds must be numbers, got {v!r}") from None
        if arr.size == 1:
            arr = np.full(n, float(arr[0]))
        if arr.shape != (n,):
            raise UserError(f"bounds: {arr.size} {what} bounds given for {n} parameters")
        return arr

    lo, hi = side(lo_in, -math.inf, "lower"), side(hi_in, math.inf, "upper")
    for i in range(n):
        if math.isnan(lo[i]) or math.isnan(hi[i]):
            raise UserError(f"bounds: {_label(i, names)} has a NaN bound")
        if lo[i] >= hi[i]:
            raise UserError(f"bounds: {_label(i, names)} has lower bound {lo[i]:g} >= upper "
                            f"bound {hi[i]:g}")
    if np.all(np.isinf(lo)) and np.all(np.isinf(hi)):
        return None
    both = np.isfinite(lo) & np.isfinite(hi)
    rng = np.where(both, hi - lo, 1.0)
    a_lo = np.where(both, margin * rng, margin * np.maximum(1.0, np.abs(np.where(np.isfinite(lo), lo, 0.0))))
    a_hi = np.where(both, margin * rng, margin * np.maximum(1.0, np.abs(np.where(np.isfinite(hi), hi, 0.0))))
    return Box(lo, hi, a_lo, a_hi)


def check_inside(box: Box | None, x, names: Sequence[str] | None = None, what: str = "x0"):
    """Raise :class:`UserError` if a point given by the user lies outside the box."""
    if box is None:
        return
    x = np.asarray(x, dtype=np.float64)
    for i in range(box.n):
        if not (box.lo[i] <= x[i] <= box.hi[i]):
            raise UserError(f"{what}: {_label(i, names)} = {x[i]:g} is outside its bounds "
                            f"[{box.lo[i]:g}, {box.hi[i]:g}]")


def to_pheno(box: Box | None, x, xp=np):
    """Genotype ``x`` (..., n) -> phenotype in the box (..., n), the fold (F1) then the squash
    (F2). Identity for ``box=None``."""
    if box is None:
        return x
    lo, hi = xp.asarray(box.lo), xp.asarray(box.hi)
    a_lo, a_hi = xp.asarray(box.a_lo), xp.asarray(box.a_hi)
    has_lo, has_hi = xp.isfinite(lo), xp.isfinite(hi)
    lo0, hi0 = xp.where(has_lo, lo, 0.0), xp.where(has_hi, hi, 0.0)  # finite stand-ins
    e_lo, e_hi = lo0 - a_lo, hi0 + a_hi  # ends of the extended interval
    # 1. (F1): fold onto [e_lo, e_hi] (both finite), or mirror once at the finite end
    length = xp.where(has_lo & has_hi, e_hi - e_lo, 1.0)
    t = xp.mod(x - e_lo, 2.0 * length)
    u_both = e_lo + xp.where(t > length, 2.0 * length - t, t)
    u_lo = xp.where(x < e_lo, 2.0 * e_lo - x, x)
    u_hi = xp.where(x > e_hi, 2.0 * e_hi - x, x)
    u = xp.where(has_lo & has_hi, u_both, xp.where(has_lo, u_lo, xp.where(has_hi, u_hi, x)))
    # 2. (F2): squash the margin zones quadratically (C^1 at both ends of each zone)
    y = u
    y = xp.where(has_lo & (u < lo0 + a_lo), lo0 + (u - e_lo) ** 2 / (4.0 * a_lo), y)
    y = xp.where(has_hi & (u > hi0 - a_hi), hi0 - (u - e_hi) ** 2 / (4.0 * a_hi), y)
    # rounding can leave y a few ulps outside: clip to the closed box
    return xp.clip(y, lo, hi)


def to_geno(box: Box | None, y, xp=np):
    """Phenotype ``y`` in the box -> the genotype in ``[lo - a, hi + a]`` that maps to it: (F2)
    inverted, (F1) the identity there."""
    if box is None:
        return y
    lo, hi = xp.asarray(box.lo), xp.asarray(box.hi)
    a_lo, a_hi = xp.asarray(box.a_lo), xp.asarray(box.a_hi)
    has_lo, has_hi = xp.isfinite(lo), xp.isfinite(hi)
    lo0, hi0 = xp.where(has_lo, lo, 0.0), xp.where(has_hi, hi, 0.0)
    y = xp.clip(y, lo, hi)
    x = y
    x = xp.where(has_lo & (y < lo0 + a_lo),
                 lo0 - a_lo + xp.sqrt(xp.maximum(4.0 * a_lo * (y - lo0), 0.0)), x)
    x = xp.where(has_hi & (y > hi0 - a_hi),
                 hi0 + a_hi - xp.sqrt(xp.maximum(4.0 * a_hi * (hi0 - y), 0.0)), x)
    return x
