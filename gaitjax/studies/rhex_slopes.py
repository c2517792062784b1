"""RHex seed, Table II and section IV-A.3: the steepest slope climbed and traversed, before and
after optimising f_h and f_t, each with its interval.

Run ``gaitjax study rhex --only slopes -o rhex.h5 [--fh-after FILE] [--ft-after FILE]``. For
each task (``climb``: ``terrain.climb``, the slope rising in the direction of travel, gait
``clock-climb``; ``traverse``: ``terrain.traverse``, rising to the robot's left, gait
``clock-traverse``) and each gait (``before``: the hand-made start, the init of
``sweeps/rhex_climb_fh.toml`` / ``rhex_traverse_ft.toml``, written in the slope specs'
``[fixed]``; ``after``: the best of an optimisation file of those specs, or ``name=value,...``
settings over the start), a slope spec sweeps the angle with replicates
(``sweeps/rhex_slopes_climb.toml`` / ``rhex_slopes_traverse.toml``: 0 to 50 degrees in 2.5 degree
steps, 16 replicates, GPU; ``*_cpu.toml``: 0 to 50 in 10 degree steps, 4 replicates), run into
``<output>.slopes_<task>_<gait>.h5`` (resumed there), or given as a results file by
``--climb`` / ``--traverse`` (then only the before gait).

Success of one rollout, fixed before any slope sweep was run (I1):

- climb: the rollout did not fail (fall, divergence, invalid h_pl) and its progress uphill over
  the window is at least ``V_MIN`` x the window's length (an average of 0.05 m/s: the seed's
  2 m climb within 40 s);
- traverse: not failed, progress along the contour at least ``V_MIN`` x the window, and the
  deviation from the constant-elevation path, per 2 m of progress (the metric f_t, RHex eq. (8)
  scaled to the seed's 2 m trial), at most ``S_MAX`` = 0.5 m (a heading within 14 degrees of the
  contour; the robot tumbling down or climbing across the slope fails).

Per angle the success fraction k/n with its Clopper-Pearson interval at ``--level`` (I2). The
steepest slope (I3), on the swept angles a_1 < ... < a_m:

- the estimate: the largest a_j such that at a_1 ... a_j the success fraction is >= 0.5 (the
  run of slopes climbed at least half the time, from the gentlest);
- its interval [lo, hi]: lo the largest a_j such that at a_1 ... a_j the interval's lower end is
  >= 0.5 (climbed at least half the time, shown at the level: the conservative "steepest
  slope"), hi the largest angle whose interval's upper end is >= 0.5 (no steeper swept angle is
  consistent with success half the time). None where no angle qualifies (below the sweep's
  first angle); the estimate and hi at the sweep's last angle mean "at least". Pointwise
  intervals (no correction over the angles); the grid's step bounds the resolution.

HDF5: group ``slopes`` with a group per ``<task>_<gait>`` over ``angle`` (degrees):
``success``, ``success_lo``, ``success_hi``, ``success_k``, ``success_n``, attributes
``steepest``, ``steepest_lo``, ``steepest_hi`` (degrees, NaN: none), the rule and the source.
"""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from gaitjax.errors import UserError

#: per task: the optimisation spec whose start is the hand-made gait, the slope spec (GPU and
#: CPU), the axis, the gait, the seed's values (degrees) before and after
TASKS = {
    "climb": {"opt": "rhex_climb_fh", "spec": "rhex_slopes_climb", "axis": "terrain.climb",
              "gait": "clock-climb", "seed": (20.0, 45.0),
              "seed_note": "Table II, carpet (sand, small and large rocks: 15 -> 25)"},
    "traverse": {"opt": "rhex_traverse_ft", "spec": "rhex_slopes_traverse", "axis": "terrain.traverse",
                 "gait": "clock-traverse", "seed": (10.0, 35.0),
                 "seed_note": "section IV-A.3; its 'before' is the walking gait, ours the hand-made "
                              "traversal gait"},
}
GAITS = ("before", "after")
V_MIN = 0.05  #: m/s, the least average progress of a successful rollout (I1)
S_MAX = 0.5  #: m per 2 m of progress, the largest deviation of a successful traversal (I1)
RULE = {"climb": f"not failed and uphill progress >= {V_MIN:g} m/s x window",
        "traverse": f"not failed, progress >= {V_MIN:g} m/s x window and f_t (deviation per 2 m) <= {S_MAX:g} m"}
