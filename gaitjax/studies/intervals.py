"""Confidence intervals for the studies' tables: every entry that is measured over trials is
given as ``value [lo, hi]`` with its trial count, never as one draw.

Three kinds of interval, each named in the files' ``ci_method`` attributes:

- a **mean over trials** (speed, energy, climb, time upright): the expanded percentile
  bootstrap of :func:`gaitjax.stats.reduce_replicates` over the trials that count (the
  survivors; a failed trial has no speed), :func:`mean_interval`;
- a **rate of trials** (success, falls): the exact Clopper-Pearson interval of k successes in n
  (:func:`binomial_interval`). A bootstrap of a 0/1 sample is no interval at k = 0 or k = n
  (every resample is all 0 or all 1), which is where small trial counts often land;
- a **statistic pooled over trials** (a quartile range of a force profile, an evaluation index
  made of several means) and **ratios of two groups**: the trials are the resampled units
  (:func:`resample_weights`, a multinomial count per trial, the same as drawing n trials with
  replacement); one group's interval takes the expanded percentiles of
  :func:`gaitjax.stats.expanded_tail` (as a mean's); for a ratio b / a each group is resampled
  independently, the ratio taken resample by resample, and the percentiles of that ratio are
  moved outward by :func:`gaitjax.stats.welch_tail` with each side's spread the bootstrap
  spread of its log statistic (the expansion :func:`gaitjax.stats.compare_maps` gives a
  difference), :func:`group_interval`, :func:`ratio_interval`; both bias-corrected
  (Efron's BC, :func:`bc_levels`), since a pooled quantile's bootstrap is not centred on the
  sample's value (measured on the RiSE study's 32 trials: 36-41 % of the resampled pooled
  IQRs fall below the sample's, not 50 %). A paired design (the RiSE
  study's trial i of both controllers climbs the same surface) is resampled unpaired, which
  only widens the interval where the pairs are correlated.

Tests of two groups: :func:`gaitjax.stats.compare_maps` (a permutation test of the difference
of means, per quantity, with Benjamini-Hochberg q-values across the quantities) and
:func:`gaitjax.stats.fisher_exact_p` (counts); a pooled statistic's ratio by
:func:`permutation_p`, random splits of the pooled trials into groups of the two sizes, with
the p-value of :mod:`gaitjax.stats`, (1 + #{|log r*| >= |log r|}) / (1 + B).

Also the netCDF side: :func:`write_table` stores a table's point values, interval ends and
counts as variables over a labelled dimension, each with its units.
"""

from __future__ import annotations

import math

import numpy as np

from gaitjax.stats import (DEFAULT_LEVEL, DEFAULT_RESAMPLES, bootstrap_info, expanded_tail,
                           reduce_replicates, welch_tail)

CI_MEAN = "expanded percentile bootstrap of the mean over the trials (Hesterberg 2015)"
CI_RATE = "Clopper-Pearson exact binomial interval"
CI_POOLED = ("bias-corrected expanded percentile bootstrap over the trials of the pooled "
             "statistic (trials resampled with replacement)")
CI_RATIO = ("bias-corrected percentile bootstrap of the ratio, each group's trials resampled "
            "independently, percentiles expanded as for a difference of two samples "
            "(gaitjax.stats.welch_tail)")
CI_DIFF = ("expanded percentile bootstrap of the difference of means, each group resampled "
           "independently (gaitjax.stats.compare_maps)")


# ---- formatting --------------------------------------------------------------------------------
def fmt(v, spec: str = ".3g") -> str:
    """A number as text (``-`` for None, ``nan`` and infinities as written)."""
    if v is None:
        return "-"
    v = float(v)
    return format(v, spec) if math.isfinite(v) else str(v)


def fmt_ci(value, lo, hi, spec: str = ".3g") -> str:
    """``value [lo, hi]``; ``value [-]`` where the interval is undefined (fewer than two
    trials), ``-`` where the value is."""
    if value is None or not math.isfinite(float(value)):
        return "-" if value is None or math.isnan(float(value)) else fmt(value, spec)
    if lo is None or hi is None or not (math.isfinite(float(lo)) and math.isfinite(float(hi))):
        return f"{fmt(value, spec)} [-]"
    return f"{fmt(value, spec)} [{fmt(lo, spec)}, {fmt(hi, spec)}]"


def fmt_rate(k: int, n: int, lo, hi, spec: str = ".2f") -> str:
    """``k/n [lo, hi]``, the interval of the rate k / n."""
    return f"{int(k)}/{int(n)} [{fmt(lo, spec)}, {fmt(hi, spec)}]"


