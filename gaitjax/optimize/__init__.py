"""``gaitjax optimize``: tune a spec's free parameters with CMA-ES or Nelder-Mead.

Three jobs, one module each: :mod:`~gaitjax.optimize.run` (the optimisations of every outer
point as one batched rollout a round, resumable by replay), the results file
(:mod:`gaitjax.store.optimization`) and :mod:`~gaitjax.optimize.report` (``gaitjax info``,
comparison with a grid).
"""

from gaitjax.optimize.report import compare_with_grid, evals_to_reach, info_lines
from gaitjax.optimize.run import (FAIL_RANK, OptimizeReport, instance_seed, outer_points,
                                  ranking_costs, run_optimize)
from gaitjax.store.optimization import (OptimizationData, PointResult, is_optimization_file,
                                        load_optimization, match_point)

__all__ = ["FAIL_RANK", "OptimizationData", "OptimizeReport", "PointResult", "compare_with_grid",
           "evals_to_reach", "info_lines", "instance_seed", "is_optimization_file",
           "load_optimization", "match_point", "outer_points", "ranking_costs", "run_optimize"]
