"""Which property of the biped's yielding ground makes the gaits fall (gaitjax/studies/BIPED.md).

    python benchmarks/biped_yielding_factorial.py TC ZETA [TRIALS]

runs the multi-phase (mpg) and the pendulum (mlip) gait on a surface whose sole-floor contact
has solref (TC s, damping ratio ZETA) -- the yielding ground is (0.065, 0.4), the hard ground
(0.01, 1.0) -- with TRIALS (20) randomised trials each, the draws of Table 1's half-softness
snippet (seed 7), and prints one JSON line: successes, falls and the times of the falls. The
surface's solref is the module constant :data:`gaitjax.robots.biped.YIELDING`, set here before
the evaluator is built (it is read when the rollout is traced), at softness 1 on both surfaces.
About 3 minutes a condition on 2 CPU cores.
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    tc, zeta = float(argv[0]), float(argv[1])
    trials = int(argv[2]) if len(argv) > 2 else 20
    if not (tc > 0 and zeta > 0 and trials > 0):
        print("biped_yielding_factorial: TC, ZETA and TRIALS must be positive", file=sys.stderr)
        return 2
    import gaitjax.robots.biped as robot

    robot.YIELDING = (tc, zeta)
    from gaitjax.studies import biped as B

    t0 = time.time()
    ev = B.evaluator(B.DURATION)
    gaits = {k: v for k, v in B.GAITS.items() if k in ("mpg", "mlip")}
    conds = [((g, f"tc{tc:g}_z{zeta:g}"), {"sbg.mode": v, "course.soft1": 1.0, "course.soft2": 1.0})
             for g, v in gaits.items()]
    rows, labels = B._condition_rows(conds, trials, 7)
    cells, reps = B.replicate_index(labels)
    res = B.run_rows(ev, rows, 7, cells=cells, replicates=reps)
    summ = B.summarise(res, labels, [])
    lab = np.array([str(label[0]) for label in labels])
    out = {}
    for g in gaits:
        sel = lab == g
        fell = np.asarray(res["fell"])[sel] != 0
        up = np.asarray(res["time_upright"])[sel]
        k = summ[f"{g}/tc{tc:g}_z{zeta:g}"]
        out[g] = {"success": int(k["success"]), "trials": int(k["trials"]), "fell": int(fell.sum()),
                  "fall_times_s": sorted(round(float(t), 2) for t in up[fell])}
    print(json.dumps({"solref": [tc, zeta], "gaits": out, "wall_s": round(time.time() - t0, 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