# ---- intervals ---------------------------------------------------------------------------------
def binomial_interval(k, n, level: float = DEFAULT_LEVEL):
    """Clopper-Pearson interval (lo, hi) of the rate k / n (arrays): the beta quantiles
    lo = B^-1(alpha/2; k, n - k + 1) (0 at k = 0) and hi = B^-1(1 - alpha/2; k + 1, n - k)
    (1 at k = n), alpha = 1 - level; NaN where n = 0. Its coverage is at least ``level``."""
    from scipy import special

    k = np.asarray(k, np.float64)
    n = np.asarray(n, np.float64)
    a = (1.0 - level) / 2
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(k > 0, special.betaincinv(np.maximum(k, 1e-300), n - k + 1, a), 0.0)
        hi = np.where(k < n, special.betaincinv(k + 1, np.maximum(n - k, 1e-300), 1 - a), 1.0)
    bad = n <= 0
    return np.where(bad, np.nan, lo), np.where(bad, np.nan, hi)


def mean_interval(values, ok=None, *, resamples: int = DEFAULT_RESAMPLES, seed: int = 0,
                  level: float = DEFAULT_LEVEL) -> dict[str, np.ndarray]:
    """Mean over the trials (last axis) where ``ok`` (default: the finite ones) with its
    expanded percentile bootstrap interval: :func:`gaitjax.stats.reduce_replicates`'s
    ``mean``, ``mean_lo``, ``mean_hi``, ``median``, ``std``, ``n_ok`` and ``n`` (the trials
    given)."""
    values = np.asarray(values, np.float64)
    ok = np.isfinite(values) if ok is None else (np.asarray(ok, bool) & np.isfinite(values))
    red = reduce_replicates(values, ok, resamples=resamples, seed=seed, level=level)
    red["n"] = np.full(values.shape[:-1], values.shape[-1], np.int64)
    return red


def resample_weights(rng, n: int, resamples: int) -> np.ndarray:
    """(resamples, n) multinomial counts: how often each of n trials is drawn in each resample
    of n draws with replacement (float64)."""
    return rng.multinomial(n, np.full(n, 1.0 / n), size=resamples).astype(np.float64)


def _chunked(stat, weights, chunk: int) -> np.ndarray:
    return np.concatenate([np.asarray(stat(weights[i:i + chunk]), np.float64)
                           for i in range(0, len(weights), chunk)]) if len(weights) else np.empty(0)


def _quantile(boot, q):
    boot = boot[np.isfinite(boot)]
    if boot.size == 0 or not np.isfinite(q):
        return math.nan
    return float(np.quantile(boot, q))


def bc_levels(boot, observed: float, tail: float) -> tuple[float, float]:
    """Bias-corrected percentile levels (Efron's BC) of a bootstrap distribution ``boot`` of a
    statistic whose sample value is ``observed``: with z0 = Phi^-1(#{boot < observed} / B (ties
    counted half)) and z = Phi^-1(tail), the levels Phi(2 z0 + z) and Phi(2 z0 - z). With a
    median-unbiased bootstrap (z0 = 0) they are (tail, 1 - tail). A pooled quantile's bootstrap
    is not: resampling trials with replacement makes the pooled histogram lumpier, and its
    quartile range larger, than the sample's."""
    from scipy import special

    boot = boot[np.isfinite(boot)]
    if boot.size == 0 or not (np.isfinite(observed) and np.isfinite(tail)):
        return math.nan, math.nan
    frac = (np.sum(boot < observed) + 0.5 * np.sum(boot == observed)) / boot.size
    frac = min(max(frac, 0.5 / boot.size), 1 - 0.5 / boot.size)
    z0 = float(special.ndtri(frac))
    z = float(special.ndtri(tail))
    return float(special.ndtr(2 * z0 + z)), float(special.ndtr(2 * z0 - z))


def group_interval(stat, n: int, *, resamples: int = DEFAULT_RESAMPLES, seed=0,
                   level: float = DEFAULT_LEVEL, chunk: int = 256, bias_correct: bool = True) -> dict:
    """A statistic pooled over one group's ``n`` trials with its bootstrap interval.

    ``stat(weights)`` maps trial weights (m, n) (each row a resample's counts, :func:`resample_weights`;
    all ones is the sample itself) to the statistic (m,). Returns ``value`` (the sample's),
    ``lo``, ``hi`` (the expanded percentiles alpha'/2 = :func:`gaitjax.stats.expanded_tail` (n)
    of the resamples, bias-corrected by :func:`bc_levels` unless not ``bias_correct``; NaN
    where n < 2) and ``n``."""
    value = float(np.asarray(stat(np.ones((1, n))))[0])
    if n < 2:
        return {"value": value, "lo": math.nan, "hi": math.nan, "n": n}
    rng = np.random.default_rng(seed)
    boot = _chunked(stat, resample_weights(rng, n, resamples), chunk)
    tail = float(expanded_tail(n, level))
    q_lo, q_hi = bc_levels(boot, value, tail) if bias_correct else (tail, 1 - tail)
    return {"value": value, "lo": _quantile(boot, q_lo), "hi": _quantile(boot, q_hi), "n": n}


