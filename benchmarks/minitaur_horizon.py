"""How a replicated Minitaur map's stable cells depend on the rollout's horizon.

    python benchmarks/minitaur_horizon.py MAP.h5 [--at 5,10,15,20] [--agree 0.95] [--json OUT]

MAP.h5 is a replicated sweep (``[replicates] n >= 2``) over ``ellipse.period`` x ``ellipse.lag``,
with or without an ``ellipse.symmetry`` axis, run with a horizon (``duration``) at least the
largest of ``--at``. A rollout's first T seconds are the T-second rollout (the same keys, the
same steps; checked on the CPU in gaitjax/studies/MINITAUR.md), so the map's survival at any
T up to its duration is read from each rollout's ``time_upright`` (the time of its first fall,
or the duration): upright at T when it has not fallen before T. A rollout flagged diverged or
invalid counts as fallen at every T (none did in the maps measured). A cell is stable at T when
at least half its replicates are upright at T (the studies' rule).

Printed per T and panel: the stable cells, the agreement of the stable/unstable classification
with the largest T's, and the seed's stability checks that read survival alone (symmetric: the
fraction of cells below 0.5 s unstable; antisymmetric, periods 0.3-0.6 s: the out-of-band cells
unstable and the in-band ones stable, the band [0.45 pi, 1.1 pi]); then the horizon criterion of
gaitjax/studies/MINITAUR.md: the shortest T whose classification agrees with the largest T's in
at least ``--agree`` of all cells. The CoT minima need the map's own window and are read with
``gaitjax study minitaur table --refined MAP.h5`` (at the map's duration only). Exit status 2 on
bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from gaitjax.errors import UserError  # noqa: E402

BAND = (0.45 * math.pi, 1.1 * math.pi)  # the seed's stable antisymmetric lags (section III-C)


def upright_at(time_upright: np.ndarray, failed: np.ndarray, broken: np.ndarray, t: float,
               duration: float) -> np.ndarray:
    """Rollouts upright at ``t`` (s): not fallen before ``t``; ``broken`` (diverged, invalid)
    rollouts never; at the full duration exactly the rollouts not failed."""
    if t >= duration - 1e-9:
        return ~failed
    return (time_upright >= t - 1e-9) & ~broken


def horizon_table(path: str, at: list[float], agree: float = 0.95) -> dict:
    import h5py

    if not os.path.isfile(path):
        raise UserError(f"{path}: no such file")
    with h5py.File(path, "r") as f:
        for k in ("ellipse.period", "ellipse.lag", "replicate", "time_upright", "failed"):
            if k not in f:
                raise UserError(f"{path}: not a replicated period x lag map (no {k!r})")
        period = f["ellipse.period"][:].astype(float)
        lag = f["ellipse.lag"][:].astype(float)
        labels = ([v.decode() if isinstance(v, bytes) else str(v) for v in f["ellipse.symmetry"][:]]
                  if "ellipse.symmetry" in f else ["all"])
        tu = f["time_upright"][:].astype(float)
        failed = f["failed"][:].astype(bool)
        broken = np.zeros_like(failed)
        for k in ("diverged", "invalid"):
            if k in f:
                broken |= f[k][:].astype(bool)
        done = f["done"][:].astype(bool) if "done" in f else np.ones_like(failed)
        duration = float(f.attrs["duration"]) if "duration" in f.attrs else float(np.max(tu))
    if not done.all():
        raise UserError(f"{path}: the sweep is not complete ({int(done.sum())} of {done.size} rollouts)")
    if tu.ndim == 3:  # (period, lag, replicate): one panel
        tu, failed, broken = tu[None], failed[None], broken[None]
    if tu.shape[:3] != (len(labels), len(period), len(lag)):
        raise UserError(f"{path}: axes must be [ellipse.symmetry,] ellipse.period, ellipse.lag, replicate")
    at = sorted(at)
    if at[-1] > duration + 1e-9:
        raise UserError(f"{path}: its horizon is {duration:g} s; --at asks for {at[-1]:g} s")
    P, L = np.meshgrid(period, lag, indexing="ij")
    stable = {t: upright_at(tu, failed, broken, t, duration).mean(axis=-1) >= 0.5 for t in at}
    ref = stable[at[-1]]
    rows = []
    for t in at:
        st = stable[t]
        row = {"t": t, "agree_with_last": float((st == ref).mean()), "panels": {}}
        for k, lab in enumerate(labels):
            s = st[k]
            pan = {"stable": int(s.sum()), "cells": int(s.size), "agree_with_last": float((s == ref[k]).mean())}
            if lab in ("symmetric", "all"):
                below = P < 0.5
                pan["unstable_below_0.5s"] = float((~s[below]).mean())
            if lab in ("antisymmetric", "all"):
                win = (P >= 0.3 - 1e-9) & (P <= 0.6 + 1e-9)
                inb = (L >= BAND[0] - 1e-9) & (L <= BAND[1] + 1e-9)
                if (win & ~inb).any():
                    pan["out_of_band_unstable"] = float((~s[win & ~inb]).mean())
                if (win & inb).any():
                    pan["in_band_stable"] = float(s[win & inb].mean())
            row["panels"][lab] = pan
        rows.append(row)
    chosen = next((r["t"] for r in rows if r["agree_with_last"] >= agree), at[-1])
    return {"file": path, "duration": duration, "at": at, "agree": agree, "rows": rows, "chosen": chosen}


def format_table(t: dict) -> str:
    labels = list(t["rows"][0]["panels"])
    head = ["T (s)", f"agrees with {t['at'][-1]:g} s"]
    for lab in labels:
        head += [f"{lab}: stable cells", f"{lab}: agrees"]
        if lab in ("symmetric", "all"):
            head.append(f"{lab}: below 0.5 s unstable")
        if lab in ("antisymmetric", "all"):
            head += [f"{lab}: out-of-band unstable", f"{lab}: in-band stable"]
    out = ["| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
    for r in t["rows"]:
        cells = [f"{r['t']:g}", f"{100 * r['agree_with_last']:.1f} %"]
        for lab in labels:
            p = r["panels"][lab]
            cells += [f"{p['stable']} / {p['cells']}", f"{100 * p['agree_with_last']:.1f} %"]
            if lab in ("symmetric", "all"):
                cells.append(f"{100 * p['unstable_below_0.5s']:.0f} %")
            if lab in ("antisymmetric", "all"):
                cells += [f"{100 * p.get('out_of_band_unstable', float('nan')):.0f} %",
                          f"{100 * p.get('in_band_stable', float('nan')):.0f} %"]
        out.append("| " + " | ".join(cells) + " |")
    out.append(f"\nthe horizon criterion (agreement with {t['at'][-1]:g} s at least "
               f"{100 * t['agree']:.0f} % of the cells): T = {t['chosen']:g} s")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("map")
    p.add_argument("--at", default="5,10,15,20", help="horizons (s), comma-separated")
    p.add_argument("--agree", type=float, default=0.95)
    p.add_argument("--json", help="also write the table as JSON")
    a = p.parse_args(argv)
    try:
        try:
            at = [float(x) for x in a.at.split(",") if x.strip()]
        except ValueError:
            raise UserError(f"--at: expected numbers separated by commas, got {a.at!r}") from None
        if not at or min(at) <= 0:
            raise UserError(f"--at: horizons must be positive, got {a.at!r}")
        if not 0 < a.agree <= 1:
            raise UserError(f"--agree: must lie in (0, 1], got {a.agree}")
        t = horizon_table(a.map, at, a.agree)
    except UserError as e:
        print(f"minitaur_horizon: error: {e}", file=sys.stderr)
        return 2
    print(format_table(t))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(t, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
