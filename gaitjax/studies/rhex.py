"""RHex seed ("Gait Generation and Optimization for Legged Robots"): Table I and the sweet spots
of the coordination plane (Fig. 6), every measured entry with its interval over replicates.

Run ``gaitjax study rhex -o rhex.h5``. Four parts (``--only table1`` / ``sweet-spots`` / ``slopes``
/ ``overheating``; the default is the first two):

- **Table I** (section IV-A.1, optimisation of the walking gait for f_e and f_s): the seed lists,
  for the f_e and the f_s optimisation, the specific resistance and the velocity before and
  after, and how many of its Nelder-Mead descents succeeded (4 of 10 for f_e, 2 of 5 for f_s).
  A trial is the seed's: an 8 m run between two lines on linoleum (the specs' ``[trial]``,
  :mod:`gaitjax.metrics.trial`), P_av and v_av from the start line to the finish line, a
  trial not finished within the specs' ``duration`` failed. *Before* is the hand-made tripod
  the specs start from (their ``init`` values); each *descent* is one Nelder-Mead run of
  ``gaitjax optimize sweeps/rhex_walk_fe.toml`` (``[optimize] instances`` of them, each from
  the hand-made start perturbed, ``starts = "perturbed"``), given by ``--fe-after`` /
  ``--fs-after`` (the optimisation file; or ``name=value,...`` settings over the start, one
  gait that is not a descent). The hand-made start and every descent's best are re-evaluated
  together on ``--replicates`` fresh trials each (replicate r of gait g has the key
  ``replicate_keys(seed, g, r)``, a stream no optimisation used), and f_e (RHex eq. (5)), f_s
  (RHex eq. (6)), the speed and the aerial-phase fraction are reported as the mean over the
  finished trials with its expanded percentile bootstrap interval
  (:func:`gaitjax.stats.reduce_replicates`), the survival (finished, not fallen) with its
  Clopper-Pearson interval.

  **Success rule** (fixed before any descent was run; :func:`descent_success`). A descent of
  the optimisation of criterion c (f_e or f_s) *succeeds* when its best gait, re-evaluated on
  the fresh trials,

  1. finishes at least :data:`SUCCESS_MIN_SURVIVAL` (80 %) of them (the seed's failed descents
     ended at gaits that "did not perform capably"), and
  2. has the upper end of its 95 % interval of the mean of c below the lower end of the
     hand-made start's 95 % interval of c over as many fresh trials: an improvement larger
     than the measurement noise of either (a start with no finished trial has lower end +inf).

  *After* is the successful descent whose re-evaluated mean of c is least; with none, the
  descent of least mean, marked as no success. The table reports successes out of descents.
  The seed's "Spec. Res." row of its f_s column is printed beside our f_e (the table does not
  say whether it is f_e or f_s; the row f_s gives ours). What the model cannot give is said
  so: the range on one set of batteries (no battery in the model).
- **Sweet spots** (section IV-B, Fig. 6): the best cell of each terrain's k_ff x k_cd panel of a
  replicated coordination sweep (``sweeps/rhex_coordination_replicates_cpu.toml``, the default,
  run into ``<output>.coordination.h5`` and resumed there; or ``--coordination FILE.h5``, e.g.
  of the GPU spec ``sweeps/rhex_coordination_replicates.toml``) with its ``[lo, hi]`` and
  survival (:func:`gaitjax.store.panels.panel_minima`), and how many of the panel's cells are
  statistically indistinguishable from it: eligible cells (survival >= ``--min-survival``)
  whose interval reaches down to the best cell's upper end, lo <= hi_best (the criterion of
  :func:`gaitjax.analysis.low_cost_regions`' ``plausible``), with the k_ff and k_cd range
  they span. Then where each sweet spot lies, with its uncertainty
  (:func:`plane_uncertainty`): every cell's replicates resampled ``--resamples`` times, the
  bootstrap confidence region of the minimum's location (:func:`gaitjax.stats.argmin_region`)
  and the test of the seed's claim (:data:`CLAIM`: grass's sweet spot at higher k_ff and lower
  k_cd than linoleum's, one-sided bootstrap p per axis, supported when both are below
  :data:`SEPARATION_ALPHA` = 0.05, fixed in advance; :func:`gaitjax.stats.minimum_separation`);
  ``--plot PNG`` draws each panel's mean map with the region and the resampled minima.
  ``--hpl FILE.h5`` sweeps the plane with the endurance-optimised gait, as the seed does: the
  best of an f_e optimisation file (h_pl vertices, clock speed, PD gains) in a copy of the
  coordination spec's ``[fixed]`` (``<output>.coordination.toml``), e.g. of the GPU spec
  ``sweeps/rhex_coordination_plane.toml`` (64 x 64 x 8, 4 m runs).
- **Slopes** (``--only slopes``, Table II and section IV-A.3): :mod:`gaitjax.studies.rhex_slopes`.
- **Overheating** (``--only overheating``, Table II's distance before a motor overheats):
  :mod:`gaitjax.studies.rhex_overheat`.

The HDF5 file (netCDF-4): ``table1`` over ``gait`` (before, after_fe, after_fs) with ``f_e``,
``f_s``, ``speed`` and ``survival``, each with ``_lo``, ``_hi``, ``_n``, the seed's values and the
quantities not computed in attributes; ``sweet_spots`` over ``panel`` (the terrains), see
:func:`write_sweet_spots`.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np

from gaitjax.errors import OneLineParser, UserError
from gaitjax.studies.rhex_common import checked_optimisation, parse_settings, start_gait  # noqa: F401 (start_gait re-exported)

#: the shipped specs of the two optimisations of Table I
SPECS = {"f_e": "rhex_walk_fe", "f_s": "rhex_walk_fs"}
#: the coordination sweep the sweet spots come from by default
COORDINATION = "rhex_coordination_replicates_cpu"
REPLICATES = 8  #: rollouts per gait by default
GAITS = ("before", "after_fe", "after_fs")
#: the seed's Table I: per optimisation, specific resistance and velocity (m/s) before and after,
#: and the descents that succeeded of those run
PAPER_TABLE1 = {"f_e": {"spec_res": (2.0, 0.6), "speed": (0.5, 1.2), "descents": (4, 10)},
                "f_s": {"spec_res": (4.0, 0.7), "speed": (0.8, 2.4), "descents": (2, 5)}}
#: the success rule of a descent (module doc, :func:`descent_success`): the least fraction of its
#: best's fresh trials that must finish
SUCCESS_MIN_SURVIVAL = 0.8


def descent_success(mean_hi, survival, start_lo, min_survival: float = SUCCESS_MIN_SURVIVAL):
    """The success rule (module doc), elementwise: the descent's best re-evaluated has survival
    >= ``min_survival`` and the upper end ``mean_hi`` of its interval of the criterion below the
    hand-made start's lower end ``start_lo`` (NaN, no finished trial of the start: +inf). A
    descent whose interval is NaN (no finished trial) fails."""
    hi = np.asarray(mean_hi, np.float64)
    lo = np.where(np.isnan(np.asarray(start_lo, np.float64)), np.inf, start_lo)
    ok = np.isfinite(hi) & (hi < lo) & (np.asarray(survival, np.float64) >= min_survival)
    return ok


#: Table I's quantities (and the text's beside it) the model does not give, and why
NOT_COMPUTED = {
    "battery_range": "range on one set of batteries (3.3 km, up from 750 m): not computed, the model has no "
                     "battery",
}
#: the quantities of Table I: metric, units, what
QUANTITIES = (("f_e", "1", "specific resistance P_av / (m g v_av) over the trial, RHex eq. (5), total power"),
              ("f_s", "s^2/m^2", "speed criterion P_av / (m g v_av^3) over the trial, RHex eq. (6)"),
              ("speed", "m/s", "average velocity v_av along the initial heading over the trial"),
              ("aerial", "1", "fraction of the trial's time with no foot in contact (aerial phase)"),
              ("trial_time", "s", "time from the start line to the finish line (the seed's hand-timed run)"))
#: the settings of the trial a Table I evaluation runs (from the optimisation files or the specs)
TRIAL_KEYS = ("trial.distance", "trial.start")


def table_seed(seed: int) -> int:
    """The seed of Table I's fresh trials: a stream that neither an optimisation's samples
    (``rollout_keys(spec.seed, row)``) nor its re-evaluation used."""
    return int(np.random.SeedSequence([int(seed), 0x7AB1E1]).generate_state(1)[0] % 2**31)


# ---- Table I -----------------------------------------------------------------------------------
def _content_of_spec(spec) -> dict:
    return {"duration": float(spec.duration), "settle": float(spec.settle),
            "start": start_gait(spec), "free": list(spec.free_names), "metric": spec.optimize.metric,
            "robot": spec.robot, "gait": spec.gait}


def parse_after(arg: str, spec, key: str) -> dict:
    """The *after* of ``--fe-after`` / ``--fs-after`` (criterion ``key``): an optimisation file,
    whose every descent (independent run) is read with its best (:func:`read_descents`), or
    ``name=value,...`` settings over the spec's start (one gait, no descent). Returns ``{"source",
    "content" (the trial and start it ran), "descents": [{"params", "run_cost"}], "settings"}``."""
    if os.path.isfile(arg):
        return read_descents(arg, key)
    gait = parse_settings(arg, spec)
    return {"source": f"settings {arg}", "content": None, "settings": True,
            "descents": [{"params": gait, "run_cost": math.nan}]}


def read_descents(path: str, key: str) -> dict:
    """Every descent of an optimisation file of RHex's clock gait for criterion ``key``: each
    independent run's best sample (``best/run_x``, over the file's fixed values), the file's
    trial, window and start (its spec content)."""
    from gaitjax.store import netcdf

    d = checked_optimisation(path, "clock", key, "Table I needs one",
                             key_hint=f" (--{key.replace('_', '')}-after)")
    with netcdf.open_file(path, "r") as f:
        content = json.loads(f.attrs["spec_content"])
        B = f["best"]
        run_x = np.asarray(B["run_x"][0]) if "run_x" in B else np.asarray(d.best_x)[:1]
        run_cost = np.asarray(B["run_cost"][0]) if "run_cost" in B else np.asarray(d.best_cost)[:1]
    fixed = {k: float(v) for k, v in content.get("fixed", {}).items()}
    start = {**fixed, **{fr["param"]: float(fr["init"]) for fr in content.get("free", [])}}
    descents = []
    for x, c in zip(run_x, run_cost):
        if not np.all(np.isfinite(x)):  # a run with no finite sample: its start stands for it
            descents.append({"params": None, "run_cost": math.inf})
            continue
        descents.append({"params": {**fixed, **{k: float(v) for k, v in zip(d.free, x)}},
                         "run_cost": float(c)})
    return {"source": f"{len(descents)} descent{'s' if len(descents) != 1 else ''} of {os.path.basename(path)}",
            "settings": False, "descents": descents,
            "content": {"duration": float(content["duration"]), "settle": float(content["settle"]),
                        "start": start, "free": list(d.free), "metric": d.metric,
                        "robot": d.attrs["robot"], "gait": d.attrs["gait"]}}


def _same_trial(a: dict, b: dict) -> bool:
    keys = set(a["start"]) | set(b["start"])
    return (a["duration"] == b["duration"] and a["robot"] == b["robot"]
            and all(a["start"].get(k) == b["start"].get(k) for k in keys))


def _reduce(met: dict, seed, resamples: int, level: float) -> dict:
    """One gait's rollouts ``met`` (metric -> (R,)): each quantity's mean over the finished
    trials with its interval, and the survival."""
    from gaitjax.studies import intervals as ci

    alive = np.asarray(met["failed"]) == 0
    vals = np.stack([np.asarray(met[q], np.float64) for q, *_ in QUANTITIES])
    red = ci.mean_interval(vals, np.broadcast_to(alive, vals.shape), resamples=resamples, seed=seed,
                           level=level)
    row = {}
    for j, (q, *_rest) in enumerate(QUANTITIES):
        row[q] = {"value": float(red["mean"][j]), "lo": float(red["mean_lo"][j]),
                  "hi": float(red["mean_hi"][j]), "n": int(red["n_ok"][j])}
    R = alive.size
    lo, hi = ci.binomial_interval(int(alive.sum()), R, level)
    row["survival"] = {"value": float(alive.mean()), "lo": float(lo), "hi": float(hi), "n": R,
                       "k": int(alive.sum())}
    return row


def table_one(*, replicates: int = REPLICATES, seed: int = 0, after=None, resamples: int = 2000,
              level: float = 0.95, duration: float | None = None, settle: float | None = None,
              trial: tuple | None = None, log=print) -> dict:
    """Evaluate Table I: the hand-made start and every descent's best, ``replicates`` fresh
    trials each (one batched evaluation), each descent judged by :func:`descent_success`.

    ``after``: ``{"f_e": arg, "f_s": arg}`` (:func:`parse_after`), either may be missing; the
    trial, window and start are the optimisation files' (both must agree) or the shipped
    specs'. ``duration``, ``settle``, ``trial`` ((distance, start) m; distance 0: the time
    window): others than those (tests). Returns ``{"gaits": {gait: row}, "descents": {key:
    [row]}, "successes": {key: (k, K) or None}, "settings": {...}}``, a row ``{"params",
    "source", "metrics" (replicates,) or None, quantity: {"value", "lo", "hi", "n"},
    "survival": {...}}`` (a descent's also ``success``, ``run_cost``)."""
    from gaitjax.batch import BatchEvaluator
    from gaitjax.registry import REGISTRY, get_evaluator
    from gaitjax.rollout import replicate_keys
    from gaitjax.shipped import resolve_spec
    from gaitjax.sweep.spec import load_spec

    if replicates < 1:
        raise UserError(f"--replicates must be at least 1, got {replicates}")
    specs = {k: load_spec(resolve_spec(v), REGISTRY) for k, v in SPECS.items()}
    srcs = {k: parse_after(a, specs[k], k) for k, a in (after or {}).items() if a}
    contents = [(k, s["content"]) for k, s in srcs.items() if s["content"] is not None]
    base = contents[0][1] if contents else _content_of_spec(specs["f_e"])
    for k, c in contents[1:]:
        if not _same_trial(base, c):
            raise UserError(f"the f_e and f_s optimisation files ran different trials or starts "
                            f"(duration, [fixed], init); Table I compares them on one")
    start = dict(base["start"])
    duration = float(base["duration"] if duration is None else duration)
    settle = float(base["settle"] if settle is None else settle)
    if not 0 <= settle < duration:
        raise UserError(f"--settle must lie in [0, duration), got {settle:g} for {duration:g}")
    if trial is not None:
        start["trial.distance"], start["trial.start"] = (float(x) for x in trial)
    tr = {k: start.get(k, 0.0) for k in TRIAL_KEYS}
    # the gaits: before, then each criterion's descents (a trial's settings override each one's)
    gaits = [("before", None, start)]
    for key in ("f_e", "f_s"):
        for i, dsc in enumerate(srcs.get(key, {"descents": []})["descents"]):
            p = dict(start if dsc["params"] is None else dsc["params"])
            p.update({k: v for k, v in start.items() if k in TRIAL_KEYS})
            gaits.append((key, i, p))
    ev = get_evaluator(base["robot"], base["gait"], duration, settle)
    bev = BatchEvaluator(ev)
    names = sorted({k for *_, p in gaits for k in p})
    defaults = ev.param_set.fill({}, ev.dtype)
    R = replicates
    flat = {n: np.repeat(np.array([p.get(n, defaults[n]) for *_, p in gaits], np.float64), R) for n in names}
    cells = np.repeat(np.arange(len(gaits), dtype=np.int64), R)
    reps = np.tile(np.arange(R, dtype=np.int64), len(gaits))
    t0 = time.perf_counter()
    done = bev.evaluate(bev.rows(flat, replicate_keys(table_seed(seed), cells, reps)))
    log(f"Table I: {len(gaits)} gait{'s' if len(gaits) != 1 else ''} x {R} trials "
        f"(time limit {duration:g} s) in {time.perf_counter() - t0:.1f} s")
    rows = []
    for gi, (key, i, p) in enumerate(gaits):
        met = {k: np.asarray(v)[gi * R:(gi + 1) * R] for k, v in done.metrics.items()}
        rows.append({"params": p, "metrics": met, **_reduce(met, [seed, gi], resamples, level)})
    before = rows[0]
    before["source"] = "hand-made tripod (the specs' init)"
    out = {"before": before}
    descents, successes = {}, {}
    for key, gname in (("f_e", "after_fe"), ("f_s", "after_fs")):
        mine = [(i, rows[gi]) for gi, (k, i, _) in enumerate(gaits) if k == key]
        if not mine:
            out[gname] = {"params": None, "source": None, "metrics": None}
            descents[key], successes[key] = [], None
            continue
        src = srcs[key]
        for i, r in mine:
            r["run_cost"] = src["descents"][i]["run_cost"]
            r["success"] = bool(descent_success(r[key]["hi"], r["survival"]["value"], before[key]["lo"]))
            r["source"] = f"{src['source']}: descent {i}" if not src["settings"] else src["source"]
        descents[key] = [r for _, r in mine]
        successes[key] = None if src["settings"] else (sum(r["success"] for _, r in mine), len(mine))
        ok = [r for _, r in mine if r["success"]]
        pool = ok or [r for _, r in mine]
        best = min(pool, key=lambda r: r[key]["value"] if math.isfinite(r[key]["value"]) else math.inf)
        best = dict(best)
        if not src["settings"]:
            j = descents[key].index(next(r for r in descents[key] if r["params"] is best["params"]))
            best["source"] = (f"{src['source']}: descent {j}, the best successful one" if ok
                              else f"{src['source']}: descent {j}, the least mean {key}; no descent succeeded")
        out[gname] = best
    return {"gaits": out, "descents": descents, "successes": successes,
            "settings": {"replicates": R, "seed": seed, "duration": duration, "settle": settle,
                         "robot": base["robot"], "terrain": "linoleum", "resamples": resamples,
                         "level": level, "trial_distance": float(tr["trial.distance"]),
                         "trial_start": float(tr["trial.start"]),
                         "success_min_survival": SUCCESS_MIN_SURVIVAL}}


def table_one_report(t1) -> str:
    """Table I as the seed lays it out, a column per optimisation, ours ``value [lo, hi]``
    beside the seed's value, successes out of descents; then each descent; then what is not
    computed."""
    from gaitjax.studies.intervals import fmt_ci
    from gaitjax.tables import table

    s = t1["settings"]
    g = t1["gaits"]
    pct = f"{100 * s['level']:g} %"

    def cell(gait, q):
        r = g[gait]
        if r["metrics"] is None:
            opt = "fe" if gait == "after_fe" else "fs"
            return f"not computed (no --{opt}-after)"
        v = r[q]
        return fmt_ci(v["value"], v["lo"], v["hi"])

    def surv(gait):
        r = g[gait]
        if r["metrics"] is None:
            return "-"
        v = r["survival"]
        return f"{v['k']}/{v['n']} [{v['lo']:.2f}, {v['hi']:.2f}]"

    rows = []
    for label, q, pk in (("Spec. Res. (f_e)", "f_e", "spec_res"), ("velocity (m/s)", "speed", "speed"),
                         ("f_s (s^2/m^2)", "f_s", None), ("aerial fraction", "aerial", None),
                         ("trial time (s)", "trial_time", None),
                         ("finished trials", None, None)):
        for when, i in (("before", 0), ("after", 1)):
            row = [f"{label} - {when}" if when == "before" else "  - after"]
            for opt, gafter in (("f_e", "after_fe"), ("f_s", "after_fs")):
                gait = "before" if when == "before" else gafter
                row.append(surv(gait) if q is None else cell(gait, q))
                row.append(f"{PAPER_TABLE1[opt][pk][i]:.1f}" if pk else "-")
            rows.append(row)
    desc = ["descents: success/total"]
    for opt in ("f_e", "f_s"):
        sc = t1["successes"][opt]
        desc.append("not computed (no descents)" if sc is None else f"{sc[0]} / {sc[1]}")
        desc.append("%d / %d" % PAPER_TABLE1[opt]["descents"])
    rows.append(desc)
    where = (f"{s['trial_distance']:g} m trials (start line {s['trial_start']:g} m ahead, time limit "
             f"{s['duration']:g} s)" if s["trial_distance"] > 0 else
             f"rollouts of {s['duration']:g} s (window from {s['settle']:g} s)")
    lines = [f"Table I: RHex 1.0 ({s['robot']}) on {s['terrain']}, {s['replicates']} fresh {where} per gait; "
             f"value [lo, hi]: {pct} interval over the finished trials (survival: Clopper-Pearson)",
             table(rows, headers=["", "f_e optimisation", "seed", "f_s optimisation", "seed"])]
    for gait in ("after_fe", "after_fs"):
        if g[gait]["source"]:
            lines.append(f"  {gait}: {g[gait]['source']}")
    drows = []
    for opt in ("f_e", "f_s"):
        for i, r in enumerate(t1["descents"][opt]):
            drows.append([f"{opt} #{i}", fmt_ci(r[opt]["value"], r[opt]["lo"], r[opt]["hi"]),
                          fmt_ci(r["speed"]["value"], r["speed"]["lo"], r["speed"]["hi"]),
                          fmt_ci(r["aerial"]["value"], r["aerial"]["lo"], r["aerial"]["hi"]),
                          f"{r['survival']['k']}/{r['survival']['n']}", f"{r['run_cost']:.3g}",
                          "yes" if r["success"] else "no"])
    if drows:
        b = g["before"]
        lines.append(f"Descents: each best re-evaluated; success: finished >= {s['success_min_survival']:.0%} and "
                     f"hi < the start's lo (f_e {b['f_e']['lo']:.3g}, f_s {b['f_s']['lo']:.3g})")
        lines.append(table(drows, headers=["descent", "criterion [lo, hi]", "speed [lo, hi]", "aerial [lo, hi]",
                                           "finished", "its own best", "success"]))
    lines += [f"  {v}" for v in NOT_COMPUTED.values()]
    lines.append("  (the seed's 'Spec. Res.' of its f_s column may be f_s itself; ours of both is in the "
                 "f_s row)")
    return "\n".join(lines)


def _quantity_columns(rows) -> dict:
    from gaitjax.studies import intervals as ci

    nan = {"value": math.nan, "lo": math.nan, "hi": math.nan, "n": 0}
    qs = {}
    for q, units, doc in QUANTITIES:
        vals = [r[q] if r["metrics"] is not None else nan for r in rows]
        qs[q] = {k: [v[k] for v in vals] for k in ("value", "lo", "hi", "n")} | {
            "units": units, "long_name": f"mean over the finished trials: {doc}", "method": ci.CI_MEAN}
    vals = [r["survival"] if r["metrics"] is not None else nan for r in rows]
    qs["survival"] = {k: [v[k] for v in vals] for k in ("value", "lo", "hi", "n")} | {
        "units": "1", "long_name": "fraction of the trials finished (not fallen, finish line reached)",
        "method": ci.CI_RATE}
    return qs


RULE = ("a descent succeeds when its best, re-evaluated on the fresh trials, finishes at least "
        "success_min_survival of them and the upper end of its interval of the criterion's mean is below "
        "the lower end of the hand-made start's (gaitjax.studies.rhex.descent_success)")


def write_table_one(f, t1) -> None:
    """Group ``table1`` (replacing it): over ``gait`` (before, after_fe, after_fs; NaN where a
    gait was not given), ``f_e``, ``f_s``, ``speed``, ``aerial`` (means over the finished trials)
    and ``survival``, each with ``_lo``, ``_hi``, ``_n``, and ``successes`` / ``descents``
    (-1: no descents); the seed's Table I, the gaits' sources, the success rule and the
    quantities not computed in attributes. Group ``table1/by_descent`` over ``descent``
    (``f_e.0``, ...): the same quantities of every descent's best, its ``success`` and
    ``run_cost`` (its best cost in its own optimisation)."""
    from gaitjax.store import netcdf
    from gaitjax.studies import intervals as ci

    g = netcdf.fresh_group(f, "table1")
    s = t1["settings"]
    rows = [t1["gaits"][k] for k in GAITS]
    ci.write_table(g, "gait", GAITS, _quantity_columns(rows), s["level"],
                   dim_attrs={"long_name": "before: the hand-made tripod the specs start from; after_fe, "
                                           "after_fs: the best successful descents of the f_e and f_s "
                                           "optimisations (else their least mean)"})
    sc = [None, t1["successes"]["f_e"], t1["successes"]["f_s"]]
    for j, (name, doc) in enumerate((("successes", "descents that succeeded (the success rule)"),
                                     ("descents", "descents run"))):
        netcdf.variable(g, name, np.array([-1 if c is None else c[j] for c in sc], np.int64), (g["gait"],),
                        units="1", long_name=f"{doc}; -1: no descents")
    g.attrs["paper_table1"] = json.dumps(PAPER_TABLE1)
    g.attrs["not_computed"] = json.dumps(NOT_COMPUTED)
    g.attrs["success_rule"] = RULE
    g.attrs["sources"] = json.dumps({k: t1["gaits"][k]["source"] for k in GAITS})
    g.attrs["gait_params"] = json.dumps({k: t1["gaits"][k]["params"] for k in GAITS})
    for k, v in s.items():
        g.attrs[k] = v
    drows = [(opt, i, r) for opt in ("f_e", "f_s") for i, r in enumerate(t1["descents"][opt])]
    if drows:
        dg = g.create_group("by_descent")
        ci.write_table(dg, "descent", [f"{o}.{i}" for o, i, _ in drows], _quantity_columns([r for *_, r in drows]),
                       s["level"], dim_attrs={"long_name": "criterion.descent: each descent's best re-evaluated"})
        d = dg["descent"]
        netcdf.variable(dg, "success", np.array([r["success"] for *_, r in drows], np.int8), (d,), units="1",
                        long_name="the descent succeeded (the success rule)")
        netcdf.variable(dg, "run_cost", np.array([r["run_cost"] for *_, r in drows], np.float64), (d,),
                        units="1", long_name="the descent's best cost in its own optimisation (its criterion)")
        dg.attrs["criterion"] = json.dumps([o for o, *_ in drows])
        dg.attrs["success_rule"] = RULE
        dg.attrs["gait_params"] = json.dumps([r["params"] for *_, r in drows])


# ---- sweet spots -------------------------------------------------------------------------------
def sweet_spots(path, metric: str = "f_e", stat: str = "mean", min_survival: float = 0.5,
                x: str = "clock.k_ff", y: str = "clock.k_cd") -> list[dict]:
    """The best cell of each panel (terrain) of a replicated coordination file and the cells
    statistically indistinguishable from it (see the module docstring). Each entry: ``panel``,
    ``value``, ``lo``, ``hi``, ``survival``, ``point`` (every axis), ``index``,
    ``indistinguishable`` (cells, the best included), ``eligible`` (cells that may be best),
    ``cells`` (of the panel), and the ``x``, ``y`` range of the indistinguishable cells
    (``<axis>_range``)."""
    from gaitjax.store.panels import best_cells, load_results, panels_of

    d = load_results(path, metric, stat, min_survival)
    if not d.replicates:
        raise UserError(f"{path}: a single-draw file has no intervals; run a replicated spec such as "
                        "sweeps/rhex_coordination_replicates_cpu.toml")
    names = [a.name for a in d.axes]
    for a in (x, y):
        if a not in names:
            raise UserError(f"{path}: no axis {a!r} (axes: {', '.join(names)})")
    xi, yi = names.index(x), names.index(y)
    others = [i for i in range(len(names)) if i not in (xi, yi)]
    elig = d.eligible()
    out = []
    for (_coords, combo), pm in zip(panels_of(d, others), best_cells(d, others)):
        sel: list = [slice(None)] * len(names)
        for i, k in zip(others, combo):
            sel[i] = k
        sel = tuple(sel)
        e = elig[sel]
        entry = {"panel": pm.panel, "value": pm.value, "lo": pm.lo, "hi": pm.hi, "survival": pm.survival,
                 "point": pm.point, "index": pm.index, "cells": int(e.size), "eligible": int(e.sum()),
                 "indistinguishable": 0, f"{x}_range": (math.nan, math.nan),
                 f"{y}_range": (math.nan, math.nan)}
        if pm.value is not None and pm.hi is not None and math.isfinite(pm.hi):
            lo = d.lo[sel]
            same = e & np.isfinite(lo) & (lo <= pm.hi)
            same[tuple(pm.index[i] for i in sorted((xi, yi)))] = True
            entry["indistinguishable"] = int(same.sum())
            grids = np.meshgrid(*(np.asarray(d.axes[i].coords, float) for i in sorted((xi, yi))),
                                indexing="ij")
            for i, gr in zip(sorted((xi, yi)), grids):
                v = gr[same]
                entry[f"{names[i]}_range"] = (float(v.min()), float(v.max()))
        elif pm.value is not None:
            entry["indistinguishable"] = 1
        out.append(entry)
    return out


def sweet_spots_report(spots, path, metric: str = "f_e", x: str = "clock.k_ff", y: str = "clock.k_cd",
                       level: float = 0.95) -> str:
    from gaitjax.studies.intervals import fmt, fmt_ci
    from gaitjax.tables import table

    rows = []
    for s in spots:
        panel = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in s["panel"].items()) or "all"
        if s["value"] is None:
            rows.append([panel, "no cell survives", "-", "-", "-", f"0/{s['cells']}", "-", "-"])
            continue
        xr_, yr_ = s[f"{x}_range"], s[f"{y}_range"]
        rows.append([panel, fmt_ci(s["value"], s["lo"], s["hi"]), f"{s['survival']:.0%}",
                     fmt(s["point"][x], ".3g"), fmt(s["point"][y], ".3g"),
                     f"{s['indistinguishable']}/{s['eligible']}",
                     f"{fmt(xr_[0], '.3g')}-{fmt(xr_[1], '.3g')}", f"{fmt(yr_[0], '.3g')}-{fmt(yr_[1], '.3g')}"])
    xs, ys = x.split(".")[-1], y.split(".")[-1]
    head = [f"Sweet spots of {os.path.basename(str(path))}: the least mean {metric} of each panel with its "
            f"{100 * level:g} % interval over the surviving replicates; indistinguishable: eligible cells whose "
            "interval reaches the best's upper end (of the eligible cells)"]
    return "\n".join(head + [table(rows, headers=["panel", f"{metric} [lo, hi]", "survival", xs, ys,
                                                  "indistinguishable", f"{xs} range", f"{ys} range"])])


