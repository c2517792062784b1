"""RHex seed, Table II: the distance climbed before a motor overheats, before and after optimising
f_h, each with its interval.

Run ``gaitjax study rhex --only overheating -o rhex.h5 [--fh-after FILE] [--overheat-spec SPEC]``.
For each gait (``before``: the hand-made climbing gait, the ``[fixed]`` of the spec; ``after``: the
best of an f_h optimisation file of ``sweeps/rhex_climb_fh.toml``, or ``name=value,...`` settings
over its start, as for ``--only slopes``) the overheating spec climbs each of its slopes
(``terrain.climb``) with replicates for a long run (``sweeps/rhex_overheat_climb.toml``: 0-15
degrees x 16 replicates of 410 s, GPU; ``*_cpu.toml``: 15 degrees x 4), into
``<output>.overheat_<gait>.h5`` (resumed there). Each rollout's windings heat by (H1)-(H2)
(``gaitjax/robots/rhex.py``); the rollout records ``overheat_distance``, the distance uphill from
its start to where the first winding reached ``thermal.t_max``, ``overheat_time`` and the flag
``overheated``.

The estimator (I4), fixed before any such run (``gaitjax/studies/RHEX.md``):

- a replicate that failed (fell, diverged) before it overheated is *excluded*: its distance is
  not an overheating distance; it is counted;
- one that never overheated is *censored* at its whole distance: the distance till overheating is
  at least that;
- per gait and slope the median over the replicates not excluded (the mean of the two middle
  values for an even count), marked "at least" where a value it uses is censored, and the
  distribution-free interval of the median from the order statistics: [x_(l), x_(n+1-l)] with
  the largest l whose coverage 1 - 2 P(B <= l - 1), B ~ Binomial(n, 1/2), reaches the level;
  where even [x_(1), x_(n)] falls short, that range with its coverage. An end that is a
  censored value is a lower bound.

The seed (Table II, carpet): 2 m before, 4 m after ("increased by at least a factor of two").

HDF5: group ``overheating`` with a group per gait over ``angle`` (degrees): ``distance``,
``distance_lo``, ``distance_hi`` (m), ``coverage``, ``n``, ``excluded``, ``overheated``,
``censored`` and the flags ``distance_censored``, ``lo_censored``, ``hi_censored``; attributes the
rule and the source.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from gaitjax.errors import UserError

AXIS = "terrain.climb"
SPEC = "rhex_overheat_climb"  #: the shipped spec (its ``_cpu`` sibling is the default)
GAITS = ("before", "after")
SEED = {"before": 2.0, "after": 4.0}  #: m, Table II, carpet
RULE = ("distance uphill till the first winding reaches thermal.t_max; replicates that failed before "
        "overheating excluded, those that never overheated censored at their whole distance; median with "
        "its order-statistic interval")


# ---- the estimator ------------------------------------------------------------------------------
def median_interval(n: int, level: float = 0.95) -> tuple[int, float]:
    """(I4): the order statistic ``l`` (1-based) of the distribution-free interval [x_(l),
    x_(n+1-l)] of a median of ``n`` values, the largest whose coverage 1 - 2 P(B <= l - 1), B ~
    Binomial(n, 1/2), is at least ``level``, and that coverage; ``l = 1`` with its coverage where
    none reaches it."""
    if n < 1:
        raise ValueError("no values")
    best, best_cov, cdf = 1, None, 0.0  # cdf: P(B <= l - 1)
    for l in range(1, n // 2 + 1):
        cdf += math.comb(n, l - 1) / 2.0**n
        cov = 1.0 - 2.0 * cdf
        if best_cov is None or cov >= level:
            best, best_cov = l, cov
        if cov < level:
            break
    return best, max(best_cov or 0.0, 0.0)


def distance_summary(distance, overheated, overheat_time, failed, time_upright, level: float = 0.95) -> dict:
    """(I4) over one gait and slope's replicates (1-D arrays): the counts, the median distance
    till overheating and its interval, each with its censoring flag."""
    d = np.asarray(distance, np.float64)
    hot = np.asarray(overheated) == 1
    t_hot = np.asarray(overheat_time, np.float64)
    with np.errstate(invalid="ignore"):
        hot_first = hot & ~(t_hot > np.asarray(time_upright, np.float64))  # overheated while still up
    excluded = (np.asarray(failed) == 1) & ~hot_first
    keep = ~excluded & np.isfinite(d)
    x, cens = d[keep], ~hot[keep]
    out = {"n": int(d.size), "excluded": int(excluded.sum()), "overheated": int(hot_first.sum()),
           "censored": int(cens.sum()), "used": int(x.size)}
    nan = {"distance": math.nan, "distance_censored": False, "lo": math.nan, "hi": math.nan,
           "lo_censored": False, "hi_censored": False, "coverage": math.nan}
    if x.size == 0:
        return {**out, **nan}
    order = np.argsort(x, kind="stable")
    x, cens = x[order], cens[order]
    m = x.size
    mid = [(m - 1) // 2, m // 2]
    l, cov = median_interval(m, level)
    out.update({"distance": float(np.mean(x[mid])), "distance_censored": bool(cens[mid].any()),
                "lo": float(x[l - 1]), "hi": float(x[m - l]), "lo_censored": bool(cens[l - 1]),
                "hi_censored": bool(cens[m - l]), "coverage": float(cov)})
    return out


def evaluate_file(path: str, level: float = 0.95) -> dict:
    """(I4) of a replicated overheating results file: per slope (degrees) the summary."""
    from gaitjax.studies.rhex_slopes import read_angle_file

    axes, data, attrs = read_angle_file(path, AXIS, "an overheating file", "the distances")
    missing = [k for k in ("overheat_distance", "overheated", "overheat_time") if k not in data]
    if missing:
        raise UserError(f"{path}: no {', '.join(missing)} (not a RHex results file with the thermal model)")
    deg = np.round(np.degrees(np.asarray(axes[AXIS], np.float64)), 6)
    rows = [distance_summary(data["overheat_distance"][i], data["overheated"][i], data["overheat_time"][i],
                             data["failed"][i], data["time_upright"][i], level) for i in range(len(deg))]
    return {"angles": deg, "rows": rows, "file": os.path.basename(path), "duration": float(attrs["duration"]),
            "rule": RULE}


# ---- the runs -----------------------------------------------------------------------------------
def overheating(*, out: str, after: str | None = None, spec: str | None = None, level: float = 0.95,
                log=print) -> dict:
    """Every gait: ``{gait: evaluate_file(...) + "source", "params"}``; ``after`` as
    ``--fh-after``; ``spec`` the overheating spec (default the shipped CPU one)."""
    from gaitjax.studies import rhex_slopes

    spec_arg = spec or SPEC + "_cpu"
    out_base = os.path.splitext(out)[0]
    gaits = {"before": (None, "hand-made start (the overheating spec's [fixed])")}
    if after:
        gaits["after"] = rhex_slopes.after_gait("climb", after)
    res = {}
    for g, (params, src) in gaits.items():
        path = rhex_slopes.spec_for("climb", spec_arg, params, f"{out_base}.overheat_{g}.toml", src)
        target = rhex_slopes.run_spec(path, f"{out_base}.overheat_{g}.h5", AXIS, log)
        r = evaluate_file(target, level)
        r["source"], r["params"] = src, params
        res[g] = r
    return res


# ---- output -------------------------------------------------------------------------------------
def _m(v: float, censored: bool) -> str:
    return "-" if not math.isfinite(v) else f"{'>= ' if censored else ''}{v:.2f} m"


def report(res: dict) -> str:
    lines = ["Distance before overheating (Table II; (I4)): the median over the replicates that did not fail "
             "first, with its order-statistic interval; '>=' marks a replicate that never overheated (censored)"]
    for g, r in res.items():
        for a, s in zip(r["angles"], r["rows"]):
            iv = f"[{_m(s['lo'], s['lo_censored'])}, {_m(s['hi'], s['hi_censored'])}]"
            cov = "" if not math.isfinite(s["coverage"]) else f" ({100 * s['coverage']:.1f} %)"
            lines.append(f"  {g:6s} {a:g} deg: {_m(s['distance'], s['distance_censored'])} {iv}{cov}; "
                         f"{s['overheated']} of {s['n']} overheated, {s['excluded']} failed first, "
                         f"{s['censored']} never overheated in {r['duration']:g} s; seed {SEED[g]:g} m "
                         f"(carpet); {r['source']}")
    return "\n".join(lines)


def write(f, res: dict, level: float) -> None:
    """Group ``overheating`` (replacing it), one subgroup per gait."""
    from gaitjax.store import netcdf

    top = netcdf.fresh_group(f, "overheating", rule=RULE, ci_level=float(level),
                             ci_method="order statistics of the median (distribution-free, binomial coverage)")
    for g, r in res.items():
        grp = top.create_group(g)
        d = netcdf.scale(grp, "angle", r["angles"], units="degree", long_name=AXIS)
        rows = r["rows"]
        col = lambda k, dt=float: np.asarray([s[k] for s in rows], dt)  # noqa: E731
        netcdf.variable(grp, "distance", col("distance"), (d,), units="m",
                        long_name="median distance uphill till the first winding reached thermal.t_max")
        for end in ("lo", "hi"):
            netcdf.variable(grp, f"distance_{end}", col(end), (d,), units="m",
                            long_name=f"{'lower' if end == 'lo' else 'upper'} end of the median's interval")
        netcdf.variable(grp, "coverage", col("coverage"), (d,), units="1", long_name="the interval's coverage")
        for k in ("n", "excluded", "overheated", "censored"):
            netcdf.variable(grp, k, col(k, np.int32), (d,), units="1", long_name=f"replicates: {k}")
        for k in ("distance_censored", "lo_censored", "hi_censored"):
            netcdf.variable(grp, k, col(k, np.int8), (d,), units="1", long_name=f"{k.replace('_', ' ')}: a lower bound")
        grp.attrs.update({"source": r["source"], "source_file": r["file"], "duration_s": r["duration"],
                          "seed_value_m": SEED[g], "seed_note": "Table II, carpet",
                          "gait_params": json.dumps(r["params"]) if r["params"] else ""})


def add_arguments(ap) -> None:
    ap.add_argument("--overheat-spec", default=None,
                    help="the overheating spec (default the shipped rhex_overheat_climb_cpu; GPU: rhex_overheat_climb); "
                         "--fh-after gives its after gait")


def run(a, say) -> dict:
    """The ``--only overheating`` part of ``gaitjax study rhex``."""
    return overheating(out=a.output, after=a.fh_after, spec=a.overheat_spec, level=a.level, log=say)


__all__ = ["AXIS", "RULE", "distance_summary", "evaluate_file", "median_interval", "overheating", "report", "write"]
