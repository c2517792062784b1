"""Parameter and metric declarations shared by robots, gaits, sweeps and plots.

Every value a user can sweep or optimise is declared once as a :class:`ParamSpec` by the
component that owns it (a gait generator, the joint servo, a robot). A sweep addresses it by its
dotted name, ``"<component>.<name>"`` (for example ``ellipse.period`` or ``servo.kp``). Inside a
rollout the values live in a nested dict ``{component: {name: array}}``: a pytree whose leaves are
all traced, so changing any of them never recompiles.

Discrete choices (left/right symmetry) are declared with ``choices``: a mapping from the label a
user writes to the number the pure function receives. Their axes in HDF5 carry the labels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np


@dataclass(frozen=True)
class ParamSpec:
    """One sweepable parameter.

    Attributes:
      name: dotted name, ``component.leaf``.
      default: value used when a sweep neither fixes nor sweeps it (a number, or a choice label).
      unit: SI unit string for plots and HDF5 (``"s"``, ``"rad"``, ``"N m/rad"``, ``"1"``) that
        UDUNITS-2 parses (the CF conventions' units, checked by the test suite); a multiple of a
        robot's length or any other pure number is ``"1"``, its ``doc`` saying of what.
      lo, hi: closed bounds a value must respect (``None`` for unbounded).
      doc: one line for ``gaitjax params`` and error messages.
      choices: for a discrete parameter, label -> numeric value passed to the pure function.
      display: optional ``(scale, label)`` used by plots, e.g. ``(math.pi, "pi rad")``.
    """

    name: str
    default: float | str
    unit: str = "1"
    lo: float | None = None
    hi: float | None = None
    doc: str = ""
    choices: Mapping[str, float] | None = None
    display: tuple[float, str] | None = None

    @property
    def component(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def leaf(self) -> str:
        return self.name.split(".", 1)[1]

    def to_number(self, value) -> float:
        """Map a user value (number or choice label) to the float the pure function receives."""
        if self.choices is not None:
            if isinstance(value, str):
                if value not in self.choices:
                    raise ValueError(
                        f"{self.name}: unknown choice {value!r}; valid: {', '.join(self.choices)}")
                return float(self.choices[value])
            raise ValueError(f"{self.name}: expects one of {', '.join(map(repr, self.choices))}")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ValueError(f"{self.name}: expects a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{self.name}: value {value!r} is not finite")
        if self.lo is not None and v < self.lo:
            raise ValueError(f"{self.name}: value {v:g} is below its lower bound {self.lo:g}")
        if self.hi is not None and v > self.hi:
            raise ValueError(f"{self.name}: value {v:g} is above its upper bound {self.hi:g}")
        return v

    @property
    def default_number(self) -> float:
        return self.to_number(self.default)


@dataclass(frozen=True)
class MetricSpec:
    """One per-rollout output of the evaluation.

    ``kind`` is ``"float"`` (float32 dataset) or ``"flag"`` (int8 dataset, 0/1).
    ``lower_is_better`` tells plots and optimisers the sense; costs are always minimised.
    ``cost``: the metric is a cost that is inf for a failed rollout (CoT, f_e, ...), so a rollout
    found to hold NaN gets inf there, never a value an optimiser would prefer.
    """

    name: str
    unit: str  #: UDUNITS-2 unit string, as ParamSpec.unit (``"1"`` for a pure number)
    doc: str
    kind: str = "float"
    lower_is_better: bool = True
    cost: bool = False


def nest(flat: Mapping[str, object]) -> dict[str, dict[str, object]]:
    """``{"a.b": v}`` -> ``{"a": {"b": v}}`` (one level, as parameter names have)."""
    out: dict[str, dict[str, object]] = {}
    for k, v in flat.items():
        comp, leaf = k.split(".", 1)
        out.setdefault(comp, {})[leaf] = v
    return out


def flatten(nested: Mapping[str, Mapping[str, object]]) -> dict[str, object]:
    """Inverse of :func:`nest`."""
    return {f"{c}.{k}": v for c, d in nested.items() for k, v in d.items()}


@dataclass(frozen=True)
class ParamSet:
    """The ordered set of parameters an evaluation accepts."""

    specs: tuple[ParamSpec, ...] = field(default_factory=tuple)

    def __post_init__(self):
        names = [s.name for s in self.specs]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"duplicate parameter names: {sorted(dup)}")

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.specs]

    def __getitem__(self, name: str) -> ParamSpec:
        for s in self.specs:
            if s.name == name:
                return s
        raise KeyError(name)

    def __contains__(self, name: str) -> bool:
        return any(s.name == name for s in self.specs)

    def defaults(self) -> dict[str, float]:
        return {s.name: s.default_number for s in self.specs}

    def fill(self, flat: Mapping[str, object], dtype=np.float32) -> dict[str, np.ndarray]:
        """Every parameter's values, in this set's order: the one way defaults are filled in.

        Args:
          flat: ``{dotted name: value}``, each a scalar or an array (B,), in the parameter's
            unit; a choice as its label (``"antisymmetric"``, or an array of labels) or its
            number; names left out take ``default_number``.
          dtype: of the values returned (the evaluator's ``dtype``: float32 on a GPU).

        Returns:
          ``{dotted name: array}``: ``flat``'s values cast to ``dtype`` (no copy where they have
          it already), the defaults as 0-d arrays (callers broadcast them to the batch).

        Raises:
          KeyError: a name of ``flat`` that is not in this set.
          ValueError: a label that is not one of its parameter's choices.
        """
        unknown = set(flat) - set(self.names)
        if unknown:
            raise KeyError(f"unknown parameters {sorted(unknown)}")
        return {s.name: np.asarray(_labels_to_numbers(s, flat[s.name]) if s.name in flat
                                   else s.default_number, dtype=dtype) for s in self.specs}


def _labels_to_numbers(spec: ParamSpec, value):
    """A choice parameter's labels (a string, or an array or list holding some) as their
    numbers; any other value unchanged."""
    if spec.choices is None or not isinstance(value, (str, list, tuple, np.ndarray)):
        return value
    a = np.asarray(value, dtype=object) if not isinstance(value, np.ndarray) else value
    if a.dtype.kind not in "USO":
        return value
    return np.vectorize(lambda v: spec.to_number(v) if isinstance(v, str) else v,
                        otypes=[np.float64])(a)


@dataclass(frozen=True)
class ModelParam:
    """A sweepable override of mjx.Model fields: ``apply(mx, value) -> mx`` (pure, traced)."""

    spec: ParamSpec
    apply: Callable
