"""Which property of grass makes RHex's high-feedback gaits stall? The analysis of
``sweeps/rhex_grass_factorial_cpu.toml`` by rule (C7) of gaitjax/studies/RHEX.md.

For each of the 2^4 combinations of roughness, friction, contact time constant and damping ratio
(each at grass's value or linoleum's), along the line of k_ff: the stall point k_ff* (the least
k_ff whose mean f_e over the surviving trials exceeds ``--factor`` times the line's least mean;
a cell surviving fewer than half its trials counts as stalled; no stall: past the line's end),
then each property's main effect on k_ff* (mean with it at linoleum's value minus mean at
grass's) and whether it reaches ``--effect`` (the rule's 3). Also each property's main effect on
the line's least f_e and on its speed there.

usage: python benchmarks/rhex_grass_factorial.py FILE.h5 [--factor 2] [--effect 3] [--json OUT]
"""

from __future__ import annotations

import argparse
import itertools
import json

import numpy as np

PROPS = ("terrain.roughness", "terrain.friction", "terrain.timeconst", "terrain.dampratio")


def stall_point(fe: np.ndarray, surv: np.ndarray, kff: np.ndarray, factor: float) -> float:
    """The least k_ff whose cell is stalled, (C7): mean f_e above ``factor`` x the line's least
    mean f_e, or survival below 0.5; past the line's end (one step beyond it) if none is."""
    ok = (surv >= 0.5) & np.isfinite(fe)
    if not ok.any():
        return float(kff[0])
    least = float(np.min(fe[ok]))
    stalled = np.nonzero(~ok | (fe > factor * least))[0]
    step = float(kff[1] - kff[0]) if kff.size > 1 else 1.0
    return float(kff[stalled[0]]) if stalled.size else float(kff[-1] + step)


def analyse(path: str, factor: float = 2.0, effect: float = 3.0) -> dict:
    import xarray as xr

    ds = xr.open_dataset(path, engine="h5netcdf")
    kff = ds["clock.k_ff"].values.astype(float)
    rows = []
    for combo in itertools.product(*[range(ds.sizes[p]) for p in PROPS]):
        sel = {p: i for p, i in zip(PROPS, combo)}
        cell = ds.isel(sel)
        fe = cell["f_e.mean"].values.astype(float)
        surv = cell["survival"].values.astype(float)
        spd = cell["speed.mean"].values.astype(float)
        ok = (surv >= 0.5) & np.isfinite(fe)
        best = int(np.argmin(np.where(ok, fe, np.inf))) if ok.any() else 0
        rows.append(dict(
            linoleum={p: bool(i) for p, i in sel.items()},  # index 1: linoleum's value
            k_stall=stall_point(fe, surv, kff, factor),
            least=float(fe[best]) if ok.any() else float("inf"), at=float(kff[best]),
            speed=float(spd[best]) if ok.any() else float("nan"),
            fe=[float(v) for v in fe], survival=[float(v) for v in surv]))
    effects = {}
    for p in PROPS:
        lin = [r for r in rows if r["linoleum"][p]]
        gra = [r for r in rows if not r["linoleum"][p]]
        eff = {k: float(np.mean([r[k] for r in lin]) - np.mean([r[k] for r in gra]))
               for k in ("k_stall", "least", "speed", "at")}
        eff["cause"] = bool(eff["k_stall"] >= effect)
        effects[p] = eff
    return dict(k_ff=kff.tolist(), factor=factor, effect=effect, rows=rows, effects=effects)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("--factor", type=float, default=2.0)
    ap.add_argument("--effect", type=float, default=3.0)
    ap.add_argument("--json")
    a = ap.parse_args()
    r = analyse(a.path, a.factor, a.effect)
    short = {"terrain.roughness": "bumps", "terrain.friction": "friction",
             "terrain.timeconst": "timeconst", "terrain.dampratio": "dampratio"}
    print(f"k_ff line: {', '.join(f'{v:g}' for v in r['k_ff'])}; stall: mean f_e > {a.factor:g} x the "
          "line's least (or survival < 0.5)")
    print("| " + " | ".join(f"{short[p]} as linoleum" for p in PROPS) + " | k_ff* | least f_e | at k_ff | speed there |")
    print("|" + "---|" * (len(PROPS) + 4))
    for row in r["rows"]:
        flags = " | ".join("yes" if row["linoleum"][p] else "-" for p in PROPS)
        print(f"| {flags} | {row['k_stall']:g} | {row['least']:.3g} | {row['at']:g} | {row['speed']:.3f} |")
    print("main effects (linoleum's value minus grass's, mean over the other factors' 8 combinations):")
    for p, e in r["effects"].items():
        print(f"  {short[p]:9s}: k_ff* {e['k_stall']:+.2f} ({'a cause' if e['cause'] else 'not a cause'} by "
              f"the rule's {a.effect:g}); least f_e {e['least']:+.3f}; its k_ff {e['at']:+.2f}; "
              f"speed there {e['speed']:+.3f} m/s")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(r, f, indent=1)


if __name__ == "__main__":
    main()
