"""Do a model's fast symmetric gaits stand? The fast-bounds test of gaitjax/studies/MINITAUR.md.

    python benchmarks/minitaur_fast_bounds.py base.h5 base_seed1.h5 sr01.h5 ... [--split 0.5]

Each file is a replicated sweep over ``ellipse.period`` x ``ellipse.lag`` of one model
(``sweeps/minitaur_fast_bounds_cpu.toml`` through ``benchmarks/variant_fidelity.py``, one file a
model variant; axes before those two, such as ``servo.kd``, make each of their values a model of its
own). A cell is stable when at least half its replicates survive (the studies' rule).
Per file: the stable cells among the fast ones (period below ``--split``) and among the slow
ones (the control), the replicates surviving in each set with a 95 % Wilson interval, and the
rule, fixed before the runs against the first file (the shipped model): a variant **makes the
fast gaits fall** when at least 90 % of its fast cells are unstable (the seed's finding) while
its slow cells keep at least half as many stable cells as the first file's (a model that makes
everything fall does not count). Exit status 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from gaitjax.errors import UserError  # noqa: E402
from gaitjax.store.panels import load_results  # noqa: E402
from gaitjax.studies.minitaur import wilson  # noqa: E402


def summarize(path: str, split: float) -> list[tuple[str, dict]]:
    """``[(label, counts)]`` of a file: one entry, labelled by the file's name, for a sweep over
    ``ellipse.period`` x ``ellipse.lag``; one per combination of any axes before those two
    (labelled ``name [param=value, ...]``), each counted as its own model."""
    d = load_results(path, "cot")
    names = [ax.name for ax in d.axes]
    if not d.replicates or names[-2:] != ["ellipse.period", "ellipse.lag"]:
        raise UserError(f"{path}: needs a replicated file over ellipse.period x ellipse.lag, the last "
                        f"two axes (axes: {', '.join(names)})")
    # survival as the studies count it (done and not failed: a gait that stands but makes no
    # progress survives, with a CoT that is not finite)
    alive = np.rint(d.survival * d.replicates).astype(int)
    fast = d.axes[-2].coords < split
    lead = d.axes[:-2]
    res = []
    for idx in np.ndindex(*(len(ax.coords) for ax in lead)):
        label = Path(path).stem
        if lead:
            label += " [" + ", ".join(f"{ax.short}={ax.coords[k]:g}" for ax, k in zip(lead, idx)) + "]"
        out = {}
        for name, rows in (("fast", fast), ("slow", ~fast)):
            s, a = d.survival[idx][rows], alive[idx][rows]
            out[name] = {"cells": int(s.size), "stable": int((s >= 0.5).sum()),
                         "alive": int(a.sum()), "rollouts": int(s.size * d.replicates)}
        res.append((label, out))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--split", type=float, default=0.5, help="period (s) below which a cell is fast")
    a = ap.parse_args(argv)
    try:
        rows = [row for f in a.files for row in summarize(f, a.split)]
    except UserError as e:
        print(f"minitaur_fast_bounds: error: {e}", file=sys.stderr)
        return 2
    ref_slow = rows[0][1]["slow"]["stable"]
    print(f"fast: period below {a.split:g} s; stable: survival >= 50 %; the rule against {rows[0][0]}")
    print("| model | fast cells stable | fast unstable | fast rollouts alive [95 %] | slow cells stable | "
          "slow rollouts alive [95 %] | makes the fast gaits fall |")
    print("|---|---:|---:|---|---:|---|---|")
    for f, r in rows:
        fa, sl = r["fast"], r["slow"]
        unst = 1 - fa["stable"] / fa["cells"]
        lo, hi = wilson(fa["alive"], fa["rollouts"])
        slo, shi = wilson(sl["alive"], sl["rollouts"])
        falls = unst >= 0.9 and sl["stable"] >= 0.5 * ref_slow
        verdict = "yes" if falls else ("no (everything falls)" if unst >= 0.9 else "no")
        print(f"| {f} | {fa['stable']} / {fa['cells']} | {100 * unst:.0f} % | "
              f"{fa['alive'] / fa['rollouts']:.2f} [{lo:.2f}, {hi:.2f}] | {sl['stable']} / {sl['cells']} | "
              f"{sl['alive'] / sl['rollouts']:.2f} [{slo:.2f}, {shi:.2f}] | {verdict} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