HALF = 0.5


# ---- the estimator ------------------------------------------------------------------------------
def steepest_slope(angles, k, n, level: float = 0.95) -> dict:
    """The steepest slope of (I3) from success counts (their fractions and intervals (I2)) ``k`` of ``n`` rollouts at ``angles``
    (any order, any unit). Returns ``estimate``, ``lo``, ``hi`` (an angle, or None: below the
    first), ``at_end`` (the estimate is the last angle swept), and per angle (ascending)
    ``angles``, ``fraction``, ``ci_lo``, ``ci_hi``."""
    from gaitjax.studies.intervals import binomial_interval

    a = np.asarray(angles, np.float64)
    k = np.asarray(k, np.int64)
    n = np.broadcast_to(np.asarray(n, np.int64), k.shape)
    if a.ndim != 1 or a.shape != k.shape or a.size == 0:
        raise ValueError(f"angles {a.shape} and counts {k.shape} must be one non-empty 1-D shape")
    if (n < 1).any() or (k < 0).any() or (k > n).any():
        raise ValueError("need 0 <= k <= n and n >= 1 at every angle")
    order = np.argsort(a, kind="stable")
    a, k, n = a[order], k[order], n[order]
    frac = k / n
    lo, hi = binomial_interval(k, n, level)

    def run_end(good):
        bad = np.flatnonzero(~good)
        m = bad[0] if bad.size else good.size  # the first angle that breaks the run
        return float(a[m - 1]) if m > 0 else None

    up = np.flatnonzero(hi >= HALF)
    est = run_end(frac >= HALF)
    return {"estimate": est, "lo": run_end(lo >= HALF), "hi": float(a[up[-1]]) if up.size else None,
            "at_end": est is not None and est == float(a[-1]), "angles": a, "fraction": frac,
            "ci_lo": lo, "ci_hi": hi, "k": k, "n": n, "level": float(level)}


def success(task: str, data: dict, window: float) -> np.ndarray:
    """(I1) per rollout: boolean of the shape of ``data["done"]``."""
    ok = np.asarray(data["done"], bool) & (np.asarray(data["failed"]) == 0)
    with np.errstate(invalid="ignore"):
        ok &= np.asarray(data["distance"], np.float64) >= V_MIN * window
        if task == "traverse":
            ok &= np.asarray(data["f_t"], np.float64) <= S_MAX
    return ok


# ---- gaits and specs ----------------------------------------------------------------------------
def _best_of_optimisation(path: str, gait: str) -> dict[str, float]:
    """The best sample of a finished optimisation file of RHex's ``gait``, with its fixed values."""
    from gaitjax.studies.rhex_common import best_of_optimisation

    return best_of_optimisation(path, gait, need="the slopes need one")


def after_gait(task: str, arg: str) -> tuple[dict[str, float], str]:
    """The optimised gait of ``--fh-after`` / ``--ft-after``: an optimisation file's best, or
    ``name=value,...`` over the hand-made start; less the slope (the sweep's axis)."""
    from gaitjax.registry import REGISTRY
    from gaitjax.shipped import resolve_spec
    from gaitjax.studies.rhex_common import parse_settings
    from gaitjax.sweep.spec import load_spec

    t = TASKS[task]
    if os.path.isfile(arg):
        gait, src = _best_of_optimisation(arg, t["gait"]), f"best of {os.path.basename(arg)}"
    else:
        gait, src = parse_settings(arg, load_spec(resolve_spec(t["opt"]), REGISTRY)), f"settings {arg}"
    gait.pop(t["axis"], None)
    return gait, src


def spec_for(task: str, spec_arg: str, gait: dict | None, out_toml: str, source: str) -> str:
    """The slope spec ``spec_arg`` (path or shipped name) as it is (``gait`` None) or a copy with
    ``gait`` in its ``[fixed]``, written to ``out_toml``."""
    from gaitjax.shipped import resolve_spec
    from gaitjax.studies.minitaur import apply_values

    path = resolve_spec(spec_arg)
    if gait is None:
        return path
    with open(path) as fh:
        text = apply_values(fh.read(), {k: float(v) for k, v in sorted(gait.items())}, f"after: {source}")
    text = text.replace('name = "', 'name = "after-', 1)
    with open(out_toml, "w") as fh:
        fh.write(text)
    return out_toml