def write_sweet_spots(f, spots, path, metric: str, x: str, y: str, min_survival: float,
                      level: float) -> None:
    """Group ``sweet_spots`` (replacing it), over ``panel`` (the panels' labels): the best cell's
    ``<metric>`` with ``_lo``, ``_hi``, its ``survival``, its ``<x>`` and ``<y>``; the
    ``indistinguishable`` and ``eligible`` cell counts and the ``<x>_min`` ... ``<y>_max`` range
    of the indistinguishable cells."""
    from gaitjax.store import netcdf
    from gaitjax.studies import intervals as ci

    g = netcdf.fresh_group(f, "sweet_spots")
    labels = [", ".join(f"{k}={v}" for k, v in s["panel"].items()) or "all" for s in spots]
    num = lambda v: math.nan if v is None else float(v)  # noqa: E731
    ci.write_table(g, "panel", labels, {metric: {
        "value": [num(s["value"]) for s in spots], "lo": [num(s["lo"]) for s in spots],
        "hi": [num(s["hi"]) for s in spots], "units": "1",
        "long_name": f"least mean {metric} of the panel over the surviving replicates",
        "method": "expanded percentile bootstrap of the mean over the replicates (the sweep file's)"}},
        level, dim_attrs={"long_name": "panel of the coordination plane (terrain)"})
    p = g["panel"]
    netcdf.variable(g, "survival", np.array([num(s["survival"]) for s in spots]), (p,), units="1",
                    long_name="fraction of the best cell's replicates that survived")
    for a in (x, y):
        netcdf.variable(g, a.split(".")[-1], np.array([num(s["point"].get(a)) if s["point"] else math.nan
                                                       for s in spots]), (p,), units="1",
                        long_name=f"{a} of the best cell")
        for end, j in (("min", 0), ("max", 1)):
            netcdf.variable(g, f"{a.split('.')[-1]}_{end}", np.array([s[f"{a}_range"][j] for s in spots]),
                            (p,), units="1", long_name=f"{'least' if j == 0 else 'greatest'} {a} of the "
                            "cells indistinguishable from the best")
    for k, doc in (("indistinguishable", "eligible cells whose interval reaches the best cell's upper end "
                                         "(the best included)"),
                   ("eligible", "cells with survival >= min_survival"), ("cells", "cells of the panel")):
        netcdf.variable(g, k, np.array([s[k] for s in spots], np.int64), (p,), units="1", long_name=doc)
    g.attrs.update({"source_file": os.path.basename(str(path)), "metric": metric,
                    "min_survival": float(min_survival),
                    "criterion": "indistinguishable: lo_cell <= hi_best (the intervals of the cell and of the "
                                 "best overlap above the best's value), as gaitjax regions' plausible"})


