"""Sensitivity of the Minitaur study to its calibrated parameters (gaitjax/studies/MINITAUR.md).

    python benchmarks/minitaur_sensitivity.py CAL.toml --out DIR [--size 32] [--replicates 4]
        writes DIR/base.toml and DIR/<param>_<x0.8|x1.2>.toml (the refined study CAL.toml, with its
        calibrated [fixed] values, on a size x size grid per symmetry) and prints "name spec" lines
    python benchmarks/minitaur_sensitivity.py CAL.toml --out DIR --report
        reads DIR/<name>.json (gaitjax study minitaur table --json) and prints how the minima and
        the stable bands move

Each calibrated parameter moves by -20 % and +20 %; one calibrated at 0 (a tilt, an integral gain
or a torque lag of zero) moves instead by its calibration grid's step (tilt +-0.15 rad; ki +20;
tau +4 ms: the two gains cannot go below 0).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from gaitjax.studies.minitaur import apply_values, interval_text  # noqa: E402

CALIBRATED = ("ellipse.depth", "ellipse.tilt", "servo.kp", "servo.kd", "servo.ki", "servo.tau")
ZERO_STEP = {"ellipse.tilt": (-0.15, 0.15), "servo.ki": (20.0,), "servo.tau": (0.004,)}


def fixed_values(text: str) -> dict:
    import tomllib

    doc = tomllib.loads(text)
    flat = {}
    for k, v in doc.get("fixed", {}).items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                flat[f"{k}.{kk}"] = vv
        else:
            flat[k] = v
    return flat


def variants(text: str) -> list[tuple[str, dict]]:
    fixed = fixed_values(text)
    out = [("base", {})]
    for p in CALIBRATED:
        if p not in fixed:
            continue
        v = float(fixed[p])
        if v == 0.0:
            steps = [(f"{'+' if s > 0 else '-'}{abs(s):g}", s) for s in ZERO_STEP.get(p, ())]
            out += [(f"{p}_{lab}", {p: round(v + s, 6)}) for lab, s in steps]
        else:
            out += [(f"{p}_x{f:g}", {p: round(v * f, 6)}) for f in (0.8, 1.2)]
    return out


def resize(text: str, size: int, replicates: int) -> str:
    text = re.sub(r"(linspace\s*=\s*\[[^\]]*,\s*)(\d+)(\s*\])", lambda m: f"{m.group(1)}{size}{m.group(3)}", text)
    return re.sub(r"(\[replicates\][^\[]*?\bn\s*=\s*)(\d+)", lambda m: f"{m.group(1)}{replicates}", text, flags=re.S)


def report(out: str, text: str) -> str:
    rows = []
    for name, change in variants(text):
        path = os.path.join(out, f"{name}.json")
        if not os.path.isfile(path):
            rows.append(f"{name:28s} (not run)")
            continue
        t = json.load(open(path))
        cells = []
        for lab, row in t["panels"].items():
            m = row["min"]
            where = "none" if m is None else f"{m['value']:.3g}{interval_text(m['lo'], m['hi'])} @ {m['period']:.2f} s {m['lag'] / math.pi:.2f}pi {m['gait']}"
            band = (f"unstable<0.5s {row['unstable_below_0.5s']:.0%}" if lab == "symmetric" else
                    f"out-of-band unstable {row['out_of_band_unstable']:.0%}, in-band stable {row['in_band_stable']:.0%}")
            cells.append(f"{lab[:4]}: {where}; {band}; stable {row['stable_fraction']:.0%}")
        what = ", ".join(f"{k}={v:g}" for k, v in change.items()) or "calibrated values"
        rows.append(f"{name:28s} {what}\n    " + "\n    ".join(cells))
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cal", help="the refined study spec with the calibrated values in [fixed]")
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--replicates", type=int, default=4)
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args()
    text = open(a.cal).read()
    if a.report:
        print(report(a.out, text))
        return 0
    os.makedirs(a.out, exist_ok=True)
    base = resize(text, a.size, a.replicates)
    for name, change in variants(text):
        spec = os.path.join(a.out, f"{name}.toml")
        with open(spec, "w") as fh:
            fh.write(apply_values(base, change, "sensitivity") if change else base)
        print(name, spec)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