def run_spec(path: str, target: str, axis: str, log=print) -> str:
    from gaitjax.registry import REGISTRY
    from gaitjax.runner import run_sweep
    from gaitjax.sweep.spec import load_spec

    spec = load_spec(path, REGISTRY)
    if spec.replicates is None:
        raise UserError(f"{path}: the spec has no [replicates]; the success fractions need several rollouts")
    if axis not in [ax.param for ax in spec.axes]:
        raise UserError(f"{path}: the spec does not sweep {axis}")
    t0 = time.perf_counter()
    rep = run_sweep(spec, target, progress=False)
    log(f"slopes: {spec.name}, {rep.computed} rollouts computed ({rep.failed} failed) in "
        f"{time.perf_counter() - t0:.1f} s into {target}")
    return target


def read_angle_file(path: str, axis: str, what: str, need: str):
    """A finished, replicated results file that sweeps ``axis`` alone (a slope's angle):
    ``read_results``' axes, data and attributes, or a UserError naming what is wrong with it
    (``what``: the file's kind, ``need``: who needs replicates, for the messages)."""
    from gaitjax.store.sweep_read import read_results

    axes, data, attrs = read_results(path)
    if axis not in axes or len(axes) != 1:
        raise UserError(f"{path}: {what} sweeps only {axis} (axes: {', '.join(axes)})")
    if not attrs.get("replicates"):
        raise UserError(f"{path}: a single-draw file; {need} need [replicates]")
    if not np.asarray(data["done"]).all():
        raise UserError(f"{path}: the sweep is not finished")
    return axes, data, attrs


def evaluate_file(task: str, path: str, level: float = 0.95) -> dict:
    """(I1)-(I3) of a replicated slope results file: the angle axis in degrees, the counts and
    the steepest slope."""
    axis = TASKS[task]["axis"]
    axes, data, attrs = read_angle_file(path, axis, "a slope file", "the slopes")
    window = float(attrs["duration"]) - float(attrs["settle"])
    ok = success(task, data, window)
    deg = np.round(np.degrees(np.asarray(axes[axis], np.float64)), 6)  # the specs give radians to 8 digits
    res = steepest_slope(deg, ok.sum(-1), ok.shape[-1], level)
    res.update({"task": task, "file": os.path.basename(path), "window": window,
                "gait_name": attrs.get("gait"), "rule": RULE[task]})
    return res


def slopes(*, out: str, after: dict | None = None, specs: dict | None = None, files: dict | None = None,
           level: float = 0.95, log=print) -> dict:
    """Every task x gait: ``{(task, gait): evaluate_file(...) + "source"}``. ``after``:
    ``{"climb": arg, "traverse": arg}``; ``specs``: slope specs per task (default the shipped
    CPU ones); ``files``: finished results per task (the before gait; skips the sweep)."""
    out_base = os.path.splitext(out)[0]
    res = {}
    for task, t in TASKS.items():
        spec_arg = (specs or {}).get(task) or t["spec"] + "_cpu"
        gaits = {"before": (None, "hand-made start (the slope spec's [fixed])")}
        if (after or {}).get(task):
            gaits["after"] = after_gait(task, after[task])
        for g, (params, src) in gaits.items():
            given = (files or {}).get(task) if g == "before" else None
            if given:
                if not os.path.isfile(given):
                    raise UserError(f"{given}: no such results file")
                path = given
            else:
                spec = spec_for(task, spec_arg, params, f"{out_base}.slopes_{task}_{g}.toml", src)
                path = run_spec(spec, f"{out_base}.slopes_{task}_{g}.h5", t["axis"], log)
            r = evaluate_file(task, path, level)
            r["source"] = src
            r["params"] = params
            res[(task, g)] = r
    return res


# ---- output -------------------------------------------------------------------------------------
def _deg(v) -> str:
    return "none" if v is None else f"{v:g} deg"