#: the seed's claim (section IV-B): from linoleum's sweet spot to grass's, k_ff rises (more
#: feedback) and k_cd falls (less centralisation); tested at this level, fixed in advance
CLAIM = {"clock.k_ff": +1, "clock.k_cd": -1}
CLAIM_FROM, CLAIM_TO = "linoleum", "grass"
SEPARATION_ALPHA = 0.05
#: the parameters of an f_e optimisation's best that ``--hpl`` does not carry over: the plane's
#: axes and the terrain
HPL_SKIP = ("clock.k_ff", "clock.k_cd", "terrain.kind", "terrain.patch")
#: the parameter groups of the gait that --hpl carries over (the trial and the ground stay the plane's)
HPL_GROUPS = ("clock", "servo")


def hpl_from_file(path: str) -> dict[str, float]:
    """The endurance-optimised gait of ``--hpl``: the best of an f_e optimisation file
    (``gaitjax optimize sweeps/rhex_walk_fe.toml``, as ``--fe-after`` reads it), less the
    coordination gains and the terrain: the h_pl vertices (clock.u*, clock.a*, clock.b*), the
    clock speed and the PD gains, which the plane holds fixed (the seed's "h_pl generated from
    the endurance walking optimization")."""
    if not os.path.isfile(path):
        raise UserError(f"{path}: no such optimisation file (--hpl)")
    best = _best_of_file(path, "f_e")
    # the gait alone: its clock and servo values, never the optimisation's trial or terrain
    return {k: v for k, v in best.items() if k.split(".", 1)[0] in HPL_GROUPS and k not in HPL_SKIP}


