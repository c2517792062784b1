"""Derivative-free optimisers of gait parameters: CMA-ES and Nelder-Mead in JAX.

Pure strategies (jittable, vmappable; static sizes in the constructor, hyper-parameters in a
``Params`` pytree passed to every call)::

    es = cmaes(n, popsize=None)            # gaitjax.optim.cmaes
    nm = nelder_mead(n, repeats=1)         # gaitjax.optim.nelder_mead
    state = es.init(x0, sigma0, params); X = es.ask(key, state, params)
    state = es.tell(state, X, costs, params)

Host-side drivers (termination, IPOP/BIPOP restarts, box bounds, the archive of every sample)::

    res = minimize(cost_fn, x0, sigma0, bounds=(lo, hi), restarts="bipop")
    res = minimize_nelder_mead(cost_fn, x0, step, repeats=2)
    runs = minimize_many(cost_fn, [dict(x0=x0, sigma0=0.3, seed=s) for s in range(8)])

The drivers are generators underneath (``cmaes_steps``, ``nelder_mead_steps``: they yield a
population and are sent its costs); ``run_together`` steps several of them in lock step, so that
independent runs share one batched rollout a generation.

``cost_fn`` evaluates a whole generation at once, ``(k, n) -> (k,)``; costs are minimised and
may be non-finite (a fallen gait ranks last).
"""

from gaitjax.optim.base import Strategy
from gaitjax.optim.bounds import Box, make_box, to_geno, to_pheno
from gaitjax.optim.cmaes import cmaes, default_params as cmaes_default_params, default_popsize
from gaitjax.optim.cmaes import Params as CMAESParams, State as CMAESState
from gaitjax.optim.driver import (Archive, GenerationInfo, History, OptimizeResult, Run,
                                  cmaes_steps, minimize, minimize_many, minimize_nelder_mead,
                                  nelder_mead_steps, run_steps, run_together)
from gaitjax.optim.nelder_mead import nelder_mead, default_params as nelder_mead_default_params
from gaitjax.optim.nelder_mead import Params as NelderMeadParams, State as NelderMeadState
from gaitjax.optim.termination import Termination
from gaitjax.optim._precision import x64

__all__ = [
    "Archive", "Box", "CMAESParams", "CMAESState", "GenerationInfo", "History",
    "NelderMeadParams", "NelderMeadState", "OptimizeResult", "Run", "Strategy", "Termination",
    "cmaes", "cmaes_default_params", "cmaes_steps", "default_popsize", "make_box", "minimize",
    "minimize_many", "minimize_nelder_mead", "nelder_mead", "nelder_mead_default_params",
    "nelder_mead_steps", "run_steps", "run_together", "to_geno", "to_pheno", "x64",
]
