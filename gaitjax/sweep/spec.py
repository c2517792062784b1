"""The sweep spec: a TOML file naming a robot, a gait, fixed values and the grid axes.

Example::

    name = "minitaur-refined"        # optional; default: the file stem
    description = "Refined study"    # optional
    robot = "minitaur"               # or a robot description, "../models/examples/quad3.toml"
    gait = "ellipse"                 # (a path ending in .toml, relative to the spec's folder)
    duration = 5.0     # s, simulated time per rollout (> 0); default 5.0
    settle = 1.0       # s, metrics window starts here (0 <= settle < duration); default 1.0
    seed = 0           # int, 0 <= seed < 2**32; default 0

    [fixed]            # parameters that are not swept (nested tables or dotted keys)
    ellipse.a = 0.5
    servo.kp = 6.0

    [[axes]]
    param = "ellipse.symmetry"
    values = ["symmetric", "antisymmetric"]     # choice labels, or numbers

    [[axes]]
    param = "ellipse.period"
    linspace = [0.25, 1.0, 64]                   # start, stop, num (endpoint included)

    [[axes]]
    param = "ellipse.lag"
    linspace = [0, "2pi", 64]                    # "pi", "2pi", "0.5pi", "1.5*pi", "pi/2", "-pi"
    endpoint = false

The grid is the Cartesian product of the axes, flattened in C order (first axis slowest).
Every parameter neither fixed nor swept takes its :class:`~gaitjax.params.ParamSpec` default.

An optimisation spec (``gaitjax optimize``) adds free parameters and the optimiser's settings;
its ``[[axes]]``, if any, are the outer grid: one optimisation per grid point (e.g. one per
left/right symmetry)::

    [[free]]
    param = "ellipse.period"
    low = 0.25                 # box bounds, in the parameter's unit (pi strings allowed)
    high = 1.0
    init = 0.5                 # optional start; default the middle of [low, high]

    [[free]]
    param = "ellipse.lag"
    low = 0
    high = "2pi"

    [optimize]
    method = "cmaes"           # or "nelder-mead"
    metric = "cot"             # the metric minimised (costs are minimised everywhere)
    sigma0 = 0.25              # initial step, as a fraction of each free range
    max_evals = 1000           # rollouts per optimisation (per outer grid point)
    popsize = 0                # CMA-ES lambda; 0: 4 + floor(3 ln n)
    restarts = "none"          # CMA-ES: "none", "ipop" or "bipop"
    repeats = 1                # Nelder-Mead: trials averaged per vertex (the RHex seed uses 2)
    timeout = 0                # s of wall clock per optimisation; 0: none
    generations = 0            # generations per (re)start, after which a restart begins
                               # (CMA-ES; Nelder-Mead: iterations); 0: pycma's / scipy's default
    restart_from = "init"      # CMA-ES restarts start at init, or "random": uniform in the box
    instances = 1              # independent runs per outer point, evaluated together in one
                               # batch a round; max_evals is shared between them
    objective = "mean"         # with [replicates] n: a sample's cost from its n rollouts:
                               # "mean" (or "median") over the survivors times
                               # 1 + survival_penalty x (fraction failed), or "quantile" (failed
                               # rollouts +inf); max_evals counts samples (n rollouts each)
    quantile = 0.75
    survival_penalty = 1.0
    reevaluate = 32            # the best of each point is re-evaluated on this many fresh
                               # rollouts and reported with its interval (0: not)
    select = 1                 # > 1: each run's best is chosen among its `select` best samples
                               # by a re-evaluation, then re-evaluated again for the report
    starts = "box"             # Nelder-Mead's instances: the first at init, the others uniform
                               # in the box; or "perturbed": every run at init plus a Gaussian
                               # of sd perturb x range, clipped to the box, tangles re-drawn
    perturb = 0.1

The RHex seed's trial (robots with its criteria), a run between two lines; f_e, f_s and speed
are then the trial's, and a rollout that has not crossed the finish line when ``duration`` (the
time limit) is up fails (see :mod:`gaitjax.metrics.trial`)::

    [trial]
    distance = 8.0             # m between the start and finish lines (> 0)
    start = 0.5                # m from the initial position to the start line (a run-up)

Replicates and randomisation (any spec)::

    [replicates]
    n = 8                      # rollouts per cell (or optimiser sample), independent keys
    resamples = 2000           # bootstrap resamples of the per-cell intervals
    level = 0.95               # their confidence level

    [randomize]                # drawn afresh for every rollout
    ground.friction = [0.8, 1.2]              # uniform on [low, high]
    servo.kp = {normal = [20, 2]}             # mean, sd; clipped to the parameter's range
    servo.kd = {loguniform = [0.1, 1.0]}
    terrain.patch = {integers = [0, 999]}     # a fresh patch of bumps per rollout
    terrain.kind = {choice = ["linoleum", "grass"]}

Every mistake in a spec raises :class:`~gaitjax.errors.UserError` with a one-line message that
starts with the file name (``<spec>`` for text without a file).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Protocol

import numpy as np

from gaitjax.errors import UserError
from gaitjax.params import ParamSet, ParamSpec

#: Defaults of the optional top-level keys.
DEFAULT_DURATION = 5.0  # s
DEFAULT_SETTLE = 1.0  # s
DEFAULT_SEED = 0

#: Top-level keys a spec may have, and the keys of one ``[[axes]]`` entry.
TOP_KEYS = ("name", "description", "robot", "gait", "duration", "settle", "seed", "fixed", "axes",
            "free", "optimize", "replicates", "randomize", "trial")
#: ``[trial]`` keys and their defaults (m): the distance between the start and finish lines
#: (required) and the start line's distance ahead of the initial position (a run-up)
TRIAL_DEFAULTS = {"distance": None, "start": 0.5}
#: a trial that needs a faster average than this (m/s) to finish within the duration is refused
TRIAL_MAX_SPEED = 10.0
AXIS_KEYS = ("param", "values", "linspace", "endpoint")
#: Keys of one ``[[free]]`` entry and of the ``[optimize]`` table (an optimisation spec).
FREE_KEYS = ("param", "low", "high", "init")
METHODS = ("cmaes", "nelder-mead")
RESTARTS = ("none", "ipop", "bipop")
#: ``[optimize]`` keys and their defaults (sigma0: CMA-ES's step, or Nelder-Mead's initial
#: simplex edge, as a fraction of each free range; the RHex seed starts Nelder-Mead small).
OPTIMIZE_DEFAULTS = {"method": "cmaes", "metric": "cot", "sigma0": 0.25, "max_evals": 1000,
                     "popsize": 0, "restarts": "none", "repeats": 1, "timeout": 0.0,
                     "generations": 0, "restart_from": "init", "instances": 1,
                     "objective": "mean", "quantile": 0.75, "survival_penalty": 1.0,
                     "reevaluate": 32, "select": 1, "starts": "box", "perturb": 0.1}
#: where the ``instances`` Nelder-Mead runs of a point start: "box" (the first at init, the others
#: uniform in the box) or "perturbed" (every run at init perturbed, see gaitjax.optimize.run)
STARTS = ("box", "perturbed")
#: what a sample's replicates are reduced to (a spec with [replicates]; see
#: :func:`gaitjax.optimize.run.replicate_objective`)
OBJECTIVES = ("mean", "median", "quantile")
#: ``[optimize]`` keys that only specs setting them (to other than the default) carry in their
#: content, so that files of specs written before the keys existed keep their hash
_OPTIONAL_OPTIMIZE = ("instances", "objective", "quantile", "survival_penalty", "reevaluate", "starts",
                      "perturb", "select")

#: ``[replicates]`` keys and their defaults: rollouts per cell, bootstrap resamples of the
#: per-cell intervals, and their confidence level (see :mod:`gaitjax.stats`)
REPLICATES_DEFAULTS = {"n": 1, "resamples": 2000, "level": 0.95}
MAX_REPLICATES = 100_000
#: distributions of a ``[randomize]`` entry (a bare ``[low, high]`` is ``uniform``)
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")

_MAX_SEED = 2**32  # seeds feed jax.random.key, which takes a 32-bit seed in default (x32) mode

# [sign] [coefficient] [*] pi|π [/ denominator], e.g. "pi", "-2pi", "0.5 * pi", "3pi/4".
_PI_RE = re.compile(
    r"^\s*(?P<sign>[+-]?)\s*(?P<coef>(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?)?\s*\*?\s*(pi|π)"
    r"\s*(/\s*(?P<den>(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?))?\s*$", re.IGNORECASE)


def parse_number(x) -> float:
    """A finite float from an int/float or a string such as ``"0.25"``, ``"pi"``, ``"2pi"``,
    ``"0.5pi"``, ``"1.5*pi"``, ``"-pi"`` or ``"3pi/4"``.

    Raises:
      ValueError: for booleans, other types, unparsable strings and non-finite values.
    """
    if isinstance(x, bool):
        raise ValueError(f"expected a number, got {x!r}")
    if isinstance(x, (int, float, np.integer, np.floating)):
        v = float(x)
    elif isinstance(x, str):
        m = _PI_RE.match(x)
        if m:
            coef = float(m["coef"]) if m["coef"] else 1.0
            den = float(m["den"]) if m["den"] else 1.0
            if den == 0.0:
                raise ValueError(f"division by zero in {x!r}")
            v = (-1.0 if m["sign"] == "-" else 1.0) * coef * math.pi / den
        else:
            try:
                v = float(x)
            except ValueError:
                raise ValueError(
                    f"expected a number or a multiple of pi like '2pi' or '0.5*pi', got {x!r}"
                ) from None
    else:
        raise ValueError(f"expected a number, got {x!r}")
    if not math.isfinite(v):
        raise ValueError(f"{x!r} is not a finite number")
    return v


class Registry(Protocol):
    """What :func:`parse_spec` needs to know about robots and gaits."""

    def robots(self) -> list[str]: ...

    def gaits(self) -> list[str]: ...

    def param_set(self, robot: str, gait: str) -> ParamSet: ...


@dataclass(frozen=True, eq=False)
class Axis:
    """One grid axis.

    Attributes:
      param: dotted parameter name, e.g. ``"ellipse.period"``.
      values: float64 array, shape ``(size,)``: the numbers passed to the physics, in the
        parameter's unit (``spec.unit``). Read-only.
      labels: for a choice parameter, the label of each value (same length); else ``None``.
      spec: the :class:`ParamSpec` of ``param``.
    """

    param: str
    values: np.ndarray
    labels: tuple[str, ...] | None
    spec: ParamSpec

    @property
    def size(self) -> int:
        """Number of grid points along this axis."""
        return int(self.values.shape[0])

    @property
    def is_choice(self) -> bool:
        """Whether the axis enumerates labels of a choice parameter."""
        return self.labels is not None

    def coords(self) -> list:
        """The user-facing coordinate of each point: labels for a choice axis, else floats."""
        return list(self.labels) if self.labels is not None else [float(v) for v in self.values]


@dataclass(frozen=True)
class Free:
    """One free parameter of an optimisation: its box ``[low, high]`` and start ``init``."""

    param: str
    low: float
    high: float
    init: float
    spec: ParamSpec

    @property
    def span(self) -> float:
        return self.high - self.low


@dataclass(frozen=True)
class Optimize:
    """The ``[optimize]`` table (defaults in :data:`OPTIMIZE_DEFAULTS`)."""

    method: str = "cmaes"
    metric: str = "cot"
    sigma0: float = 0.25
    max_evals: int = 1000
    popsize: int = 0
    restarts: str = "none"
    repeats: int = 1
    timeout: float = 0.0
    generations: int = 0
    restart_from: str = "init"
    instances: int = 1
    objective: str = "mean"
    quantile: float = 0.75
    survival_penalty: float = 1.0
    reevaluate: int = 32
    select: int = 1
    starts: str = "box"
    perturb: float = 0.1

    def content(self) -> dict:
        return {k: getattr(self, k) for k in OPTIMIZE_DEFAULTS
                if k not in _OPTIONAL_OPTIMIZE or getattr(self, k) != OPTIMIZE_DEFAULTS[k]}


@dataclass(frozen=True)
class Replicates:
    """The ``[replicates]`` table: every grid cell (or optimiser sample) is evaluated ``n``
    times with independent PRNG keys (and independent draws of the ``[randomize]`` fields);
    ``resamples`` and ``level`` set the bootstrap intervals of the per-cell reductions."""

    n: int = 1
    resamples: int = 2000
    level: float = 0.95

    def content(self) -> dict:
        return {"n": self.n, "resamples": self.resamples, "level": self.level}


@dataclass(frozen=True)
class Randomized:
    """One ``[randomize]`` entry: a parameter drawn afresh for every rollout (every replicate
    of every cell), in its unit (choice parameters: by label).

    ``dist`` is one of :data:`DISTRIBUTIONS`: ``uniform`` on ``[a, b]``; ``loguniform`` on
    ``[a, b]`` (``0 < a``); ``normal`` with mean ``a`` and standard deviation ``b``, clipped to
    the parameter's range; ``integers``: uniform on the integers ``a..b`` (inclusive);
    ``choice``: uniform over ``values`` (numbers of choice labels, or plain numbers).
    """

    param: str
    dist: str
    a: float = 0.0
    b: float = 0.0
    values: tuple[float, ...] = ()
    labels: tuple[str, ...] | None = None
    spec: ParamSpec | None = None

    def content(self) -> dict:
        out = {"param": self.param, "dist": self.dist}
        if self.dist == "choice":
            out["values"] = [float(v) for v in self.values]
        else:
            out["a"], out["b"] = float(self.a), float(self.b)
        return out

    def describe(self) -> str:
        if self.dist == "choice":
            shown = self.labels if self.labels is not None else [f"{v:g}" for v in self.values]
            return f"{self.param} ~ choice({', '.join(map(str, shown))})"
        return f"{self.param} ~ {self.dist}({self.a:g}, {self.b:g})"


@dataclass(frozen=True, eq=False)
class Spec:
    """A validated sweep spec.

    Attributes:
      name, description: free text (not part of :meth:`content`).
      robot, gait: registry names.
      duration: simulated time per rollout, s (> 0).
      settle: start of the metrics window, s (``0 <= settle < duration``).
      seed: base random seed, ``0 <= seed < 2**32``.
      fixed: dotted name -> number (already mapped through ``ParamSpec.to_number``).
      axes: the grid axes, slowest first.
      params: every parameter the robot + gait evaluation accepts.
      text: the TOML text the spec was parsed from.
      path: the file it was read from, or ``None``.
      free: the free parameters of an optimisation spec (empty for a sweep).
      optimize: the optimiser settings (``None`` for a sweep).
      replicates: the ``[replicates]`` table, or ``None`` (one rollout per cell, no
        ``replicate`` dimension in the results: the single-draw layout).
      randomize: the ``[randomize]`` entries (per-rollout random parameters), sorted by name.
    """

    name: str
    description: str
    robot: str
    gait: str
    duration: float
    settle: float
    seed: int
    fixed: dict[str, float]
    axes: tuple[Axis, ...]
    params: ParamSet
    text: str
    path: str | None
    free: tuple[Free, ...] = ()
    optimize: Optimize | None = None
    replicates: Replicates | None = None
    randomize: tuple[Randomized, ...] = ()

    @property
    def n_replicates(self) -> int:
        """Rollouts per grid cell (1 without ``[replicates]``)."""
        return self.replicates.n if self.replicates is not None else 1

    @property
    def replicated(self) -> bool:
        """Whether results carry a ``replicate`` dimension (the spec has ``[replicates]``)."""
        return self.replicates is not None

    @property
    def run_shape(self) -> tuple[int, ...]:
        """Shape of the stored rollouts: the grid shape, plus ``(n,)`` when replicated."""
        return self.shape + ((self.replicates.n,) if self.replicates is not None else ())

    @property
    def n_runs(self) -> int:
        """Rollouts in all: grid cells x replicates."""
        return self.size * self.n_replicates

    def describe_size(self, what: str = "rollouts") -> str:
        """``grid 8 x 8 = 64 rollouts``, or ``grid 8 x 8 = 64 cells x 8 replicates = 512
        rollouts`` for a replicated spec."""
        grid = f"grid {' x '.join(map(str, self.shape)) or '1'} = {self.size}"
        if not self.replicated:
            return f"{grid} {what}"
        return f"{grid} cells x {self.n_replicates} replicates = {self.n_runs} {what}"

    @property
    def randomized_names(self) -> tuple[str, ...]:
        return tuple(r.param for r in self.randomize)

    @property
    def is_optimization(self) -> bool:
        """Whether the spec has ``[[free]]`` parameters (for ``gaitjax optimize``)."""
        return bool(self.free)

    @property
    def free_names(self) -> tuple[str, ...]:
        return tuple(f.param for f in self.free)

    def with_optimize(self, **changes) -> "Spec":
        """A copy with some ``[optimize]`` settings replaced (CLI overrides), re-validated."""
        import dataclasses

        if self.optimize is None:
            raise UserError(f"{self.path or '<spec>'}: not an optimisation spec (no [[free]])")
        opt = _parse_optimize({**self.optimize.content(), **changes}, self.params,
                              _failer(self.path))
        return dataclasses.replace(self, optimize=opt)

    def with_seed(self, seed: int) -> "Spec":
        """A copy with another base seed (CLI ``--seed``: independent repeats of a noisy study);
        the seed is part of :meth:`content`, so the results file records it."""
        import dataclasses

        def fail(msg: str):
            raise UserError(msg) from None

        return dataclasses.replace(self, seed=_check_seed(seed, "--seed", fail))

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape: one entry per axis (``()`` for a sweep without axes)."""
        return tuple(a.size for a in self.axes)

    @property
    def size(self) -> int:
        """Number of rollouts (1 for a sweep without axes)."""
        return math.prod(self.shape)

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Dotted parameter names of the axes, in grid order."""
        return tuple(a.param for a in self.axes)

    def axis(self, name: str) -> Axis:
        """The axis sweeping parameter ``name`` (KeyError if it is not swept)."""
        for a in self.axes:
            if a.param == name:
                return a
        raise KeyError(name)

    def content(self) -> dict:
        """A JSON-able dict of everything in the spec that determines the results.

        Keys: ``robot``, ``gait``, ``duration``, ``settle``, ``seed``, ``fixed`` (dotted name ->
        number), ``axes`` (list, in grid order, of ``{"param", "values", "labels"}``) and
        ``defaults`` (dotted name -> number for every parameter neither fixed nor swept, so that a
        changed default in the code also counts as a changed spec). Name, description, path and
        comments are left out.
        """
        swept = set(self.axis_names) | set(self.free_names)
        out = {
            "robot": self.robot,
            "gait": self.gait,
            "duration": float(self.duration),
            "settle": float(self.settle),
            "seed": int(self.seed),
            "fixed": {k: float(v) for k, v in sorted(self.fixed.items())},
            "axes": [{"param": a.param,
                      "values": [float(v) for v in a.values],
                      "labels": list(a.labels) if a.labels is not None else None}
                     for a in self.axes],
            "defaults": {s.name: float(s.default_number) for s in self.params.specs
                         if s.name not in swept and s.name not in self.fixed},
        }
        if self.free:  # only optimisation specs carry these keys (sweep hashes are unchanged)
            out["free"] = [{"param": f.param, "low": f.low, "high": f.high, "init": f.init}
                           for f in self.free]
            out["optimize"] = self.optimize.content()
        # only specs that use them carry these keys: single-draw files keep their hash
        if self.replicates is not None:
            out["replicates"] = self.replicates.content()
        if self.randomize:
            out["randomize"] = [r.content() for r in self.randomize]
        return out

    def content_json(self) -> str:
        """:meth:`content` as canonical JSON (sorted keys, no spaces, floats by ``repr``)."""
        return canonical_json(self.content())

    def content_hash(self) -> str:
        """SHA-256 hex digest of :meth:`content_json`."""
        return hashlib.sha256(self.content_json().encode("utf-8")).hexdigest()


def canonical_json(obj) -> str:
    """Canonical JSON text: sorted keys, compact separators, floats via ``repr``, no NaN/inf."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def holds_results_of(stored_hash, stored_content, spec: "Spec") -> bool:
    """Whether a results file written for a spec of hash ``stored_hash`` and :meth:`Spec.content`
    ``stored_content`` (None where unknown) holds ``spec``'s results: the same hash, or contents
    that differ only by ``defaults`` entries the file lacks. Those are parameters added to the
    code after the file was written; a parameter is added with the default that keeps the code's
    former behaviour (as every ``leg.*`` default is the MJCF model's own value), so the file's
    results are this spec's. A changed or removed default, or any other
    difference, still makes it another spec's file."""
    if stored_hash == spec.content_hash():
        return True
    if not isinstance(stored_content, Mapping):
        return False
    a = json.loads(canonical_json(dict(stored_content)))
    b = json.loads(canonical_json(spec.content()))
    da, db = a.pop("defaults", None), b.pop("defaults", None)
    if a != b or not isinstance(da, dict) or not isinstance(db, dict):
        return False
    return all(k in db and db[k] == v for k, v in da.items())


