"""Which part of algorithm 2 makes the selector fall on course I (gaitjax/studies/BIPED.md).

    python benchmarks/biped_alg2_ablation.py [TRIALS]

runs course I's "sbg-alg2" trials of `gaitjax study biped` (their draws and keys, seed 0;
TRIALS of them, default 20) once per variant, each variant changing one part of algorithm 2
with everything else (draw, key, course) the same:

- ``alg2``: algorithm 2 whole (the C2 spline of eq. (13) and the Fig. 4 stabiliser);
- ``spline alone``: the stabiliser off (``sbg.stabiliser = 0``);
- ``no start acceleration``: the spline starts at zero acceleration instead of the old gait's
  (``sbg.spline_a0 = 0``);
- ``no end acceleration``: the spline ends at zero acceleration instead of the new gait's
  (``sbg.spline_a1 = 0``);
- ``neither acceleration``: both (a C1 spline of three segments, matching what algorithm 1's
  cubic matches);
- ``alg1``: algorithm 1's cubic (``sbg.transition = 1``).

and prints per variant the successes with their Clopper-Pearson 95 % interval, the falls, and
Fisher's exact p of its success rate against ``alg2``'s. About 8 minutes on 2 CPU cores.
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

VARIANTS = {
    "alg2": {},
    "spline alone": {"sbg.stabiliser": 0.0},
    "no start acceleration": {"sbg.spline_a0": 0.0},
    "no end acceleration": {"sbg.spline_a1": 0.0},
    "neither acceleration": {"sbg.spline_a0": 0.0, "sbg.spline_a1": 0.0},
    "alg1": {"sbg.transition": 1.0},
}


def main(argv):
    from gaitjax.stats import fisher_exact_p
    from gaitjax.studies import biped as B
    from gaitjax.studies.intervals import binomial_interval

    trials = int(argv[0]) if argv else 20
    seed = 0
    ev = B.evaluator(B.DURATION)
    rows, labels = B.course_rows(20, seed)
    cells, reps = B.replicate_index(labels)
    want = [i for i, lab in enumerate(labels) if lab == ("I", "sbg-alg2")][:trials]
    sub, c, r = [], [], []
    for change in VARIANTS.values():
        sub += [{**rows[i], **change} for i in want]
        c += [cells[i] for i in want]
        r += [reps[i] for i in want]
    res = B.run_rows(ev, sub, seed + 1000, cells=np.asarray(c), replicates=np.asarray(r))
    succ = np.asarray(res["success"]).reshape(len(VARIANTS), len(want)) > 0
    fell = np.asarray(res["fell"]).reshape(len(VARIANTS), len(want)) > 0
    up = np.asarray(res["time_upright"]).reshape(len(VARIANTS), len(want))
    base = int(succ[0].sum())
    for j, name in enumerate(VARIANTS):
        k = int(succ[j].sum())
        lo, hi = binomial_interval(k, len(want))
        print(json.dumps({"variant": name, "success": k, "trials": len(want),
                          "ci95": [round(float(lo), 3), round(float(hi), 3)], "fell": int(fell[j].sum()),
                          "failed_trials": [int(i) for i in np.nonzero(~succ[j])[0]],
                          "fall_times_s": [round(float(x), 2) for x in up[j][~succ[j]]],
                          "fisher_p_vs_alg2": float(fisher_exact_p(k, len(want), base, len(want)))}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
