"""What the optimisation drivers keep: every sample (:class:`Archive`), one row a generation
(:class:`History`), each (re)start (:class:`Run`) and the result (:class:`OptimizeResult`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class Archive(NamedTuple):
    """Every evaluated sample, in evaluation order (N rows in total).

    Attributes:
      samples: (N, n) float64 phenotypes (the points given to ``cost_fn``).
      costs: (N,) float64 costs; non-finite costs are stored as ``+inf``.
      generation: (N,) int generation of the sample within its run (0-based).
      restart: (N,) int run index (0 for the first run).
    """

    samples: np.ndarray
    costs: np.ndarray
    generation: np.ndarray
    restart: np.ndarray


class History(NamedTuple):
    """One row per generation (G rows; for Nelder-Mead, per ask/tell step).

    Attributes:
      restart, generation: (G,) run index and generation within the run.
      evals: (G,) evaluations used so far, all runs together.
      popsize: (G,) rows evaluated in this generation.
      best, median: (G,) best and median cost of this generation.
      best_so_far: (G,) best cost over all runs so far.
      sigma: (G,) CMA-ES step size; Nelder-Mead: simplex diameter (max-norm, genotype).
      mean: (G, n) CMA-ES mean; Nelder-Mead: best vertex (phenotypes).
      condition: (G,) CMA-ES cond(C); Nelder-Mead: nan.
    """

    restart: np.ndarray
    generation: np.ndarray
    evals: np.ndarray
    popsize: np.ndarray
    best: np.ndarray
    median: np.ndarray
    best_so_far: np.ndarray
    sigma: np.ndarray
    mean: np.ndarray
    condition: np.ndarray


@dataclass(frozen=True)
class Run:
    """One (re)start: its regime (``"first"``, ``"ipop"``, ``"large"``, ``"small"``, ``"nm"``),
    population, initial step size (scalar), generations, evaluations, best cost, final mean
    (phenotype) and the reasons it stopped."""

    index: int
    regime: str
    popsize: int
    sigma0: float
    generations: int
    evals: int
    best_cost: float
    x_mean: np.ndarray
    stop: tuple[str, ...]


@dataclass(frozen=True)
class OptimizeResult:
    """What :func:`minimize` and :func:`minimize_nelder_mead` return.

    Attributes:
      x, cost: best sample evaluated (phenotype) and its cost (``inf`` if none was finite).
      x_mean: final mean (CMA-ES) or best vertex (Nelder-Mead) of the run that found ``x``.
      evals, generations: totals over all runs.
      stop: why the optimisation ended (the last run's reasons, then the global one if any).
      runs: one :class:`Run` per (re)start.
      archive, history: see :class:`Archive`, :class:`History`.
      wall_time: seconds.
      method: ``"cmaes"`` or ``"nelder_mead"``.
    """

    x: np.ndarray
    cost: float
    x_mean: np.ndarray
    evals: int
    generations: int
    stop: tuple[str, ...]
    runs: tuple[Run, ...]
    archive: Archive
    history: History
    wall_time: float
    method: str


class GenerationInfo(NamedTuple):
    """Passed to ``callback`` after every generation; return ``True`` to stop everything."""

    restart: int
    generation: int
    evals: int
    best_so_far: float
    popsize: int
    sigma: float


class Recorder:
    """Accumulates the archive and the history."""

    def __init__(self, n: int):
        self.n = n
        self.a: dict[str, list] = {k: [] for k in Archive._fields}
        self.h: dict[str, list] = {k: [] for k in History._fields}
        self.evals = 0
        self.best_cost = math.inf
        self.best_x: np.ndarray | None = None
        self.best_run = 0

    def samples(self, P, costs, generation: int, restart: int, track_best: bool = True):
        k = P.shape[0]
        self.a["samples"].append(np.array(P, dtype=np.float64).reshape(k, self.n))
        self.a["costs"].append(costs)
        self.a["generation"].append(np.full(k, generation, dtype=np.int64))
        self.a["restart"].append(np.full(k, restart, dtype=np.int64))
        self.evals += k
        if k and track_best:
            i = int(np.argmin(costs))
            if self.best_x is None or costs[i] < self.best_cost:
                self.best_cost = min(self.best_cost, float(costs[i]))
                self.best_x = np.array(P[i], dtype=np.float64)
                self.best_run = restart

    def row(self, restart, generation, popsize, costs, sigma, mean, condition):
        h = self.h
        h["restart"].append(restart)
        h["generation"].append(generation)
        h["evals"].append(self.evals)
        h["popsize"].append(popsize)
        h["best"].append(float(np.min(costs)) if len(costs) else math.inf)
        h["median"].append(float(np.median(costs)) if len(costs) else math.inf)
        h["best_so_far"].append(self.best_cost)
        h["sigma"].append(float(sigma))
        h["mean"].append(np.array(mean, dtype=np.float64))
        h["condition"].append(float(condition))

    def archive(self) -> Archive:
        a = self.a
        if not a["samples"]:
            return Archive(np.zeros((0, self.n)), np.zeros(0), np.zeros(0, np.int64),
                           np.zeros(0, np.int64))
        return Archive(*(np.concatenate(a[k]) for k in Archive._fields))

    def history(self) -> History:
        h = self.h
        out = {k: np.asarray(h[k]) for k in History._fields if k != "mean"}
        out["mean"] = np.stack(h["mean"]) if h["mean"] else np.zeros((0, self.n))
        return History(**out)