def diff_specs(a_content: Mapping, b_content: Mapping) -> list[str]:
    """Dotted keys in which two :meth:`Spec.content` dicts differ, sorted.

    Nested dicts are compared key by key (``"fixed.servo.kp"``, ``"defaults.servo.kd"``); axes
    are compared by parameter (``"axes.ellipse.period"`` when an axis is added, removed or its
    values/labels changed) and ``"axes.order"`` when the same axes come in another order.
    Both inputs are normalised through JSON first, so a dict loaded back from a file compares
    equal to the one it was written from.
    """
    a = json.loads(canonical_json(dict(a_content)))
    b = json.loads(canonical_json(dict(b_content)))
    out: list[str] = []
    _diff(a, b, "", out)
    return sorted(out)


def _diff(a, b, prefix: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            key = f"{prefix}{k}"
            if k not in a or k not in b:
                out.append(key)
            elif k == "axes" and not prefix:
                _diff_axes(a[k], b[k], out)
            else:
                _diff(a[k], b[k], key + ".", out)
    elif a != b:
        out.append(prefix.rstrip("."))


def _diff_axes(a, b, out: list[str]) -> None:
    if not (isinstance(a, list) and isinstance(b, list)):
        if a != b:
            out.append("axes")
        return
    amap = {ax.get("param"): ax for ax in a if isinstance(ax, dict)}
    bmap = {ax.get("param"): ax for ax in b if isinstance(ax, dict)}
    for p in sorted(set(amap) | set(bmap), key=str):
        if amap.get(p) != bmap.get(p):
            out.append(f"axes.{p}")
    if set(amap) == set(bmap) and list(amap) != list(bmap):
        out.append("axes.order")


# ----------------------------------------------------------------------------------------------
# Parsing


def load_spec(path, registry: Registry) -> Spec:
    """Read and validate the spec file at ``path`` (see :func:`parse_spec`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{path}: spec file not found") from None
    except IsADirectoryError:
        raise UserError(f"{path}: is a directory, not a spec file") from None
    except UnicodeDecodeError as e:
        raise UserError(f"{path}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise UserError(f"{path}: cannot read spec file ({e.strerror or e})") from None
    return parse_spec(text, registry, path=str(path))


def parse_spec(text: str, registry: Registry, path: str | None = None) -> Spec:
    """Parse and validate TOML spec text.

    Args:
      text: the TOML document.
      registry: provides ``robots()``, ``gaits()`` and ``param_set(robot, gait)``.
      path: file name used in error messages and for the default ``name`` (its stem).

    Raises:
      UserError: one line, ``"<path>: <problem>"``, for any mistake in the spec.
    """
    fail = _failer(path)

    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        fail(f"invalid TOML: {e}")

    unknown = sorted(set(doc) - set(TOP_KEYS))
    if unknown:
        fail(f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))} "
             f"(valid: {', '.join(TOP_KEYS)})")

    default_name = Path(path).stem if path is not None else "sweep"
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        fail(f"'name' must be a non-empty string, got {name!r}")
    description = doc.get("description", "")
    if not isinstance(description, str):
        fail(f"'description' must be a string, got {description!r}")

    robot = _robot(doc, registry.robots(), path, fail)
    gait = _choose(doc, "gait", registry.gaits(), fail)
    try:
        params = registry.param_set(robot, gait)
    except UserError as e:  # e.g. a gait that this robot cannot run
        fail(str(e))

    duration = _positive_seconds(doc.get("duration", DEFAULT_DURATION), "duration", fail)
    settle_raw = doc.get("settle", DEFAULT_SETTLE)
    settle = _seconds(settle_raw, "settle", fail)
    if settle < 0:
        fail(f"'settle' must be >= 0, got {settle:g}")
    if settle >= duration:
        dflt = "" if "settle" in doc else f" (default {DEFAULT_SETTLE:g} s)"
        fail(f"'settle' {settle:g} s{dflt} must be less than 'duration' {duration:g} s")

    seed = _check_seed(doc.get("seed", DEFAULT_SEED), "'seed'", fail)

    fixed = _parse_fixed(doc.get("fixed", {}), params, fail)
    if "trial" in doc:  # the seed's trial between two lines: fixed values of trial.*
        fixed.update(_parse_trial(doc["trial"], params, fixed, robot, duration, fail))
    axes = _parse_axes(doc.get("axes", []), params, fail)
    for ax in axes:
        if ax.param in fixed:
            fail(f"parameter {ax.param!r} is both fixed and swept; remove one of them")
    free = _parse_free(doc.get("free", []), params, fail)
    for f in free:
        if f.param in fixed:
            fail(f"parameter {f.param!r} is both fixed and free; remove one of them")
        if f.param in {a.param for a in axes}:
            fail(f"parameter {f.param!r} is both swept and free; remove one of them")
    if "optimize" in doc and not free:
        fail("an [optimize] table needs at least one [[free]] parameter")
    optimize = _parse_optimize(doc.get("optimize", {}), params, fail) if free else None
    replicates = _parse_replicates(doc["replicates"], fail) if "replicates" in doc else None
    randomize = _parse_randomize(doc.get("randomize", {}), params, fail)
    taken = {**{k: "fixed" for k in fixed}, **{a.param: "swept" for a in axes},
             **{f.param: "free" for f in free}}
    for r in randomize:
        if r.param in taken:
            fail(f"parameter {r.param!r} is both {taken[r.param]} and randomized; remove one of them")

    return Spec(name=name, description=description, robot=robot, gait=gait,
                duration=duration, settle=settle, seed=seed, fixed=fixed, axes=tuple(axes),
                params=params, text=text, path=path, free=tuple(free), optimize=optimize,
                replicates=replicates, randomize=tuple(randomize))


def _with_defaults(table, name: str, defaults: Mapping, fail, not_a_table: str) -> dict:
    """The ``[name]`` table's keys checked against ``defaults`` and filled from them."""
    if not isinstance(table, dict):
        fail(not_a_table)
    unknown = sorted(set(table) - set(defaults))
    if unknown:
        fail(f"[{name}]: unknown key{'s' if len(unknown) > 1 else ''} "
             f"{', '.join(map(repr, unknown))} (valid: {', '.join(defaults)})")
    return {**defaults, **table}


def _parse_trial(table, params: ParamSet, fixed, robot: str, duration: float, fail) -> dict[str, float]:
    """``[trial]``: ``distance`` (m, > 0) between the lines and the start line ``start`` (m)
    ahead of the initial position; the spec's ``duration`` is the time limit. Returns the fixed
    values of ``trial.distance`` and ``trial.start`` (:mod:`gaitjax.metrics.trial`)."""
    v = _with_defaults(table, "trial", TRIAL_DEFAULTS, fail,
                       f"'trial' must be a table ([trial] with distance = ...), got {table!r}")
    if "trial.distance" not in params:
        fail(f"[trial]: robot {robot!r} has no distance-gated trial (the robots measured by the RHex "
             "seed's criteria have one)")
    if v["distance"] is None:
        fail("[trial]: missing 'distance' (m between the start and finish lines, e.g. distance = 8.0)")
    out = {}
    for key in ("distance", "start"):
        name = f"trial.{key}"
        if name in fixed:
            fail(f"[trial]: {key!r} is also set as {name} in [fixed]; remove one of them")
        out[name] = _to_number(params[name], v[key], f"[trial] {key}", fail)
    if out["trial.distance"] <= 0:
        fail(f"[trial]: 'distance' must be > 0 m, got {out['trial.distance']:g}")
    need = (out["trial.distance"] + out["trial.start"]) / duration
    if need > TRIAL_MAX_SPEED:
        fail(f"[trial]: the finish line {out['trial.distance'] + out['trial.start']:g} m away needs "
             f"{need:.3g} m/s to be reached within 'duration' {duration:g} s (the time limit); "
             f"more than {TRIAL_MAX_SPEED:g} m/s")
    return out


def _parse_replicates(table, fail) -> Replicates:
    v = _with_defaults(table, "replicates", REPLICATES_DEFAULTS, fail,
                       f"'replicates' must be a table ([replicates] with n = ...), got {table!r}")

    def integer(key, lo, hi):
        x = v[key]
        if isinstance(x, bool) or not isinstance(x, int) or not lo <= x <= hi:
            fail(f"[replicates]: {key!r} must be an integer in [{lo}, {hi}], got {x!r}")
        return int(x)

    n = integer("n", 1, MAX_REPLICATES)
    resamples = integer("resamples", 100, 1_000_000)
    level = v["level"]
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level < 1:
        fail(f"[replicates]: 'level' must be a confidence level in (0, 1), got {level!r}")
    return Replicates(n=n, resamples=resamples, level=float(level))


def _parse_randomize(table, params: ParamSet, fail) -> list[Randomized]:
    """``[randomize]``: ``name = [low, high]`` (uniform) or ``name = {dist = [a, b]}``."""
    if not isinstance(table, dict):
        fail(f"'randomize' must be a table of parameter distributions, got {table!r}")
    out = []
    # a one-key table naming a distribution ({normal = [...]}) is a value, not a nesting
    flat = _flatten_table(table, is_value=lambda v: len(v) == 1 and next(iter(v)) in DISTRIBUTIONS)
    for name in sorted(flat):
        raw = flat[name]
        parent, _, leaf = name.rpartition(".")
        if name not in params and parent in params:  # {dist = [...]} with an unknown dist
            fail(f"[randomize] {parent}: unknown distribution {leaf!r} (valid: "
                 f"{', '.join(DISTRIBUTIONS)})")
        ps = _param(params, name, "[randomize]", fail)
        ctx = f"[randomize] {name}"
        if isinstance(raw, list):
            dist, arg = "uniform", raw
        elif isinstance(raw, dict) and len(raw) == 1:
            dist, arg = next(iter(raw.items()))
        else:
            fail(f"{ctx}: expected [low, high] or one of {{{', '.join(d + ' = [...]' for d in DISTRIBUTIONS)}}}, "
                 f"got {raw!r}")
        if dist not in DISTRIBUTIONS:
            fail(f"{ctx}: unknown distribution {dist!r} (valid: {', '.join(DISTRIBUTIONS)})")
        if not isinstance(arg, list):
            fail(f"{ctx}: {dist} takes a list, got {arg!r}")
        if dist == "choice":
            if len(arg) < 2:
                fail(f"{ctx}: choice needs at least two values, got {arg!r}")
            vals = [_to_number(ps, x, ctx, fail) for x in arg]
            if len(set(vals)) != len(vals):
                fail(f"{ctx}: choice lists a value twice")
            labels = tuple(arg) if ps.choices is not None else None
            out.append(Randomized(name, "choice", values=tuple(vals), labels=labels, spec=ps))
            continue
        if ps.choices is not None:
            fail(f"{ctx}: is a choice parameter; draw its labels with {{choice = "
                 f"[{', '.join(map(repr, ps.choices))}]}}")
        if len(arg) != 2:
            what = "[mean, sd]" if dist == "normal" else "[low, high]"
            fail(f"{ctx}: {dist} takes {what}, got {arg!r}")
        try:
            a, b = parse_number(arg[0]), parse_number(arg[1])
        except ValueError as e:
            fail(f"{ctx}: {e}")
        if dist == "normal":
            a = _to_number(ps, a, ctx, fail)
            if not b > 0:
                fail(f"{ctx}: normal standard deviation must be > 0, got {b:g}")
        else:
            if not a < b:
                fail(f"{ctx}: low ({a:g}) must be less than high ({b:g})")
            a, b = _to_number(ps, a, ctx, fail), _to_number(ps, b, ctx, fail)
            if dist == "loguniform" and a <= 0:
                fail(f"{ctx}: loguniform needs low > 0, got {a:g}")
            if dist == "integers" and (a != int(a) or b != int(b)):
                fail(f"{ctx}: integers takes integer bounds, got [{a:g}, {b:g}]")
        out.append(Randomized(name, dist, a=float(a), b=float(b), spec=ps))
    return out





def _check_seed(seed, what: str, fail) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < _MAX_SEED:
        fail(f"{what} must be an integer in [0, 2**32), got {seed!r}")
    return int(seed)


def _failer(path):
    where = path if path is not None else "<spec>"

    def fail(msg: str):
        raise UserError(f"{where}: {msg}") from None

    return fail


def _entries(entries, table: str, keys, params: ParamSet, fail):
    """``(i, entry, context, ParamSpec)`` of each ``[[table]]`` entry, its keys and parameter
    checked (``context`` names the entry in messages: ``axis #2 (ellipse.lag)``)."""
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        fail(f"'{table}' must be an array of tables ([[{table}]] entries)")
    word = "axis" if table == "axes" else table
    for i, entry in enumerate(entries, start=1):
        ctx = f"{word} #{i}"
        if isinstance(entry.get("param"), str):
            ctx += f" ({entry['param']})"
        unknown = sorted(set(entry) - set(keys))
        if unknown:
            fail(f"{ctx}: unknown key{'s' if len(unknown) > 1 else ''} "
                 f"{', '.join(map(repr, unknown))} (valid: {', '.join(keys)})")
        if "param" not in entry:
            fail(f"{ctx}: missing 'param' (valid: {', '.join(sorted(params.names))})")
        yield i, entry, ctx, _param(params, entry["param"], f"{word} #{i}", fail)


def _parse_free(entries, params: ParamSet, fail) -> list[Free]:
    out: list[Free] = []
    seen: dict[str, int] = {}
    for i, entry, ctx, ps in _entries(entries, "free", FREE_KEYS, params, fail):
        if ps.choices is not None:
            fail(f"{ctx}: is a choice parameter ({', '.join(ps.choices)}); sweep it as an "
                 "[[axes]] entry (one optimisation per choice) instead")
        if ps.name in seen:
            fail(f"{ctx}: parameter already free in free #{seen[ps.name]}")
        seen[ps.name] = i
        bounds = []
        for key in ("low", "high"):
            if key not in entry:
                fail(f"{ctx}: missing {key!r} (free parameters need box bounds)")
            try:
                v = parse_number(entry[key])
            except ValueError as e:
                fail(f"{ctx}: {key}: {e}")
            if not math.isfinite(v):
                fail(f"{ctx}: {key} must be finite, got {entry[key]!r}")
            bounds.append(_to_number(ps, v, ctx, fail))
        low, high = bounds
        if not low < high:
            fail(f"{ctx}: low ({low:g}) must be less than high ({high:g})")
        if "init" in entry:
            try:
                init = _to_number(ps, parse_number(entry["init"]), ctx, fail)
            except ValueError as e:
                fail(f"{ctx}: init: {e}")
            if not low <= init <= high:
                fail(f"{ctx}: init {init:g} is outside [low, high] = [{low:g}, {high:g}]")
        else:
            init = 0.5 * (low + high)
        out.append(Free(param=ps.name, low=float(low), high=float(high), init=float(init), spec=ps))
    return out


def _parse_optimize(table, params: ParamSet, fail) -> Optimize:
    from gaitjax.metrics import METRICS

    v = _with_defaults(table, "optimize", OPTIMIZE_DEFAULTS, fail,
                       f"'optimize' must be a table, got {table!r}")
    if v["method"] not in METHODS:
        fail(f"[optimize]: unknown method {v['method']!r} (valid: {', '.join(METHODS)})")
    floats = [m.name for m in METRICS if m.kind == "float"]
    if v["metric"] not in floats:
        fail(f"[optimize]: unknown metric {v['metric']!r} (valid: {', '.join(sorted(floats))})")
    if v["restart_from"] not in ("init", "random"):
        fail(f"[optimize]: unknown restart_from {v['restart_from']!r} (valid: init, random)")
    if v["restarts"] not in RESTARTS:
        fail(f"[optimize]: unknown restarts {v['restarts']!r} (valid: {', '.join(RESTARTS)})")

    def number(key, lo, integer=False, strict=True):
        x = v[key]
        ok = (not isinstance(x, bool) and isinstance(x, int if integer else (int, float))
              and math.isfinite(x) and (x > lo if strict else x >= lo))
        if not ok:
            kind = "an integer" if integer else "a number"
            fail(f"[optimize]: {key!r} must be {kind} {'>' if strict else '>='} {lo:g}, got {x!r}")
        return int(x) if integer else float(x)

    sigma0 = number("sigma0", 0.0)
    if sigma0 > 1:
        fail(f"[optimize]: 'sigma0' is a fraction of each free range and must be <= 1, got {sigma0:g}")
    popsize = number("popsize", 0, integer=True, strict=False)
    if popsize == 1:
        fail("[optimize]: 'popsize' must be 0 (default) or at least 2, got 1")
    max_evals = number("max_evals", 0, integer=True)
    instances = number("instances", 0, integer=True)
    if v["objective"] not in OBJECTIVES:
        fail(f"[optimize]: unknown objective {v['objective']!r} (valid: {', '.join(OBJECTIVES)})")
    quantile = number("quantile", 0.0)
    if quantile >= 1:
        fail(f"[optimize]: 'quantile' must lie in (0, 1), got {quantile:g}")
    penalty = number("survival_penalty", 0.0, strict=False)
    reevaluate = number("reevaluate", 0, integer=True, strict=False)
    select = number("select", 0, integer=True)
    if select > 1 and reevaluate == 0:
        fail(f"[optimize]: 'select' = {select} chooses each run's best by re-evaluating it and needs "
             "'reevaluate' > 0")
    if v["starts"] not in STARTS:
        fail(f"[optimize]: unknown starts {v['starts']!r} (valid: {', '.join(STARTS)})")
    if v["starts"] == "perturbed" and v["method"] != "nelder-mead":
        fail("[optimize]: starts = \"perturbed\" is for method = \"nelder-mead\" (CMA-ES samples around "
             "init already)")
    perturb = number("perturb", 0.0)
    if perturb > 1:
        fail(f"[optimize]: 'perturb' is a fraction of each free range and must be <= 1, got {perturb:g}")
    if instances > max_evals:
        fail(f"[optimize]: 'instances' ({instances}) exceeds 'max_evals' ({max_evals}): "
             "each run needs rollouts of its own")
    return Optimize(method=v["method"], metric=v["metric"], sigma0=sigma0,
                    max_evals=max_evals, popsize=popsize,
                    restarts=v["restarts"], repeats=number("repeats", 0, integer=True),
                    timeout=number("timeout", 0.0, strict=False),
                    generations=number("generations", 0, integer=True, strict=False),
                    restart_from=v["restart_from"], instances=instances,
                    objective=v["objective"], quantile=quantile, survival_penalty=penalty,
                    reevaluate=reevaluate, select=select, starts=v["starts"], perturb=perturb)


def _robot(doc: dict, valid: list[str], path: str | None, fail) -> str:
    """A registry name, or a robot description file (``*.toml``): resolved against the spec's
    folder (the working directory for text without a file) and returned as an absolute path."""
    v = doc.get("robot")
    if isinstance(v, str) and v.endswith(".toml"):
        p = ((Path(path).parent if path is not None else Path.cwd()) / v).resolve()
        if not p.is_file():  # a copied example spec: the shipped model its path points into
            from gaitjax.shipped import shipped_model

            p = shipped_model(v) or p
        if not p.is_file():
            fail(f"robot description {v!r} not found ({p} is not a file)")
        return str(p)
    return _choose(doc, "robot", valid, fail)


def _choose(doc: dict, key: str, valid: list[str], fail) -> str:
    if key not in doc:
        fail(f"missing {key!r} (valid: {', '.join(sorted(valid))})")
    v = doc[key]
    if not isinstance(v, str) or v not in valid:
        fail(f"unknown {key} {v!r} (valid: {', '.join(sorted(valid))})")
    return v


def _seconds(v, key: str, fail) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        fail(f"{key!r} must be a number of seconds, got {v!r}")
    return float(v)


def _positive_seconds(v, key: str, fail) -> float:
    s = _seconds(v, key, fail)
    if s <= 0:
        fail(f"{key!r} must be > 0 s, got {s:g}")
    return s


def _flatten_table(table: Mapping, prefix: str = "", is_value=lambda v: False) -> dict[str, Any]:
    """``{"servo": {"kp": 6}}`` (nested TOML tables / dotted keys) -> ``{"servo.kp": 6}``; a
    table for which ``is_value`` holds is kept as a value."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not is_value(v):
            out.update(_flatten_table(v, key + ".", is_value))
        else:
            out[key] = v
    return out


def _param(params: ParamSet, name, context: str, fail) -> ParamSpec:
    if not isinstance(name, str) or name not in params:
        fail(f"unknown parameter {name!r} in {context} (valid: {', '.join(sorted(params.names))})")
    return params[name]


def _to_number(ps: ParamSpec, value, context: str, fail) -> float:
    """A user value (label, number or pi string) -> the float passed to the physics."""
    try:
        if ps.choices is None and isinstance(value, str):
            value = parse_number(value)
        return ps.to_number(value)
    except ValueError as e:
        detail = str(e).removeprefix(f"{ps.name}: ")
        fail(f"{context}: {detail}" if ps.name in context else f"{context} {ps.name}: {detail}")


def _parse_fixed(table, params: ParamSet, fail) -> dict[str, float]:
    if not isinstance(table, dict):
        fail(f"'fixed' must be a table of parameter values, got {table!r}")
    out: dict[str, float] = {}
    for name, value in _flatten_table(table).items():
        ps = _param(params, name, "[fixed]", fail)
        out[name] = _to_number(ps, value, "[fixed]", fail)
    return out


def _parse_axes(entries, params: ParamSet, fail) -> list[Axis]:
    axes: list[Axis] = []
    seen: dict[str, int] = {}
    for i, entry, ctx, ps in _entries(entries, "axes", AXIS_KEYS, params, fail):
        if ps.name in seen:
            fail(f"{ctx}: parameter already swept by axis #{seen[ps.name]}")
        seen[ps.name] = i
        has_values, has_lin = "values" in entry, "linspace" in entry
        if has_values == has_lin:
            fail(f"{ctx}: give exactly one of 'values' or 'linspace'")
        endpoint = entry.get("endpoint", True)
        if not isinstance(endpoint, bool):
            fail(f"{ctx}: 'endpoint' must be true or false, got {endpoint!r}")

        if has_values:
            if "endpoint" in entry:
                fail(f"{ctx}: 'endpoint' applies only to 'linspace'")
            raw = entry["values"]
            if not isinstance(raw, list):
                fail(f"{ctx}: 'values' must be a list, got {raw!r}")
            if not raw:
                fail(f"{ctx}: 'values' is empty")
            values = [_to_number(ps, v, ctx, fail) for v in raw]
            labels = tuple(raw) if ps.choices is not None else None
        else:
            if ps.choices is not None:
                fail(f"{ctx}: is a choice parameter; list its labels with values = "
                     f"[{', '.join(map(repr, ps.choices))}]")
            lin = entry["linspace"]
            if not isinstance(lin, list) or len(lin) != 3:
                fail(f"{ctx}: 'linspace' must be [start, stop, num], got {lin!r}")
            try:
                start, stop = parse_number(lin[0]), parse_number(lin[1])
            except ValueError as e:
                fail(f"{ctx}: linspace: {e}")
            num = lin[2]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                fail(f"{ctx}: linspace num must be an integer >= 1, got {num!r}")
            grid = np.linspace(start, stop, num, endpoint=endpoint)
            values = [_to_number(ps, float(v), ctx, fail) for v in grid]
            labels = None

        arr = np.asarray(values, dtype=np.float64)
        shown = list(labels) if labels is not None else [f"{v:g}" for v in arr.tolist()]
        order = np.argsort(arr, kind="stable")
        rep = np.flatnonzero(np.diff(arr[order]) == 0)
        if rep.size:
            first, second = shown[order[rep[0]]], shown[order[rep[0] + 1]]
            same = (f"{first!r} appears twice" if first == second
                    else f"{first!r} and {second!r} are the same value")
            fail(f"{ctx}: {same}; each grid point must be distinct")
        arr.flags.writeable = False
        axes.append(Axis(param=ps.name, values=arr, labels=labels, spec=ps))
    return axes