def report(res: dict) -> str:
    lines = [f"Slopes (Table II, section IV-A.3): steepest slope = the largest angle up to which every swept "
             "angle's success fraction is >= 0.5, [lo, hi] from the Clopper-Pearson intervals (lo: lower ends "
             ">= 0.5 up to it; hi: the last angle whose upper end is >= 0.5)"]
    for (task, g), r in res.items():
        t = TASKS[task]
        s = f"{_deg(r['estimate'])}{' (the sweep end: at least)' if r['at_end'] else ''} [{_deg(r['lo'])}, {_deg(r['hi'])}]"
        per = " ".join(f"{a:g}:{k}/{n}" for a, k, n in zip(r["angles"], r["k"], r["n"]))
        seed = t["seed"][GAITS.index(g)]
        lines.append(f"  {task:8s} {g:6s}: {s}; seed {seed:g} deg; success per angle {per} ({r['rule']}; "
                     f"{r['window']:g} s window; {r['source']})")
    return "\n".join(lines)


def write(f, res: dict, level: float) -> None:
    """Group ``slopes`` (replacing it), one subgroup per task and gait."""
    from gaitjax.store import netcdf

    top = netcdf.fresh_group(f, "slopes", v_min=V_MIN, s_max=S_MAX, ci_level=float(level),
                             ci_method="Clopper-Pearson exact binomial interval, pointwise per angle",
                             steepest_rule="estimate: last angle of the run from the gentlest with success >= 0.5; "
                                           "lo: the same run with the interval's lower end >= 0.5; hi: the last "
                                           "angle whose upper end is >= 0.5")
    nan = lambda v: math.nan if v is None else float(v)  # noqa: E731
    for (task, g), r in res.items():
        grp = top.create_group(f"{task}_{g}")
        d = netcdf.scale(grp, "angle", r["angles"], units="degree", long_name=TASKS[task]["axis"])
        netcdf.variable(grp, "success", r["fraction"], (d,), units="1", long_name=f"success fraction: {r['rule']}",
                        ancillary_variables="success_lo success_hi success_k success_n")
        for end, key in (("lo", "ci_lo"), ("hi", "ci_hi")):
            netcdf.variable(grp, f"success_{end}", np.asarray(r[key], float), (d,), units="1",
                            long_name=f"{'lower' if end == 'lo' else 'upper'} end of the {100 * level:g} % "
                            "Clopper-Pearson interval of the success fraction")
        netcdf.variable(grp, "success_k", r["k"], (d,), units="1", long_name="successful rollouts")
        netcdf.variable(grp, "success_n", r["n"], (d,), units="1", long_name="rollouts")
        grp.attrs.update({"steepest": nan(r["estimate"]), "steepest_lo": nan(r["lo"]), "steepest_hi": nan(r["hi"]),
                          "steepest_units": "degree", "at_end": int(r["at_end"]), "rule": r["rule"],
                          "source": r["source"], "source_file": r["file"], "window_s": r["window"],
                          "seed_value_deg": TASKS[task]["seed"][GAITS.index(g)],
                          "seed_note": TASKS[task]["seed_note"],
                          "gait_params": json.dumps(r["params"]) if r["params"] else ""})


def add_arguments(ap) -> None:
    ap.add_argument("--fh-after", default=None,
                    help="the slopes' climbing gait after optimisation: an f_h optimisation file "
                         "(sweeps/rhex_climb_fh.toml) or name=value,... settings")
    ap.add_argument("--ft-after", default=None, help="the traversal gait after optimisation (f_t), likewise")
    ap.add_argument("--climb-spec", default=None, help="the climbing slope spec (default the shipped "
                                                       "rhex_slopes_climb_cpu; GPU: rhex_slopes_climb)")
    ap.add_argument("--traverse-spec", default=None, help="the traversal slope spec (default rhex_slopes_traverse_cpu)")


def run(a, say) -> dict:
    """The ``--only slopes`` part of ``gaitjax study rhex``."""
    return slopes(out=a.output, after={"climb": a.fh_after, "traverse": a.ft_after},
                  specs={"climb": a.climb_spec, "traverse": a.traverse_spec}, level=a.level, log=say)


__all__ = ["RULE", "S_MAX", "TASKS", "V_MIN", "evaluate_file", "report", "slopes", "steepest_slope", "success",
           "write"]