def _best_of_file(path: str, key: str) -> dict[str, float]:
    """The best gait of an optimisation file of RHex's clock gait minimising ``key``, over all
    its descents, with the file's fixed values (:func:`rhex_common.best_of_optimisation`)."""
    from gaitjax.studies.rhex_common import best_of_optimisation

    return best_of_optimisation(path, "clock", key)


def coordination_spec_with_hpl(arg: str, hpl: dict, out_toml: str, source: str) -> str:
    """A copy of the coordination spec ``arg`` (path or shipped name) with the gait ``hpl`` in
    its ``[fixed]`` table, written to ``out_toml``; returns its path."""
    from gaitjax.shipped import resolve_spec
    from gaitjax.studies.minitaur import apply_values

    path = resolve_spec(arg)
    with open(path) as fh:
        text = apply_values(fh.read(), {k: float(v) for k, v in sorted(hpl.items())},
                            f"h_pl: best of {source}")
    text = text.replace('name = "', 'name = "hpl-', 1)
    with open(out_toml, "w") as fh:
        fh.write(text)
    return out_toml


def _panel_replicates(path, metric: str, x: str, y: str):
    """[(panel label dict, values (nx, ny, n), ok (nx, ny, n))] of a replicated file, x rows and
    y columns, and the x and y coordinates."""
    from gaitjax.store.panels import FAILED_METRIC
    from gaitjax.store.sweep_read import read_results

    axes, data, attrs = read_results(path)
    names = list(axes)
    if not attrs.get("replicates"):
        raise UserError(f"{path}: a single-draw file has no replicates to resample")
    for a in (x, y):
        if a not in names:
            raise UserError(f"{path}: no axis {a!r} (axes: {', '.join(names)})")
    if metric not in data:
        raise UserError(f"{path}: unknown metric {metric!r}")
    xi, yi = names.index(x), names.index(y)
    others = [i for i in range(len(names)) if i not in (xi, yi)]
    vals = np.asarray(data[metric], np.float64)
    ok = np.asarray(data["done"], bool)
    if FAILED_METRIC in data:
        ok &= np.asarray(data[FAILED_METRIC]) == 0
    vals = np.moveaxis(vals, [*others, xi, yi], list(range(len(names))))
    ok = np.moveaxis(ok, [*others, xi, yi], list(range(len(names))))
    import itertools

    out = []
    for combo in itertools.product(*(range(len(axes[names[i]])) for i in others)):
        label = {names[i]: (str(axes[names[i]][k]) if axes[names[i]].dtype.kind in "US"
                            else float(axes[names[i]][k])) for i, k in zip(others, combo)}
        out.append((label, vals[combo], ok[combo]))
    return out, np.asarray(axes[x], float), np.asarray(axes[y], float)


