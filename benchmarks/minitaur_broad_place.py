"""What moves the Minitaur broad study's minima off the shortest period (gaitjax/studies/MINITAUR.md,
"What moves the broad minima off 0.5 s, over the whole panel").

    python benchmarks/minitaur_broad_place.py --out DIR [--spec sweeps/minitaur_broad_replicates.toml]
        [--size 32] [--replicates 4]
        writes DIR/<name>.toml for the five maps (five, ten, kd, ki, tilt) and prints "name spec" lines
    python benchmarks/minitaur_broad_place.py --out DIR --report
        reads DIR/<name>.json (gaitjax study minitaur table --refined MAP --json) and applies the rule

*five* is the broad spec with the 5 s calibration's servo and its broad path (kd 0.6, ki 0, tilt
0.3), *ten* the 10 s calibration's (kd 1.2, ki 20, tilt -0.3); kd, ki and tilt are *five* with
that one value switched to *ten*'s. A value is a cause of a panel's minimum's place when switching
it alone moves the minimum's period by at least ``CAUSE`` s from *five*'s, provided both ends put
the panel's minimum where the 64 x 64 maps did, within one period step.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from benchmarks.minitaur_sensitivity import resize  # noqa: E402  (the grid and replicates of a spec's text)
from gaitjax.studies.minitaur import apply_values, interval_text  # noqa: E402

FIVE = {"servo.kd": 0.6, "servo.ki": 0.0, "ellipse.tilt": 0.3}
TEN = {"servo.kd": 1.2, "servo.ki": 20.0, "ellipse.tilt": -0.3}
SWITCH = {"kd": "servo.kd", "ki": "servo.ki", "tilt": "ellipse.tilt"}
#: where the 64 x 64 broad maps (GPU) put each panel's minimum's period (s)
EXPECTED = {"five": {"symmetric": 0.5, "antisymmetric": 0.5},
            "ten": {"symmetric": 0.611, "antisymmetric": 0.889}}
CAUSE = 0.1  # s: the least move of the minimum's period that names a cause


def variants() -> list[tuple[str, dict]]:
    out = [("five", dict(FIVE)), ("ten", dict(TEN))]
    out += [(k, {**FIVE, p: TEN[p]}) for k, p in SWITCH.items()]
    return out


def period_step(spec_text: str) -> float:
    import tomllib

    doc = tomllib.loads(spec_text)
    ax = next(a for a in doc["axes"] if a["param"] == "ellipse.period")
    lo, hi, n = ax["linspace"]
    return (float(hi) - float(lo)) / (int(n) - 1)


def verdict(tables: dict, step: float) -> dict:
    """The rule on ``tables`` (name -> the table JSON): per panel, the check and each value's move."""
    out = {}
    for panel in ("symmetric", "antisymmetric"):
        per = {}
        for name, t in tables.items():
            m = t["panels"].get(panel, {}).get("min")
            per[name] = None if m is None else float(m["period"])
        ends = {e: per.get(e) for e in EXPECTED}
        ok = all(ends[e] is not None and abs(ends[e] - EXPECTED[e][panel]) <= step + 1e-9 for e in EXPECTED)
        moves = {k: (None if per.get(k) is None or per.get("five") is None else per[k] - per["five"]) for k in SWITCH}
        out[panel] = {"periods": per, "check": ok,
                      "causes": [k for k, d in moves.items() if ok and d is not None and abs(d) >= CAUSE - 1e-9],
                      "moves": moves}
    return out


def report(out: str, spec_text: str) -> str:
    rows, tables = [], {}
    for name, change in variants():
        path = os.path.join(out, f"{name}.json")
        if not os.path.isfile(path):
            rows.append(f"{name:6s} (not run)")
            continue
        t = tables[name] = json.load(open(path))
        cells = []
        for lab, row in t["panels"].items():
            m = row["min"]
            where = "none" if m is None else (f"{m['value']:.3g}{interval_text(m['lo'], m['hi'])} @ {m['period']:.3f} s "
                                              f"{m['lag'] / math.pi:.2f}pi {m['gait']} (survival {m['survival']:.0%})")
            cells.append(f"{lab[:4]}: {where}; stable {row['stable_fraction']:.0%}")
        what = ", ".join(f"{k}={v:g}" for k, v in change.items())
        rows.append(f"{name:6s} {what}\n    " + "\n    ".join(cells))
    step = period_step(spec_text)
    for panel, v in verdict(tables, step).items():
        mv = ", ".join(f"{k} {'-' if d is None else f'{d:+.3f} s'}" for k, d in v["moves"].items())
        rows.append(f"{panel}: check {'met' if v['check'] else 'NOT met (inconclusive)'}; moves from five: {mv}; "
                    f"causes: {', '.join(v['causes']) or 'none'}")
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "sweeps",
                                                  "minitaur_broad_replicates.toml"))
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--replicates", type=int, default=4)
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args()
    text = resize(open(a.spec).read(), a.size, a.replicates)
    if a.report:
        print(report(a.out, text))
        return 0
    os.makedirs(a.out, exist_ok=True)
    for name, change in variants():
        spec = os.path.join(a.out, f"{name}.toml")
        with open(spec, "w") as fh:
            fh.write(apply_values(text, change, f"broad place: {name}"))
        print(name, spec)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
