"""Algorithm 2 against algorithm 1 through one selector transition (gaitjax/studies/BIPED.md).

    python benchmarks/biped_alg2_transition.py [COURSE] [TRIAL]

records trial TRIAL (default 2) of course COURSE's (default I) "sbg-alg2" trials of `gaitjax
study biped` (its draw and key, seed 0) twice, with algorithm 2 and with algorithm 1 (the same
draw and key, only sbg.transition changed), and prints per run: the selector's gait changes,
when it fell, and over the 0.8 s after each change how far the CoM reference goes behind
where it started (m), the largest sagittal ZMP deviation |zmp_dev| (m, the selector's input) and
the ticks the Fig. 4 stabiliser clipped; also the deviation's mean and the fraction of ticks
within 5 mm of the sole's edge. About 3 minutes on 2 CPU cores.
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


EDGE = 0.035  #: m: a ZMP deviation within 5 mm of the sole's 40 mm half-length


def main(argv):
    from gaitjax.rollout import replicate_keys
    from gaitjax.studies import biped as B

    course = argv[0] if argv else "I"
    trial = int(argv[1]) if len(argv) > 1 else 2
    seed = 0
    ev = B.evaluator(B.DURATION)
    rows, labels = B.course_rows(20, seed)
    cells, reps = B.replicate_index(labels)
    want = [i for i, lab in enumerate(labels) if lab == (course, "sbg-alg2")]
    i = want[trial]
    runs = {"algorithm 2": dict(rows[i]), "algorithm 1": {**rows[i], "sbg.transition": 1.0}}
    out, tr = ev.record(B.row_params(ev, list(runs.values())),
                        replicate_keys(B.course_seed(seed), np.repeat(cells[i], 2), np.repeat(reps[i], 2)))
    gs = tr.pop("gait_state")
    t = ev.time
    dt = t[1] - t[0]
    g, com = np.asarray(gs.g), np.asarray(gs.com)
    zdev = np.asarray(tr["zmp_dev"])
    for j, name in enumerate(runs):
        ch = np.nonzero(np.diff(g[j]) != 0)[0]
        win = []
        for c in ch:
            if g[j][c + 1] == 4:
                continue
            a, b = c + 1, min(len(t), c + 1 + int(0.8 / dt))
            cx = com[j, a:b, 0]
            win.append({"t": round(float(t[a]), 3), "from": int(g[j][c]), "to": int(g[j][c + 1]),
                        "com_ref_min_minus_start_m": round(float(np.min(cx) - cx[0]), 5),
                        "max_abs_zmp_dev_x_m": round(float(np.max(np.abs(zdev[j, a:b, 0]))), 4),
                        "mean_zmp_dev_x_m": round(float(np.mean(zdev[j, a:b, 0])), 4),
                        "ticks_near_edge": round(float(np.mean(np.abs(zdev[j, a:b, 0]) > EDGE)), 3)})
        print(json.dumps({"run": name, "fell": bool(out["fell"][j]), "time_upright": round(float(out["time_upright"][j]), 2),
                          "stab_clipped": float(out["stab_clipped"][j]), "changes": win}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