def plane_uncertainty(path, metric: str = "f_e", min_survival: float = 0.5, resamples: int = 2000,
                      seed: int = 0, level: float = 0.95, x: str = "clock.k_ff",
                      y: str = "clock.k_cd") -> dict:
    """Fig. 6 with its uncertainty: per panel the bootstrap confidence region of the sweet spot's
    location (:func:`gaitjax.stats.argmin_region`, ``resamples`` resamples of every cell's
    replicates, seed ``[seed, panel]``), and the test of the seed's claim (:data:`CLAIM`, from
    the linoleum panel to the grass panel, :func:`gaitjax.stats.minimum_separation` at
    :data:`SEPARATION_ALPHA`) when both panels are there. Returns ``{"panels": [(label,
    region)], "separation": result or None, "x", "y", "x_coords", "y_coords", settings}``."""
    from gaitjax.stats import argmin_region, minimum_separation

    panels, xc, yc = _panel_replicates(path, metric, x, y)
    regs = []
    for i, (label, v, ok) in enumerate(panels):
        regs.append((label, argmin_region(v, ok, axes=[xc, yc], resamples=resamples,
                                          seed=np.random.SeedSequence([seed, i]),
                                          min_survival=min_survival, level=level)))
    by_kind = {lab.get("terrain.kind"): (v, ok) for lab, v, ok in panels if len(lab) == 1}
    sep = None
    if CLAIM_FROM in by_kind and CLAIM_TO in by_kind:
        (va, oa), (vb, ob) = by_kind[CLAIM_FROM], by_kind[CLAIM_TO]
        sep = minimum_separation(va, oa, vb, ob, [xc, yc], [CLAIM[x], CLAIM[y]], resamples=resamples,
                                 seed=seed, min_survival=min_survival, alpha=SEPARATION_ALPHA,
                                 level=level)
    return {"panels": regs, "separation": sep, "x": x, "y": y, "x_coords": xc, "y_coords": yc,
            "metric": metric, "resamples": resamples, "seed": seed, "level": level,
            "min_survival": min_survival}


