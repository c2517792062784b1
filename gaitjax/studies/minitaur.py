"""Minitaur seed study: the calibration's scores, and the seed's findings against our maps.

Two parts (``gaitjax study minitaur calibrate|table --help``):

- ``calibrate FILE``: score a calibration sweep (``sweeps/minitaur_calibration*.toml``) by the
  criterion of ``gaitjax/studies/MINITAUR.md`` and print the ranking; ``--apply SPEC -o OUT``
  writes a copy of a study spec with the chosen values in its ``[fixed]`` table.
- ``table --refined FILE [--broad FILE]``: the seed's findings (section III-C, Figs. 4-7; III-B,
  Figs. 2-3) beside a replicated map's: the stable region (survival at least ``--min-survival``)
  against the seed's stated bands as fractions of agreeing cells, each minimum with its interval
  and gait, and the broad study's local minima.

Objectives of the calibration (MINITAUR.md, written before any map of the model was made):

    S_A = (1/N) sum_g [not failed_g and speed_g >= v_min]        (survive and progress)
    S_B = (1/N) sum_g [not failed_g]                             (survival)

over the N rollouts of the calibration set (the sweep's ``ellipse.symmetry``, ``ellipse.period``
and ``ellipse.lag`` axes, and replicates where the file has them). The best candidate has the
largest S; candidates within 1/N of it are ties, broken by the larger mean forward speed (failed
rollouts counted as 0). Intervals of S are Wilson score intervals at 95 %.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass, field

import numpy as np

from gaitjax.errors import OneLineParser, UserError

#: the calibration set's axes: scored over, never chosen
SET_AXES = ("ellipse.symmetry", "ellipse.period", "ellipse.lag")
#: forward speed (m/s) a calibration rollout needs to count as progressing (objective A)
V_MIN = 0.05
OBJECTIVES = {"A": "survive and progress (not failed, speed >= 0.05 m/s)", "B": "survival (not failed)"}

# The seed's findings (section III-C and III-B). Periods in s, lags in rad.
SEED = {
    "symmetric_min": {"cot": 34.6, "period": 0.58, "lag": 1.1 * math.pi, "gait": "bound"},
    "antisymmetric_min": {"cot": 11.5, "period": 0.33, "lag": 0.9 * math.pi, "gait": "trot"},
    "symmetric_unstable_below": 0.5,  # "unstable in every phase offset condition at periods below 0.5 s"
    "antisymmetric_stable_lags": (0.45 * math.pi, 1.1 * math.pi),  # unstable below 0.45 pi and above 1.1 pi
    "broad_gaits": {"symmetric": ("bound", "pronk"), "antisymmetric": ("trot", "walk")},
}


def wilson(k, n, z: float = 1.959964):
    """Wilson score interval (lo, hi) of a binomial fraction k / n (arrays broadcast)."""
    k, n = np.asarray(k, float), np.asarray(n, float)
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return np.clip(c - h, 0, 1), np.clip(c + h, 0, 1)


@dataclass
class Candidate:
    values: dict  #: candidate axis -> value
    score: float
    lo: float
    hi: float
    speed: float  #: mean forward speed over the set, failed counted as 0 (m/s)
    survival: float  #: fraction not failed
    progress: float  #: fraction not failed and at least V_MIN forward
    n: int  #: calibration rollouts
    by_symmetry: dict = field(default_factory=dict)  #: symmetry -> (survival, progress)


def calibration_scores(path, objective: str = "A", v_min: float = V_MIN) -> list[Candidate]:
    """Every candidate of a calibration file, best first by ``objective`` (A or B), ties (within
    one calibration rollout of the best) broken by the mean forward speed."""
    from gaitjax.store.sweep_read import read_results

    if objective not in OBJECTIVES:
        raise UserError(f"unknown objective {objective!r} (valid: {', '.join(OBJECTIVES)})")
    axes, data, attrs = read_results(path)
    names = list(attrs["axis_names"])
    if not data["done"].all():
        left = int((~data["done"]).sum())
        raise UserError(f"{path}: {left} cells not computed yet; finish the sweep (gaitjax sweep SPEC -o {path})")
    for m in ("failed", "speed"):
        if m not in data:
            raise UserError(f"{path}: has no metric {m!r}; is it a Minitaur calibration sweep?")
    set_ax = [i for i, a in enumerate(names) if a in SET_AXES]
    cand_ax = [i for i, a in enumerate(names) if a not in SET_AXES]
    if not set_ax or not cand_ax:
        raise UserError(f"{path}: a calibration sweep needs candidate axes and calibration-set axes "
                        f"({', '.join(SET_AXES)}); it has {', '.join(names)}")
    failed = np.asarray(data["failed"]) != 0
    speed = np.where(failed, 0.0, np.nan_to_num(np.asarray(data["speed"], float), nan=0.0))
    prog = ~failed & (speed >= v_min)
    alive = ~failed
    # candidate axes first, then everything scored over (set axes, replicates) flattened
    extra = list(range(len(names), failed.ndim))
    order = cand_ax + set_ax + extra
    cshape = tuple(failed.shape[i] for i in cand_ax)

    def per_cand(a):
        return np.transpose(a, order).reshape(cshape + (-1,))

    P, A, V = per_cand(prog), per_cand(alive), per_cand(speed)
    n = P.shape[-1]
    sym = names.index("ellipse.symmetry") if "ellipse.symmetry" in names else None
    by_sym = {}
    if sym is not None:
        for k, label in enumerate(axes["ellipse.symmetry"]):
            sel = [slice(None)] * failed.ndim
            sel[sym] = slice(k, k + 1)
            by_sym[str(label)] = (per_cand(alive[tuple(sel)]).mean(-1), per_cand(prog[tuple(sel)]).mean(-1))
    hit = P if objective == "A" else A
    score = hit.mean(-1)
    lo, hi = wilson(hit.sum(-1), n)
    out = []
    for idx in np.ndindex(*cshape):
        vals = {names[i]: _val(axes[names[i]][k]) for i, k in zip(cand_ax, idx)}
        out.append(Candidate(vals, float(score[idx]), float(lo[idx]), float(hi[idx]), float(V[idx].mean()),
                             float(A[idx].mean()), float(P[idx].mean()), n,
                             {s: (float(a[idx]), float(p[idx])) for s, (a, p) in by_sym.items()}))
    best = max(c.score for c in out)
    floor = best - 1.0 / n - 1e-9  # within one calibration rollout of the best: a tie

    def key(c):
        tied = c.score >= floor
        return (not tied, -c.speed if tied else -c.score, -c.speed)

    out.sort(key=key)
    return out


def _val(v):
    return str(v) if isinstance(v, (str, np.str_)) else float(v)


def apply_values(spec_text: str, values: dict, note: str) -> str:
    """``spec_text`` with each ``values`` entry set in its ``[fixed]`` table (added if missing),
    each set line carrying ``note`` as a comment. An axis of the same parameter is an error."""
    lines = spec_text.splitlines()
    for name in values:
        if re.search(rf'^\s*param\s*=\s*"{re.escape(name)}"', spec_text, re.M):
            raise UserError(f"the spec sweeps {name} over an axis; the calibrated value cannot be fixed")
    try:
        start = next(i for i, ln in enumerate(lines) if ln.strip() == "[fixed]")
    except StopIteration:
        first = next((i for i, ln in enumerate(lines) if ln.strip().startswith("[")), len(lines))
        lines[first:first] = ["[fixed]", ""]
        start = first
    end = next((i for i in range(start + 1, len(lines)) if lines[i].strip().startswith("[")), len(lines))
    while end > start + 1 and not lines[end - 1].strip():
        end -= 1
    for name, v in values.items():
        text = f"{name} = {v!r}" if not isinstance(v, str) else f'{name} = "{v}"'
        text = f"{text}  # {note}"
        pat = re.compile(rf"^\s*{re.escape(name)}\s*=")
        hit = next((i for i in range(start + 1, end) if pat.match(lines[i])), None)
        if hit is None:
            lines.insert(end, text)
            end += 1
        else:
            lines[hit] = text
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# The seed's findings against a map


def _lag_in(lag, lo, hi):
    return (lag >= lo - 1e-9) & (lag <= hi + 1e-9)


def seed_table(refined: str, broad: str | None = None, metric: str = "cot", min_survival: float = 0.5,
               tol_lag: float = 0.1 * math.pi) -> dict:
    """The refined (and broad) map's findings beside the seed's, as a dict of rows."""
    from gaitjax.analysis import low_cost_regions
    from gaitjax.gaits.ellipse import gait_name
    from gaitjax.store.panels import load_results

    d = load_results(refined, metric, None, min_survival)
    if d.survival is None:
        raise UserError(f"{refined}: a single-draw file; the table needs a replicated map ([replicates] n >= 2)")
    names = [a.name for a in d.axes]
    for a in ("ellipse.symmetry", "ellipse.period", "ellipse.lag"):
        if a not in names:
            raise UserError(f"{refined}: needs axes ellipse.symmetry, ellipse.period, ellipse.lag; has {', '.join(names)}")
    ax = {a.name: a for a in d.axes}
    si, pi_, li = names.index("ellipse.symmetry"), names.index("ellipse.period"), names.index("ellipse.lag")
    order = [si, pi_, li] + [i for i in range(len(names)) if i not in (si, pi_, li)]
    if len(order) > 3:
        raise UserError(f"{refined}: only the three axes symmetry, period, lag may vary; has {', '.join(names)}")
    surv = np.transpose(d.survival, order)
    vals = np.transpose(np.where(d.eligible(), d.values, np.inf), order)
    lo = np.transpose(d.lo, order)
    hi = np.transpose(d.hi, order)
    labels = [str(x) for x in ax["ellipse.symmetry"].coords]
    period = np.asarray(ax["ellipse.period"].coords, float)
    lag = np.asarray(ax["ellipse.lag"].coords, float)
    stable = surv >= min_survival
    out = {"file": refined, "metric": metric, "min_survival": min_survival, "replicates": d.replicates,
           "level": d.level, "panels": {}}
    P, L = np.meshgrid(period, lag, indexing="ij")
    for k, lab in enumerate(labels):
        s = 0.0 if lab == "symmetric" else 1.0
        st = stable[k]
        row = {"stable_fraction": float(st.mean()), "cells": int(st.size)}
        v = vals[k]
        if np.isfinite(v).any():
            i, j = np.unravel_index(np.argmin(v), v.shape)
            row["min"] = {"value": float(v[i, j]), "lo": float(lo[k][i, j]), "hi": float(hi[k][i, j]),
                          "period": float(period[i]), "lag": float(lag[j]), "survival": float(surv[k][i, j]),
                          "gait": gait_name(s, lag[j])}
        else:
            row["min"] = None
        seed = SEED[f"{lab}_min"]
        if lab == "symmetric":
            below = P < SEED["symmetric_unstable_below"]
            row["unstable_below_0.5s"] = float((~st[below]).mean()) if below.any() else float("nan")
            m = row["min"]
            row["checks"] = {
                "at least 90 % of the cells below 0.5 s unstable": row["unstable_below_0.5s"] >= 0.9,
                "the minimum a bound at 0.5 s or above": bool(m and m["gait"] == "bound" and m["period"] >= 0.5),
                "the minimum's CoT within 1.5x of 34.6": bool(m and seed["cot"] / 1.5 <= m["value"] <= seed["cot"] * 1.5),
            }
        else:
            blo, bhi = SEED["antisymmetric_stable_lags"]
            inband = _lag_in(L, blo, bhi)
            win = (P >= 0.3 - 1e-9) & (P <= 0.6 + 1e-9)
            outside = win & ~_lag_in(L, blo - tol_lag, bhi + tol_lag)
            row["out_of_band_unstable"] = float((~st[win & ~inband]).mean()) if (win & ~inband).any() else float("nan")
            row["in_band_stable"] = float(st[win & inband].mean()) if (win & inband).any() else float("nan")
            row["stable_outside_band_tol"] = int((st & outside).sum())
            row["stable_in_window"] = int((st & win).sum())
            m = row["min"]
            row["checks"] = {
                "stable lags within [0.45 pi, 1.1 pi] +- 0.1 pi for periods 0.3-0.6 s": row["stable_outside_band_tol"] == 0
                and row["stable_in_window"] > 0,
                "the minimum a trot within 0.05 s and 0.15 pi of (0.33 s, 0.9 pi)": bool(
                    m and m["gait"] == "trot" and abs(m["period"] - seed["period"]) <= 0.05
                    and abs(m["lag"] - seed["lag"]) <= 0.15 * math.pi),
                "the minimum's CoT within 1.5x of 11.5": bool(m and seed["cot"] / 1.5 <= m["value"] <= seed["cot"] * 1.5),
            }
        out["panels"][lab] = row
    if broad is not None:
        regs = low_cost_regions(broad, metric, factor=2.0, min_survival=min_survival)
        rows = []
        for r in regs:
            sym = str(r.panel.get("ellipse.symmetry", ""))
            rows.append({"panel": sym, "value": r.value, "lo": r.lo, "hi": r.hi, "survival": r.survival,
                         "period": r.point.get("ellipse.period"), "lag": r.point.get("ellipse.lag"), "gait": r.gait,
                         "cells": r.size, "seed_type": any(g in r.gait for g in SEED["broad_gaits"].get(sym, ()))})
        out["broad"] = {"file": broad, "regions": rows}
    return out


def format_table(t: dict) -> str:
    from gaitjax.tables import table

    pi = math.pi
    lines = [f"{t['file']}: {t['metric']}, {t['replicates']} replicates per cell, stable = survival >= "
             f"{t['min_survival']:.0%}; intervals {100 * t['level']:g} %"]
    rows = []
    for lab, row in t["panels"].items():
        seed = SEED[f"{lab}_min"]
        m = row["min"]
        ours = "no stable cell" if m is None else (
            f"{m['value']:.3g}{interval_text(m['lo'], m['hi'])} at {m['period']:.3g} s, {m['lag'] / pi:.2f} pi, "
            f"a {m['gait']} (survival {m['survival']:.0%})")
        rows.append([f"{lab}: minimum", f"{seed['cot']} at {seed['period']} s, {seed['lag'] / pi:.2f} pi, a {seed['gait']}", ours])
        if lab == "symmetric":
            rows.append([f"{lab}: stability", "unstable at every lag below 0.5 s",
                         f"{row['unstable_below_0.5s']:.0%} of the cells below 0.5 s unstable; "
                         f"{row['stable_fraction']:.0%} of all cells stable"])
        else:
            rows.append([f"{lab}: stability", "unstable at every period for lags below 0.45 pi and above 1.1 pi",
                         f"periods 0.3-0.6 s: {row['out_of_band_unstable']:.0%} of the out-of-band cells unstable, "
                         f"{row['in_band_stable']:.0%} of the in-band cells stable, "
                         f"{row['stable_outside_band_tol']} stable cells outside the band +- 0.1 pi; "
                         f"{row['stable_fraction']:.0%} of all cells stable"])
    lines.append(table(rows, headers=["finding", "seed", "gaitjax"], indent=""))
    for lab, row in t["panels"].items():
        for what, ok in row["checks"].items():
            lines.append(f"  [{'x' if ok else ' '}] {lab}: {what}")
    if "broad" in t:
        lines.append(f"broad study {t['broad']['file']}: low-cost regions (within 2x of the panel minimum)")
        rows = [[r["panel"], f"{r['value']:.3g}" + (f" [{r['lo']:.3g}, {r['hi']:.3g}]" if r["lo"] is not None else ""),
                 f"{r['period']:.3g} s, {r['lag'] / pi:.2f} pi", r["gait"], r["cells"],
                 "yes" if r["seed_type"] else "no"] for r in t["broad"]["regions"]]
        lines.append(table(rows, headers=["panel", t["metric"], "at", "gait", "cells", "a seed gait type"], indent=""))
    return "\n".join(lines)


def interval_text(lo, hi) -> str:
    """' [lo, hi]', or where a cell has fewer than two finite values (survivors that walked
    backwards have an infinite CoT and stay out of the mean) a note that it has no interval."""
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return " (no interval: fewer than 2 finite values)"
    return f" [{lo:.3g}, {hi:.3g}]"


def format_ranking(cands: list[Candidate], objective: str, top: int = 10) -> str:
    from gaitjax.tables import table

    n = cands[0].n
    rows = []
    for c in cands[:top]:
        rows.append([", ".join(f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{k}={v}"
                               for k, v in c.values.items()),
                     f"{c.score:.3f} [{c.lo:.3f}, {c.hi:.3f}]", f"{c.survival:.3f}", f"{c.progress:.3f}",
                     f"{c.speed:.3f}"]
                    + [f"{a:.2f}/{p:.2f}" for a, p in c.by_symmetry.values()])
    syms = list(cands[0].by_symmetry)
    head = ["candidate", f"S_{objective} (95 % Wilson)", "survival", "progress", "speed m/s"] + [
        f"{s} surv/prog" for s in syms]
    return (f"objective {objective}: {OBJECTIVES[objective]}; {n} calibration rollouts per candidate, "
            f"{len(cands)} candidates; ties within 1/{n} broken by speed\n" + table(rows, headers=head, indent=""))


def grid_edges(cands: list[Candidate], chosen: dict) -> list[str]:
    """The chosen values that lie on an edge of their candidate axis (its smallest or largest
    value, of at least three), each as a line saying so: there the objective's optimum may lie
    beyond the grid (the edge rule of gaitjax/studies/MINITAUR.md)."""
    out = []
    for k, v in chosen.items():
        if not isinstance(v, float):
            continue
        vals = sorted({c.values[k] for c in cands if isinstance(c.values.get(k), float)})
        if len(vals) < 3 or v not in (vals[0], vals[-1]):
            continue
        side = "smallest" if v == vals[0] else "largest"
        out.append(f"on the grid's edge: {k} = {v:g}, the {side} of {', '.join(f'{x:g}' for x in vals)}; "
                   "the optimum may lie beyond it")
    return out


def main(argv=None, prog: str = "gaitjax study minitaur") -> int:
    ap = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="part", required=True, parser_class=OneLineParser)
    c = sub.add_parser("calibrate", help="score a calibration sweep and choose the values")
    c.add_argument("file", help="results of sweeps/minitaur_calibration*.toml")
    c.add_argument("--objective", choices=sorted(OBJECTIVES), default="A")
    c.add_argument("--top", type=int, default=10, help="candidates to print")
    c.add_argument("--apply", metavar="SPEC", action="append", default=[],
                   help="a study spec to copy with the chosen values fixed (repeatable)")
    c.add_argument("--only", action="append", default=[],
                   help="apply only this calibrated parameter (repeatable; default all)")
    c.add_argument("-o", "--output", action="append", default=[], help="output spec for each --apply")
    t = sub.add_parser("table", help="the seed's findings against replicated maps")
    t.add_argument("--refined", required=True, help="replicated refined-study map (both symmetries)")
    t.add_argument("--broad", default=None, help="replicated (or single-draw) broad-study map")
    t.add_argument("--metric", default="cot")
    t.add_argument("--min-survival", type=float, default=0.5)
    t.add_argument("--json", default=None, help="also write the table as JSON")
    a = ap.parse_args(argv)
    try:
        if a.part == "calibrate":
            if len(a.apply) != len(a.output):
                raise UserError(f"every --apply needs its -o (got {len(a.apply)} --apply, {len(a.output)} -o)")
            cands = calibration_scores(a.file, a.objective)
            print(format_ranking(cands, a.objective, a.top))
            best = cands[0]
            chosen = {k: v for k, v in best.values.items() if not a.only or k in a.only}
            unknown = [k for k in a.only if k not in best.values]
            if unknown:
                raise UserError(f"--only {unknown[0]}: not a candidate axis of {a.file} "
                                f"(axes: {', '.join(best.values)})")
            print("chosen: " + ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                                         for k, v in chosen.items()))
            for line in grid_edges(cands, chosen):
                print(line)
            for spec, out in zip(a.apply, a.output):
                import os

                if not os.path.isfile(spec):
                    raise UserError(f"{spec}: no such spec")
                if os.path.abspath(spec) == os.path.abspath(out):
                    raise UserError(f"-o {out}: would overwrite the spec it copies")
                text = open(spec).read()
                note = f"calibrated, objective {a.objective}, {os.path.basename(a.file)}"
                with open(out, "w") as fh:
                    fh.write(apply_values(text, chosen, note))
                print(f"wrote {out}")
        else:
            if not 0 <= a.min_survival <= 1:
                raise UserError(f"--min-survival must be in [0, 1], got {a.min_survival:g}")
            tab = seed_table(a.refined, a.broad, a.metric, a.min_survival)
            print(format_table(tab))
            if a.json:
                import json

                with open(a.json, "w") as fh:
                    json.dump(tab, fh, indent=1, default=float)
    except UserError as e:
        print(f"gaitjax: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