def ratio_interval(stat_a, n_a: int, stat_b, n_b: int, *, resamples: int = DEFAULT_RESAMPLES,
                   seed=0, level: float = DEFAULT_LEVEL, chunk: int = 256,
                   bias_correct: bool = True) -> dict:
    """The ratio stat_b / stat_a of two groups' pooled statistics with its bootstrap interval:
    each group's trials are resampled independently (:func:`resample_weights`), the ratio taken
    resample by resample, and the interval is the percentiles of that ratio at
    alpha'/2 = :func:`gaitjax.stats.welch_tail` (n_a, n_b, s_a, s_b), s the bootstrap spread of
    each side's log statistic made a sample standard deviation (s^2 = n^2 / (n - 1) times its
    bootstrap variance), so that the expansion is the one a difference of two means gets, and
    bias-corrected by :func:`bc_levels` unless not ``bias_correct``. Returns ``value``, ``lo``, ``hi``, ``a``, ``b`` (the two statistics), ``n_a``, ``n_b``."""
    a = float(np.asarray(stat_a(np.ones((1, n_a))))[0])
    b = float(np.asarray(stat_b(np.ones((1, n_b))))[0])
    value = b / a if a != 0 else math.nan
    out = {"value": value, "lo": math.nan, "hi": math.nan, "a": a, "b": b, "n_a": n_a, "n_b": n_b}
    if n_a < 2 or n_b < 2 or not np.isfinite(value):
        return out
    ss = (seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)).spawn(2)
    boot_a = _chunked(stat_a, resample_weights(np.random.default_rng(ss[0]), n_a, resamples), chunk)
    boot_b = _chunked(stat_b, resample_weights(np.random.default_rng(ss[1]), n_b, resamples), chunk)
    with np.errstate(divide="ignore", invalid="ignore"):
        la, lb = np.log(boot_a), np.log(boot_b)
    good = np.isfinite(la) & np.isfinite(lb)
    if good.sum() < 2:
        return out
    va, vb = np.var(la[good]), np.var(lb[good])
    s_a = math.sqrt(n_a * n_a / (n_a - 1) * va)
    s_b = math.sqrt(n_b * n_b / (n_b - 1) * vb)
    tail = float(welch_tail(n_a, n_b, s_a, s_b, level))
    ratio = np.exp(lb[good] - la[good])
    q_lo, q_hi = bc_levels(ratio, value, tail) if bias_correct else (tail, 1 - tail)
    out["lo"], out["hi"] = _quantile(ratio, q_lo), _quantile(ratio, q_hi)
    return out


def permutation_p(stat, n_a: int, n_b: int, observed: float, *,
                  resamples: int = DEFAULT_RESAMPLES, seed=0, chunk: int = 256) -> float:
    """Two-sided permutation p-value of a ratio of two groups' pooled statistics.

    ``stat(weights)`` maps weights (m, n_a + n_b) over the pooled trials (group a's first) to the
    statistic (m,); each of ``resamples`` permutations gives a the 0/1 weights of a random n_a of
    the pooled trials and b the rest, r* = stat(b) / stat(a), and
    p = (1 + #{|log r*| >= |log observed|}) / (1 + resamples) (as :mod:`gaitjax.stats` counts),
    in (0, 1]. NaN where a group has fewer than 2 trials or the observed ratio is not a finite
    positive number."""
    if n_a < 2 or n_b < 2 or not (np.isfinite(observed) and observed > 0):
        return math.nan
    n = n_a + n_b
    rng = np.random.default_rng(seed)
    order = np.argsort(rng.random((resamples, n)), axis=1)
    w_a = np.zeros((resamples, n))
    np.put_along_axis(w_a, order[:, :n_a], 1.0, axis=1)
    w_b = 1.0 - w_a
    a = _chunked(stat, w_a, chunk)
    b = _chunked(stat, w_b, chunk)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.abs(np.log(b / a))
    obs = abs(math.log(observed))
    tol = 1e-12 * max(1.0, obs)
    count = int(np.sum(np.where(np.isfinite(d), d, np.inf) >= obs - tol))
    return (1 + count) / (1 + resamples)