def plane_report(pu) -> str:
    """The confidence regions and the claim's test as text."""
    from gaitjax.studies.intervals import fmt

    xs, ys = pu["x"].split(".")[-1], pu["y"].split(".")[-1]
    pct = f"{100 * pu['level']:g} %"
    lines = [f"Location of each panel's least mean {pu['metric']} ({pu['resamples']} bootstrap resamples of every "
             f"cell's replicates, seed {pu['seed']}; a cell competes where its resampled survival is >= "
             f"{pu['min_survival']:g}): the {pct} region (smallest set of cells holding {pct} of the resamples' "
             "minima) and the minima's range"]
    for label, r in pu["panels"]:
        name = ", ".join(f"{v}" for v in label.values()) or "all"
        if r["observed"] < 0:
            lines.append(f"  {name}: no eligible cell")
            continue
        mode = r["coord_mode"]
        lines.append(
            f"  {name}: region {r['region_size']} of {np.asarray(r['counts']).size} cells "
            f"({100 * r['region_mass']:.1f} % of resamples{'' if r['complete'] else ', incomplete'}); most "
            f"frequent {xs}={fmt(mode[0])} {ys}={fmt(mode[1])}; {xs} in [{fmt(r['coord_lo'][0])}, "
            f"{fmt(r['coord_hi'][0])}], {ys} in [{fmt(r['coord_lo'][1])}, {fmt(r['coord_hi'][1])}]; "
            f"no minimum in {100 * r['none']:.1f} %; the map's own minimum {'in' if r['observed_in_region'] else 'NOT in'} "
            "the region")
    s = pu["separation"]
    if s is None:
        lines.append(f"  the seed's claim ({CLAIM_TO} vs {CLAIM_FROM}) not tested: the file lacks one of the panels")
    else:
        dirs = ", ".join(f"{k.split('.')[-1]} {'higher' if v > 0 else 'lower'}" for k, v in CLAIM.items())
        lines.append(
            f"Seed's claim, {CLAIM_TO}'s sweet spot vs {CLAIM_FROM}'s: {dirs}. Resamples in the claimed quadrant: "
            f"{100 * s['quadrant']:.1f} %; {xs}: {100 * s['fraction'][0]:.1f} % in the claimed direction, one-sided "
            f"p = {s['p'][0]:.4f}; {ys}: {100 * s['fraction'][1]:.1f} %, p = {s['p'][1]:.4f}; observed shift "
            f"{xs} {fmt(s['observed_diff'][0])}, {ys} {fmt(s['observed_diff'][1])}. Supported at alpha = "
            f"{s['alpha']:g} (both axes, intersection-union): {'YES' if s['supported'] else 'NO'}")
    return "\n".join(lines)


