"""Driving optimiser generators: one run (:func:`run_steps`) or several in lock step
(:func:`run_together`), one batched evaluation a round.

A driver generator (:func:`gaitjax.optim.driver.cmaes_steps`,
:func:`~gaitjax.optim.driver.nelder_mead_steps`) yields a population (k, n) and is sent its costs;
it returns an :class:`~gaitjax.optim.records.OptimizeResult` when it stops.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from gaitjax.optim.records import OptimizeResult

CostFn = Callable[[np.ndarray], Any]


def call_cost(cost_fn: CostFn, P: np.ndarray) -> np.ndarray:
    out = np.asarray(cost_fn(np.array(P, dtype=np.float64)), dtype=np.float64)
    if out.shape != (P.shape[0],):
        raise ValueError(f"cost_fn must return one cost per row: got shape {out.shape} for "
                         f"{P.shape[0]} rows")
    return out


def evaluate_rows(cost_fn: CostFn, P: np.ndarray, eval_batch: int | None = None) -> np.ndarray:
    """Costs of the rows of ``P`` (as ``cost_fn`` gives them; the generator that receives them
    turns non-finite ones into +inf, :func:`sent_costs`). With ``eval_batch``, ``cost_fn`` always
    gets exactly that many rows: ``P`` is cut into chunks and the last one is padded with copies
    of its last row, whose costs are dropped."""
    k = P.shape[0]
    if eval_batch is None or k == 0:
        out = call_cost(cost_fn, P) if k else np.zeros(0)
    else:
        parts = []
        for start in range(0, k, eval_batch):
            chunk = P[start:start + eval_batch]
            m = chunk.shape[0]
            if m < eval_batch:
                chunk = np.concatenate([chunk, np.repeat(chunk[-1:], eval_batch - m, axis=0)])
            parts.append(call_cost(cost_fn, chunk)[:m])
        out = np.concatenate(parts)
    return out


def sent_costs(costs, k: int) -> np.ndarray:
    """The costs sent into a generator, checked: one per row, non-finite -> +inf."""
    out = np.asarray(costs, dtype=np.float64).reshape(-1)
    if out.shape != (k,):
        raise ValueError(f"expected {k} costs for the {k} rows yielded, got shape "
                         f"{np.shape(costs)}")
    return np.where(np.isfinite(out), out, np.inf)


def run_steps(steps, evaluate: Callable[[np.ndarray], Any]) -> OptimizeResult:
    """Drive one optimiser generator (:func:`cmaes_steps`, :func:`nelder_mead_steps`):
    ``evaluate(P)`` returns the costs of the rows ``P`` it yields."""
    return run_together([steps], lambda pops, ids: [evaluate(pops[0])])[0]


def run_together(steps: Sequence, evaluate: Callable[[list], Sequence]) -> list[OptimizeResult]:
    """Drive several optimiser generators in lock step, one evaluation per round for all.

    Each round, every run still going yields its population; ``evaluate(populations, ids)``
    gets the list of them and the indices (into ``steps``) of the runs they belong to
    (finished runs are left out) and returns one cost array per population. Runs end independently (own
    budgets, restarts, tests); the rest go on. Independent CMA-ES runs (several seeds or start
    points, several outer grid points) so share one batched rollout, which a GPU needs to be
    used well.

    Returns:
      one :class:`OptimizeResult` per generator, in the order of ``steps``.
    """
    steps = list(steps)
    results: list[OptimizeResult | None] = [None] * len(steps)
    pending: dict[int, np.ndarray] = {}
    for i, g in enumerate(steps):
        try:
            pending[i] = next(g)
        except StopIteration as done:
            results[i] = done.value
    while pending:
        ids = list(pending)
        pops = [pending[i] for i in ids]
        out = list(evaluate(pops, ids))
        if len(out) != len(ids):
            raise ValueError(f"evaluate returned {len(out)} cost arrays for {len(ids)} populations")
        for i, c in zip(ids, out):
            try:
                pending[i] = steps[i].send(c)
            except StopIteration as done:
                results[i] = done.value
                del pending[i]
    return results  # type: ignore[return-value]
