r"""CMA-ES, the (mu/mu_w, lambda) Covariance Matrix Adaptation Evolution Strategy, as pure functions.

Reference [H16]: N. Hansen, *The CMA Evolution Strategy: A Tutorial*, arXiv:1604.00772 (2016).
A tag such as ``Hansen (2016) eq. (44)`` below names that equation of [H16]; the algorithm is
its Appendix A (the Minitaur seed's Algorithm 1 is the same loop: sample, sort, recombine the
mean, update p_sigma, p_c, C, sigma).
Costs are **minimised**. One generation, with ``y_{i:lambda}`` the i-th best step:

.. math::

   z_k &\sim N(0, I),\quad y_k = B D z_k \sim N(0, C),\quad x_k = m + \sigma y_k
        && \text{Hansen (2016) eqs. (38)-(40)} \\
   \langle y\rangle_w &= \textstyle\sum_{i=1}^{\mu} w_i\, y_{i:\lambda},\quad
        m \leftarrow m + c_m \sigma \langle y\rangle_w && \text{Hansen (2016) eqs. (41), (42)} \\
   p_\sigma &\leftarrow (1-c_\sigma) p_\sigma + \sqrt{c_\sigma(2-c_\sigma)\mu_{eff}}\;
        C^{-1/2}\langle y\rangle_w && \text{Hansen (2016) eq. (43)} \\
   \sigma &\leftarrow \sigma \exp\!\Big(\tfrac{c_\sigma}{d_\sigma}
        \Big(\tfrac{\|p_\sigma\|}{E\|N(0,I)\|} - 1\Big)\Big) && \text{Hansen (2016) eq. (44)} \\
   p_c &\leftarrow (1-c_c) p_c + h_\sigma \sqrt{c_c(2-c_c)\mu_{eff}}\;\langle y\rangle_w
        && \text{Hansen (2016) eq. (45)} \\
   w_i^\circ &= w_i \cdot \big(1 \text{ if } w_i \ge 0 \text{ else }
        n / \|C^{-1/2} y_{i:\lambda}\|^2\big) && \text{Hansen (2016) eq. (46)} \\
   C &\leftarrow \big(1 + c_1\delta(h_\sigma) - c_1 - c_\mu \textstyle\sum_j w_j\big) C
        + c_1 p_c p_c^T + c_\mu \textstyle\sum_{i=1}^{\lambda} w_i^\circ y_{i:\lambda}
        y_{i:\lambda}^T && \text{Hansen (2016) eq. (47)}

with the default strategy parameters of [H16]'s Table 1, Hansen (2016) eqs. (48)-(58), set in
:func:`default_params` (each formula and its rationale is written where it is set). The negative
weights (``active=True``, the default of [H16] and of pycma) use the worst half of the
population to shrink the variance in bad directions.

Layout, after optax and evosax: :func:`cmaes` takes the static sizes (dimension ``n``,
population ``lambda``, parent number ``mu``) and returns a :class:`~gaitjax.optim.base.Strategy`
of pure functions; hyper-parameters live in a :class:`Params` pytree passed to every call (so a
vmapped sweep over, say, ``c_1`` is one compiled function), and the evolving arrays in
:class:`State`. ``ask`` is pure sampling; ``tell`` does the whole update and the
eigendecomposition ``C = B D^2 B^T`` every generation (O(n^3) per generation, negligible next to
a batch of rollouts for the n <= 50 of gait parameters).

Non-finite costs: ``tell`` reads ``nan``/``inf``/``-inf`` as ``+inf``. Selection is by rank only,
so such samples rank last (ties among them broken by sample index, which is random: an unbiased,
"neutral" order) and their cost values never enter the arithmetic. If the best cost equals the
cost of rank ``ceil(0.7 lambda)`` (a flat fitness, for example a generation of fallen gaits),
sigma is additionally multiplied by ``exp(0.2 + c_sigma / d_sigma)``, the escape rule of the
reference implementation in [H16] Appendix C.

Differences from pycma 4.6 (its defaults were read, not copied): the weights, mu_eff, c_c, c_1 and
c_mu are equal (tested); c_sigma and d_sigma follow Hansen (2016) eq. (55) where pycma uses its
own CSA constants; pycma decomposes C lazily, mirrors samples when lambda < 6, and treats bounds and
``conditioncov_alleviate`` its own way. Evaluations to reach 1e-8 agree within about 1.2x
(``benchmarks/bench_optim.py``).

Example (``jit`` and ``vmap`` over 4 independent runs on the sphere)::

    import jax, jax.numpy as jnp
    from gaitjax.optim import cmaes
    es = cmaes(n=3)
    params = es.default_params()
    states = jax.vmap(es.init, in_axes=(0, None, None))(jnp.ones((4, 3)), 0.5, params)
    ask, tell = jax.jit(jax.vmap(es.ask, (0, 0, None))), jax.jit(jax.vmap(es.tell, (0, 0, 0, None)))
    for g in range(100):
        keys = jax.random.split(jax.random.PRNGKey(g), 4)
        X = ask(keys, states, params)                 # (4, lambda, n): one batched evaluation
        states = tell(states, X, jnp.sum(X**2, -1), params)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gaitjax.errors import UserError
from gaitjax.optim.base import Strategy


class Params(NamedTuple):
    """CMA-ES hyper-parameters (a pytree of arrays; see :func:`default_params` for formulas).

    Attributes:
      weights: (lambda,) recombination weights w_i, sorted best first: positive and summing to 1
        for i <= mu, negative (active CMA) or zero after, Hansen (2016) eq. (53).
      mu_eff: variance-effective selection mass of the positive weights, Hansen (2016) eq. (8).
      c_m: learning rate of the mean, Hansen (2016) eq. (54).
      c_sigma, d_sigma: cumulation constant and damping of the step-size path,
        Hansen (2016) eq. (55).
      c_c: cumulation constant of the rank-one path, Hansen (2016) eq. (56).
      c_1, c_mu: learning rates of the rank-one and rank-mu updates, Hansen (2016) eqs. (57), (58).
      chi_n: E||N(0, I)|| for this n (page 28 of [H16]).
      h_sigma_coef: ``1.4 + 2 / (n + 1)``, the h_sigma stall threshold factor (page 28).
      max_log_sigma_step: upper cap on the exponent of Hansen (2016) eq. (44) per generation.
      flat_log_sigma_step: extra ``log(sigma)`` increase on a flat fitness (plus c_sigma/d_sigma).

    To change a value without recompiling, keep the leaf's dtype:
    ``p._replace(c_1=jnp.asarray(0.01, p.c_1.dtype))`` (a bare Python float is weakly typed, and
    ``jit`` traces again for it).
    """

    weights: jax.Array
    mu_eff: jax.Array
    c_m: jax.Array
    c_sigma: jax.Array
    d_sigma: jax.Array
    c_c: jax.Array
    c_1: jax.Array
    c_mu: jax.Array
    chi_n: jax.Array
    h_sigma_coef: jax.Array
    max_log_sigma_step: jax.Array
    flat_log_sigma_step: jax.Array


class State(NamedTuple):
    """Everything that evolves; all arrays (the genotype space when bounds are in use).

    Attributes:
      mean: (n,) distribution mean m.
      sigma: () step size.
      C: (n, n) covariance matrix (symmetric positive definite).
      B, D: eigenvectors (n, n) and square roots of the eigenvalues (n,) of C, ``C = B D^2 B^T``.
      p_sigma, p_c: (n,) evolution paths of the step size and of the covariance.
      generation: () int32, generations told so far (g of [H16]).
      evals: () int32, costs told so far.
      best_x, best_cost: (n,), () the best sample told so far (``best_cost = inf`` before any).
    """

    mean: jax.Array
    sigma: jax.Array
    C: jax.Array
    B: jax.Array
    D: jax.Array
    p_sigma: jax.Array
    p_c: jax.Array
    generation: jax.Array
    evals: jax.Array
    best_x: jax.Array
    best_cost: jax.Array


def default_popsize(n: int) -> int:
    """lambda = 4 + floor(3 ln n), Hansen (2016) eq. (48): grows slowly with n; a larger lambda
    makes the search more global (IPOP doubles it) at the price of more evaluations per generation."""
    return 4 + int(math.floor(3.0 * math.log(n)))


def default_params(n: int, popsize: int | None = None, mu: int | None = None,
                   active: bool = True, dtype=None) -> Params:
    """The default strategy parameters of [H16]'s Table 1, Hansen (2016) eqs. (48)-(58), for
    dimension ``n``.

    Args:
      n: dimension (>= 1).
      popsize: lambda (>= 2); default ``4 + floor(3 ln n)``, Hansen (2016) eq. (48).
      mu: number of parents with positive weight; default ``floor(lambda / 2)``,
        Hansen (2016) eq. (48).
      active: use negative weights for the worst ``lambda - mu`` samples (active CMA, default).
      dtype: float dtype of the leaves; default JAX's default float (float64 under :func:`x64`).
    """
    lam = default_popsize(n) if popsize is None else int(popsize)
    mu = lam // 2 if mu is None else int(mu)  # Hansen (2016) eq. (48)
    _check_sizes(n, lam, mu)
    i = np.arange(1, lam + 1, dtype=np.float64)
    # Hansen (2016) eq. (49): w'_i = ln((lambda + 1)/2) - ln i, log-decreasing: the best get most
    # weight, and the weights are positive exactly for the better half (for the default mu). A user-set mu
    # keeps the log shape over its own parents: ln(mu + 1/2) - ln i.
    w_prime = np.log((lam + 1) / 2.0) - np.log(i)
    pos = np.where(i <= mu, np.log(mu + 0.5) - np.log(i), 0.0)
    neg = np.where(i > mu, np.minimum(w_prime, 0.0), 0.0)
    mu_eff = pos.sum() ** 2 / (pos**2).sum()  # Hansen (2016) eq. (8), in [1, mu]
    mu_eff_neg = neg.sum() ** 2 / (neg**2).sum() if np.any(neg < 0) else 0.0
    # Hansen (2016) eq. (57): c_1 = alpha_cov / ((n + 1.3)^2 + mu_eff), alpha_cov = 2: the rank-one
    # update learns O(n) degrees of freedom per ~n^2 generations (c_1 ~ 2/n^2).
    alpha_cov = 2.0
    c_1 = alpha_cov / ((n + 1.3) ** 2 + mu_eff)
    # Hansen (2016) eq. (58): c_mu = min(1 - c_1, alpha_cov (1/4 + mu_eff + 1/mu_eff - 2) /
    # ((n + 2)^2 + alpha_cov mu_eff / 2)): the rank-mu update uses mu_eff samples per generation,
    # so its rate grows ~ mu_eff / n^2, capped so that c_1 + c_mu <= 1.
    c_mu = min(1.0 - c_1, alpha_cov * (0.25 + mu_eff + 1.0 / mu_eff - 2.0)
               / ((n + 2) ** 2 + alpha_cov * mu_eff / 2.0))
    # Hansen (2016) eq. (53): positive weights sum to one; negative ones sum to -min(alpha_mu^-,
    # alpha_mueff^-, alpha_posdef^-), the three limits of Hansen (2016) eqs. (50)-(52): (50)
    # 1 + c_1/c_mu makes the decay of C in Hansen (2016) eq. (47) vanish (sum_j w_j c_mu = -c_1),
    # (51) 1 + 2 mu_eff^-/(mu_eff + 2) balances the selection masses, (52) (1 - c_1 - c_mu)/(n c_mu)
    # keeps C positive definite since Hansen (2016) eq. (46) bounds each negative term by n.
    w = pos / pos.sum()
    if active and mu_eff_neg > 0 and c_mu > 0:
        alpha_mu = 1.0 + c_1 / c_mu  # Hansen (2016) eq. (50)
        alpha_mueff = 1.0 + 2.0 * mu_eff_neg / (mu_eff + 2.0)  # Hansen (2016) eq. (51)
        alpha_posdef = (1.0 - c_1 - c_mu) / (n * c_mu)  # Hansen (2016) eq. (52)
        alpha = min(alpha_mu, alpha_mueff, alpha_posdef)
        w = w + alpha * neg / np.abs(neg).sum()  # Hansen (2016) eq. (53)
    c_m = 1.0  # Hansen (2016) eq. (54): the mean moves to the weighted recombination of the best mu
    # Hansen (2016) eq. (55): c_sigma = (mu_eff + 2)/(n + mu_eff + 5): p_sigma averages the steps of
    # the last ~1/c_sigma generations (~ n / mu_eff for large n, the time the mean needs to travel its own
    # width); d_sigma = 1 + 2 max(0, sqrt((mu_eff - 1)/(n + 1)) - 1) + c_sigma ~ 1 damps the
    # step-size change, more strongly for large mu_eff (large populations).
    c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0)
    d_sigma = 1.0 + 2.0 * max(0.0, math.sqrt((mu_eff - 1.0) / (n + 1.0)) - 1.0) + c_sigma
    # Hansen (2016) eq. (56): c_c = (4 + mu_eff/n)/(n + 4 + 2 mu_eff/n): the rank-one path p_c
    # remembers ~n/4 generations, enough to detect correlated consecutive steps.
    c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n)
    # E||N(0, I)|| = sqrt(2) Gamma((n+1)/2)/Gamma(n/2) ~ sqrt(n)(1 - 1/(4n) + 1/(21 n^2)), p. 28
    chi_n = math.sqrt(n) * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n))
    dtype = jnp.zeros(()).dtype if dtype is None else dtype  # strong (not weak) float leaves
    f = lambda v: jnp.asarray(v, dtype=dtype)  # noqa: E731
    return Params(
        weights=f(w), mu_eff=f(mu_eff), c_m=f(c_m), c_sigma=f(c_sigma), d_sigma=f(d_sigma),
        c_c=f(c_c), c_1=f(c_1), c_mu=f(c_mu), chi_n=f(chi_n),
        # h_sigma stalls the rank-one update while ||p_sigma|| is large (sigma increasing fast),
        # so that C is not inflated along p_c during a step-size rise (page 28)
        h_sigma_coef=f(1.4 + 2.0 / (n + 1.0)),
        # sigma may grow at most by a factor e per generation (as pycma); only matters when
        # sigma0 was chosen far too small and ||p_sigma|| is huge
        max_log_sigma_step=f(1.0),
        flat_log_sigma_step=f(0.2),  # [H16] Appendix C: sigma *= exp(0.2 + c_sigma/d_sigma)
    )


def _check_sizes(n: int, lam: int, mu: int) -> None:
    if n < 1:
        raise UserError(f"the dimension must be at least 1, got {n} (no parameters to optimise)")
    if lam < 2:
        raise UserError(f"the population size must be at least 2, got {lam}")
    if not 1 <= mu <= lam:
        raise UserError(f"mu (parents) must be between 1 and the population size {lam}, got {mu}")


def init(x0, sigma0, params: Params) -> State:
    """Initial state: mean ``x0`` (n,), step size ``sigma0`` (scalar, or one per coordinate).

    With a vector ``s = sigma0``, the overall step size is its geometric mean and
    ``C0 = diag((s / sigma)^2)`` (coordinates with different units start with their own scale);
    with a scalar, ``C0 = I`` as in [H16]. The paths start at zero.
    """
    dtype = params.weights.dtype
    mean = jnp.asarray(x0, dtype=dtype)
    n = mean.shape[-1]
    s = jnp.broadcast_to(jnp.asarray(sigma0, dtype=dtype), (n,))
    sigma = jnp.exp(jnp.mean(jnp.log(s)))
    d = s / sigma
    return State(
        mean=mean, sigma=sigma, C=jnp.diag(d**2), B=jnp.eye(n, dtype=dtype), D=d,
        p_sigma=jnp.zeros(n, dtype), p_c=jnp.zeros(n, dtype),
        generation=jnp.zeros((), jnp.int32), evals=jnp.zeros((), jnp.int32),
        best_x=mean, best_cost=jnp.asarray(jnp.inf, dtype))


def _sanitize(costs, dtype):
    """Non-finite costs (fallen or diverged) become +inf: they rank last."""
    c = jnp.asarray(costs, dtype=dtype)
    return jnp.where(jnp.isfinite(c), c, jnp.inf)


def condition_number(state: State) -> jax.Array:
    """cond(C) = (max D / min D)^2."""
    return (jnp.max(state.D) / jnp.min(state.D)) ** 2


def cmaes(n: int, popsize: int | None = None, mu: int | None = None,
          active: bool = True) -> Strategy:
    """Build CMA-ES for dimension ``n`` with population ``popsize`` (static sizes).

    Args:
      n: dimension (>= 1).
      popsize: lambda (>= 2); default ``4 + floor(3 ln n)``.
      mu: parents; default ``floor(lambda / 2)``.
      active: negative recombination weights (active CMA, [H16] default).

    Returns:
      A :class:`~gaitjax.optim.base.Strategy` with ``batch = popsize``; ``init(x0, sigma0,
      params)``, ``ask(key, state, params) -> (popsize, n)``, ``tell(state, X, costs, params)``.

    Raises:
      UserError: ``n < 1``, ``popsize < 2`` or ``mu`` outside ``[1, popsize]``.
    """
    n = int(n)
    lam = default_popsize(max(n, 1)) if popsize is None else int(popsize)
    mu_ = lam // 2 if mu is None else int(mu)
    _check_sizes(n, lam, mu_)
    k_flat = int(math.ceil(0.7 * lam)) - 1  # rank compared with the best for a flat fitness

    def _default_params() -> Params:
        return default_params(n, lam, mu_, active)

    def ask(key, state: State, params: Params) -> jax.Array:
        dtype = state.mean.dtype
        z = jax.random.normal(key, (lam, n), dtype=dtype)  # Hansen (2016) eq. (38)
        y = (z * state.D) @ state.B.T  # Hansen (2016) eq. (39): y_k = B D z_k ~ N(0, C)
        return state.mean + state.sigma * y  # Hansen (2016) eq. (40)

    def tell(state: State, X, costs, params: Params) -> State:
        dtype = state.mean.dtype
        X = jnp.asarray(X, dtype=dtype)
        f = _sanitize(costs, dtype)
        order = jnp.argsort(f, stable=True)  # ranks; ties (all the infs) keep sample order
        f_sorted = f[order]
        y = (X[order] - state.mean) / state.sigma  # y_{i:lambda}
        w = params.weights
        w_pos = jnp.maximum(w, 0.0)
        y_w = w_pos @ y  # Hansen (2016) eq. (41)
        mean = state.mean + params.c_m * state.sigma * y_w  # Hansen (2016) eq. (42)

        def c_inv_sqrt(v):  # C^{-1/2} v = B D^{-1} B^T v, row-wise
            return ((v @ state.B) / state.D) @ state.B.T

        cs, ds = params.c_sigma, params.d_sigma
        p_sigma = ((1.0 - cs) * state.p_sigma
                   + jnp.sqrt(cs * (2.0 - cs) * params.mu_eff) * c_inv_sqrt(y_w))  # Hansen (2016) eq. (43)
        norm_ps = jnp.linalg.norm(p_sigma)
        log_step = (cs / ds) * (norm_ps / params.chi_n - 1.0)
        # Hansen (2016) eq. (44), its exponent capped at max_log_sigma_step
        sigma = state.sigma * jnp.exp(jnp.minimum(log_step, params.max_log_sigma_step))

        g1 = (state.generation + 1).astype(dtype)  # g + 1 with g = generations before this one
        h_sigma = (norm_ps / jnp.sqrt(1.0 - (1.0 - cs) ** (2.0 * g1))
                   < params.h_sigma_coef * params.chi_n).astype(dtype)  # page 28
        cc = params.c_c
        p_c = ((1.0 - cc) * state.p_c
               + h_sigma * jnp.sqrt(cc * (2.0 - cc) * params.mu_eff) * y_w)  # Hansen (2016) eq. (45)

        # Hansen (2016) eq. (46): a negative weight is rescaled by n / ||C^{-1/2} y||^2, so that a long
        # (unlikely) bad step cannot remove more variance than a typical one
        z2 = jnp.sum(((y @ state.B) / state.D) ** 2, axis=1)
        tiny = jnp.finfo(dtype).tiny
        w_o = jnp.where(w >= 0, w, w * n / jnp.maximum(z2, tiny))
        delta_h = (1.0 - h_sigma) * cc * (2.0 - cc)  # delta(h_sigma), page 28
        c1, cmu = params.c_1, params.c_mu
        C = ((1.0 + c1 * delta_h - c1 - cmu * jnp.sum(w)) * state.C
             + c1 * jnp.outer(p_c, p_c)
             + cmu * (y.T * w_o) @ y)  # Hansen (2016) eq. (47)
        C = 0.5 * (C + C.T)
        eig, B = jnp.linalg.eigh(C)
        eps = jnp.finfo(dtype).eps
        eig = jnp.maximum(eig, jnp.max(eig) * eps * eps)  # guard against round-off below zero
        D = jnp.sqrt(eig)

        flat = f_sorted[0] == f_sorted[k_flat]  # flat fitness (e.g. all gaits fell)
        sigma = jnp.where(flat, sigma * jnp.exp(params.flat_log_sigma_step + cs / ds), sigma)

        better = f_sorted[0] < state.best_cost
        return State(
            mean=mean, sigma=sigma, C=C, B=B, D=D, p_sigma=p_sigma, p_c=p_c,
            generation=state.generation + 1, evals=state.evals + lam,
            best_x=jnp.where(better, X[order[0]], state.best_x),
            best_cost=jnp.where(better, f_sorted[0], state.best_cost))

    def mask(state: State) -> jax.Array:
        return jnp.ones((lam,), dtype=bool)

    return Strategy(name="cmaes", n=n, batch=lam, default_params=_default_params,
                    init=init, ask=ask, tell=tell, mask=mask)