def write_plane(f, pu) -> None:
    """Into the group ``sweet_spots`` (made by :func:`write_sweet_spots`): over ``panel`` x
    ``<x>`` x ``<y>`` the bootstrap ``argmin_count`` and the ``region`` mask, over ``panel`` x
    ``resample`` the argmin cloud ``argmin_<x>``, ``argmin_<y>`` (NaN: none), over ``panel`` the
    region's size and mass and the cloud's quantiles; the claim's test in ``separation_*``
    variables and attributes."""
    from gaitjax.store import netcdf

    g = f["sweet_spots"]
    p = g["panel"]
    xs, ys = pu["x"].split(".")[-1], pu["y"].split(".")[-1]
    regs = [r for _, r in pu["panels"]]
    if len(regs) != p.shape[0]:
        raise ValueError("the plane's panels do not match the sweet spots'")
    dx = netcdf.scale(g, f"grid_{xs}", pu["x_coords"], units="1", long_name=pu["x"])
    dy = netcdf.scale(g, f"grid_{ys}", pu["y_coords"], units="1", long_name=pu["y"])
    dr = netcdf.scale(g, "resample", np.arange(pu["resamples"], dtype=np.int64), units="1",
                      long_name="bootstrap resample of every cell's replicates")
    netcdf.variable(g, "argmin_count", np.stack([np.asarray(r["counts"], np.int64) for r in regs]),
                    (p, dx, dy), units="1", long_name="bootstrap resamples whose least mean lies in the cell")
    netcdf.variable(g, "region", np.stack([np.asarray(r["region"], np.int8) for r in regs]), (p, dx, dy),
                    units="1", long_name=f"the {100 * pu['level']:g} % confidence region of the least mean's "
                    "location: the fewest cells holding that share of the resamples' minima")
    for j, a in enumerate((xs, ys)):
        netcdf.variable(g, f"argmin_{a}", np.stack([r["coords"][:, j] for r in regs]), (p, dr), units="1",
                        long_name=f"{a} of each resample's least mean (NaN: no eligible cell)")
        for end, key in (("lo", "coord_lo"), ("hi", "coord_hi")):
            netcdf.variable(g, f"argmin_{a}_{end}", np.array([r[key][j] for r in regs]), (p,), units="1",
                            long_name=f"{'lower' if end == 'lo' else 'upper'} {100 * pu['level']:g} % quantile "
                            f"of the resamples' minima's {a}")
    netcdf.variable(g, "region_size", np.array([r["region_size"] for r in regs], np.int64), (p,), units="1",
                    long_name="cells of the confidence region")
    netcdf.variable(g, "region_mass", np.array([r["region_mass"] for r in regs]), (p,), units="1",
                    long_name="fraction of the resamples whose minimum lies in the region")
    netcdf.variable(g, "argmin_none", np.array([r["none"] for r in regs]), (p,), units="1",
                    long_name="fraction of the resamples without an eligible cell")
    g.attrs.update({"argmin_resamples": int(pu["resamples"]), "argmin_seed": int(pu["seed"]),
                    "argmin_level": float(pu["level"]), "argmin_min_survival": float(pu["min_survival"]),
                    "argmin_method": "each cell's replicates resampled with replacement; mean over the resampled "
                                     "survivors; cells with resampled survival < min_survival ineligible "
                                     "(gaitjax.stats.argmin_region, seed [seed, panel])"})
    s = pu["separation"]
    if s is not None:
        da = netcdf.scale(g, "claim_axis", np.array([xs, ys], dtype=object), long_name="axis of the claim")
        netcdf.variable(g, "separation_direction", np.asarray(s["direction"], np.int64), (da,), units="1",
                        long_name=f"claimed sign of {CLAIM_TO}'s minimum's coordinate minus {CLAIM_FROM}'s")
        netcdf.variable(g, "separation_fraction", np.asarray(s["fraction"]), (da,), units="1",
                        long_name="fraction of the paired resamples in the claimed direction")
        netcdf.variable(g, "separation_p", np.asarray(s["p"]), (da,), units="1",
                        long_name="one-sided bootstrap p-value, (1 + #{not in the claimed direction}) / (1 + B)")
        netcdf.variable(g, "separation_observed", np.asarray(s["observed_diff"], float), (da,), units="1",
                        long_name=f"{CLAIM_TO}'s map minimum minus {CLAIM_FROM}'s")
        g.attrs.update({"separation_quadrant": float(s["quadrant"]), "separation_alpha": float(s["alpha"]),
                        "separation_supported": int(s["supported"]),
                        "separation_claim": f"{CLAIM_TO} vs {CLAIM_FROM}: " + ", ".join(
                            f"{k} {'+' if v > 0 else '-'}" for k, v in CLAIM.items()),
                        "separation_method": "independent resamples of the two panels (SeedSequence(seed).spawn(2)); "
                                             "supported when p < alpha on both axes (intersection-union test)"})


def coordination_file(arg: str, out: str, log=print) -> str:
    """The replicated coordination results file of ``--coordination``: an existing ``.h5`` as
    it is, else a spec (path or shipped name) run (or resumed) into ``<out>.coordination.h5``."""
    if arg.endswith((".h5", ".nc")):
        if not os.path.isfile(arg):
            raise UserError(f"{arg}: no such results file")
        return arg
    from gaitjax.registry import REGISTRY
    from gaitjax.runner import run_sweep
    from gaitjax.shipped import resolve_spec
    from gaitjax.sweep.spec import load_spec

    spec = load_spec(resolve_spec(arg), REGISTRY)
    if spec.replicates is None:
        raise UserError(f"{arg}: the spec has no [replicates]; the sweet spots need intervals")
    target = os.path.splitext(out)[0] + ".coordination.h5"
    t0 = time.perf_counter()
    rep = run_sweep(spec, target, progress=False)
    log(f"coordination: {spec.name}, {rep.computed} rollouts computed ({rep.failed} failed) in "
        f"{time.perf_counter() - t0:.1f} s into {target}")
    return target