def info(resamples: int = DEFAULT_RESAMPLES, seed: int = 0, level: float = DEFAULT_LEVEL) -> dict:
    """The attributes that record how a study file's intervals were made."""
    return bootstrap_info(resamples, seed, level) | {
        "ci_mean_method": CI_MEAN, "ci_rate_method": CI_RATE, "ci_pooled_method": CI_POOLED,
        "ci_ratio_method": CI_RATIO, "ci_difference_method": CI_DIFF}


# ---- netCDF ------------------------------------------------------------------------------------
def write_table(g, dim: str, labels, quantities: dict, level: float = DEFAULT_LEVEL,
                dim_attrs: dict | None = None) -> None:
    """A table with intervals in group ``g``: the dimension ``dim`` labelled ``labels`` and, for
    each ``quantities[name] = {"value", "lo", "hi", "n", "units", "long_name", "method"}``
    (arrays over ``dim``), the variables ``name`` (the point value), ``name_lo``, ``name_hi``
    (its interval, same units) and ``name_n`` (the trials it is over; omitted without ``n``),
    linked by the CF attribute ``ancillary_variables``."""
    from gaitjax.store import netcdf

    d = netcdf.scale(g, dim, np.array([str(x) for x in labels], dtype=object),
                     **(dim_attrs or {}))
    pct = f"{100 * level:g} %"
    for name, q in quantities.items():
        units = q.get("units", "1")
        long = q.get("long_name", name)
        anc = [f"{name}_lo", f"{name}_hi"] + ([f"{name}_n"] if q.get("n") is not None else [])
        netcdf.variable(g, name, np.asarray(q["value"], np.float64), (d,), units=units,
                        long_name=long, ancillary_variables=" ".join(anc))
        for end, word in (("lo", "lower"), ("hi", "upper")):
            netcdf.variable(g, f"{name}_{end}", np.asarray(q[end], np.float64), (d,), units=units,
                            long_name=f"{word} end of the {pct} interval of: {long}",
                            ci_method=q.get("method", CI_MEAN), ci_level=float(level))
        if q.get("n") is not None:
            netcdf.variable(g, f"{name}_n", np.asarray(q["n"], np.int64), (d,), units="1",
                            long_name=f"trials {long} is computed over")


def write_scalars(g, quantities: dict, level: float = DEFAULT_LEVEL) -> None:
    """0-d variables in group ``g``: for each ``quantities[name] = {"value", "lo", "hi",
    "units", "long_name", "method"}`` and optionally ``p``, ``q``, ``n_a``, ``n_b``: ``name``,
    ``name_lo``, ``name_hi``, ``name_p`` (permutation or Fisher p-value), ``name_q``."""
    from gaitjax.store import netcdf

    pct = f"{100 * level:g} %"
    for name, q in quantities.items():
        units = q.get("units", "1")
        long = q.get("long_name", name)
        extra = {k: int(q[k]) for k in ("n_a", "n_b") if q.get(k) is not None}
        anc = [f"{name}_{e}" for e in ("lo", "hi", "p", "q") if e in ("lo", "hi") or q.get(e) is not None]
        netcdf.variable(g, name, np.float64(q["value"]), (), units=units, long_name=long,
                        ancillary_variables=" ".join(anc), **extra)
        for end, word in (("lo", "lower"), ("hi", "upper")):
            netcdf.variable(g, f"{name}_{end}", np.float64(q[end]), (), units=units,
                            long_name=f"{word} end of the {pct} interval of: {long}",
                            ci_method=q.get("method", CI_DIFF), ci_level=float(level))
        if q.get("p") is not None:
            netcdf.variable(g, f"{name}_p", np.float64(q["p"]), (), units="1",
                            long_name=f"two-sided p-value of: {long}",
                            test=q.get("test", "permutation test"))
        if q.get("q") is not None:
            netcdf.variable(g, f"{name}_q", np.float64(q["q"]), (), units="1",
                            long_name=f"Benjamini-Hochberg q-value of: {long}")


__all__ = ["CI_DIFF", "CI_MEAN", "CI_POOLED", "CI_RATE", "CI_RATIO", "binomial_interval", "fmt",
           "fmt_ci", "fmt_rate", "group_interval", "bc_levels", "info", "mean_interval", "permutation_p",
           "ratio_interval", "resample_weights", "write_scalars", "write_table"]