def main(argv=None, prog: str = "gaitjax study rhex") -> int:
    ap = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="rhex.h5", help="HDF5 results file")
    ap.add_argument("--only", choices=("table1", "sweet-spots", "slopes", "overheating"), action="append",
                    help="a part (repeatable; default table1 and sweet-spots; slopes: "
                         "gaitjax.studies.rhex_slopes; overheating: gaitjax.studies.rhex_overheat)")
    ap.add_argument("--replicates", type=int, default=REPLICATES, help="rollouts per Table I gait")
    ap.add_argument("--fe-after", default=None,
                    help="Table I's f_e optimisation: its file (every descent) or name=value,... settings")
    ap.add_argument("--fs-after", default=None, help="Table I's f_s-optimised gait, likewise")
    ap.add_argument("--duration", type=float, default=None, help="Table I's rollout (s; default the specs')")
    ap.add_argument("--settle", type=float, default=None, help="start of Table I's window (s)")
    ap.add_argument("--trial-distance", type=float, default=None,
                    help="Table I's trial distance (m; default the optimisations'; 0: the time window)")
    ap.add_argument("--trial-start", type=float, default=None, help="Table I's start line (m ahead)")
    ap.add_argument("--coordination", default=COORDINATION,
                    help="a replicated coordination results file (.h5), or a spec to run into "
                         "OUTPUT.coordination.h5 (default the shipped " + COORDINATION + ")")
    ap.add_argument("--metric", default="f_e", help="the sweet spots' metric")
    ap.add_argument("--min-survival", type=float, default=0.5,
                    help="survival a cell needs to be a sweet spot")
    ap.add_argument("--hpl", default=None, metavar="FILE.h5",
                    help="sweep the plane with the endurance-optimised gait: the best of this f_e optimisation "
                         "file in the coordination spec's [fixed] (written to OUTPUT.coordination.toml)")
    ap.add_argument("--plot", default=None, metavar="PNG",
                    help="the sweet spots' figure: each panel's mean map, the confidence region, the minima")
    from gaitjax.studies import rhex_overheat, rhex_slopes

    rhex_slopes.add_arguments(ap)
    rhex_overheat.add_arguments(ap)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples of Table I's intervals")
    ap.add_argument("--level", type=float, default=0.95, help="confidence level of Table I's intervals")
    a = ap.parse_args(argv)
    only = set(a.only or ("table1", "sweet-spots"))
    try:
        if (a.trial_distance is None) != (a.trial_start is None):
            raise UserError("give --trial-distance and --trial-start together")
        if a.trial_distance is not None and not (a.trial_distance >= 0 and a.trial_start >= 0):
            raise UserError(f"--trial-distance and --trial-start must be >= 0 m, got {a.trial_distance:g}, "
                            f"{a.trial_start:g}")
        if a.replicates < 1 or a.resamples < 1 or not 0 < a.level < 1 or a.seed < 0:
            raise UserError(f"need --replicates >= 1, --resamples >= 1, 0 < --level < 1, --seed >= 0; got "
                            f"{a.replicates}, {a.resamples}, {a.level:g}, {a.seed}")
        folder = os.path.dirname(os.path.abspath(a.output))
        if not os.path.isdir(folder):
            raise UserError(f"{a.output}: no such directory {folder}")
        from gaitjax import preflight

        preflight.results_output(a.output, option="-o")  # checked before anything is computed
        from gaitjax.runtime import setup
        from gaitjax.store import netcdf
        from gaitjax.studies.intervals import info as ci_info

        setup()  # as the gaitjax command does: quiet logs, GAITJAX_CACHE (default ~/.cache/gaitjax)
        say = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
        t1 = spots = slope_res = heat_res = None
        if a.overheat_spec and "overheating" not in only:
            raise UserError("--overheat-spec applies to the overheating part (--only overheating)")
        if "slopes" in only:
            slope_res = rhex_slopes.run(a, say)
        if "overheating" in only:
            heat_res = rhex_overheat.run(a, say)
        if "table1" in only:
            t1 = table_one(replicates=a.replicates, seed=a.seed, after={"f_e": a.fe_after, "f_s": a.fs_after},
                           resamples=a.resamples, level=a.level, duration=a.duration, settle=a.settle,
                           trial=None if a.trial_distance is None else (a.trial_distance, a.trial_start), log=say)
        if a.hpl and "sweet-spots" not in only:
            raise UserError("--hpl applies to the sweet spots (--only sweet-spots)")
        if "sweet-spots" in only:
            coord = a.coordination
            if a.hpl:
                if coord.endswith((".h5", ".nc")):
                    raise UserError("--hpl needs --coordination to be a spec, not a results file")
                hpl = hpl_from_file(a.hpl)
                coord = coordination_spec_with_hpl(coord, hpl, os.path.splitext(a.output)[0] + ".coordination.toml",
                                                   os.path.basename(a.hpl))
                say(f"coordination spec with the h_pl of {a.hpl}: {coord}")
            path = coordination_file(coord, a.output, log=say)
            spots = sweet_spots(path, a.metric, min_survival=a.min_survival)
            plane = plane_uncertainty(path, a.metric, a.min_survival, a.resamples, a.seed, a.level)
            from gaitjax.store.panels import load_results

            spot_level = load_results(path, a.metric).level
        with netcdf.open_file(a.output, "a") as f:
            netcdf.describe(f, "gaitjax study rhex: Table I and the coordination plane's sweet spots, "
                               "with intervals", history=f"gaitjax study rhex: {', '.join(sorted(only))}")
            for k, v in ci_info(a.resamples, a.seed, a.level).items():
                f.attrs[k] = v
            if t1 is not None:
                write_table_one(f, t1)
            if slope_res is not None:
                rhex_slopes.write(f, slope_res, a.level)
            if heat_res is not None:
                rhex_overheat.write(f, heat_res, a.level)
            if spots is not None:
                write_sweet_spots(f, spots, path, a.metric, "clock.k_ff", "clock.k_cd", a.min_survival,
                                  spot_level)
                write_plane(f, plane)
                if a.hpl:
                    f["sweet_spots"].attrs["hpl_source"] = os.path.basename(a.hpl)
        if spots is not None and a.plot:
            from gaitjax.plot import plot_minimum_regions

            plot_minimum_regions(path, a.plot, plane)
    except UserError as e:
        print(f"gaitjax: error: {e}", file=sys.stderr)
        return 2
    if t1 is not None:
        print(table_one_report(t1))
    if slope_res is not None:
        print(rhex_slopes.report(slope_res))
    if heat_res is not None:
        print(rhex_overheat.report(heat_res))
    if spots is not None:
        print(sweet_spots_report(spots, path, a.metric, level=spot_level))
        print(plane_report(plane))
    print(f"wrote {a.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
