"""How far from toppling the biped's walks on the courses come (gaitjax/studies/BIPED.md, Table 3).

    python benchmarks/biped_zmp_margin.py [MODE ...]

records the 20 trials per course of `gaitjax study biped`'s Table 3 (their draws and keys, seed
0) for each MODE (default: static, sbg, sbg-alg2) and prints per course and mode the successes
and the distribution over the trials of each one's **smallest sagittal ZMP margin in single
support**: the sole's 40 mm half length less the measured ZMP's distance from the stance sole's
centre (the selector's input, (B7)), over the ticks with one sole loaded from the first step to
the walk's end or its fall (mm; 0 is the ZMP at the toe or heel edge, where the foot begins to
roll). Successful and failed trials apart: the margin of the failed ones shows what it looks
like before a fall. About 6 minutes on 2 CPU cores.
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

HALF_SOLE = 0.040  #: m
T_FIRST = 1.0  #: s: after the start from standing (sbg.t_start 0.80 s)


def margins(ev, tr, out):
    """Per recorded run: the smallest single-support sagittal ZMP margin (m) from T_FIRST to its
    fall or the end of its walk, and the fraction of those ticks within 5 mm of the edge."""
    from gaitjax.robots.biped import FZ_MIN  # N: a sole carrying less is unloaded

    t = ev.time
    dev = np.asarray(tr["zmp_dev"])[..., 0]
    fz = np.asarray(tr["fz"])
    single = (fz > FZ_MIN).sum(axis=-1) == 1
    gs = tr["gait_state"]
    t_done = np.asarray(gs.t_done)[:, -1]
    end = np.minimum(np.asarray(out["time_upright"]), np.where(np.isfinite(t_done), t_done, np.inf))
    res = []
    for j in range(dev.shape[0]):
        w = single[j] & (t >= T_FIRST) & (t <= end[j])
        m = HALF_SOLE - np.abs(dev[j][w])
        res.append((float(m.min()) if m.size else np.nan, float(np.mean(m < 0.005)) if m.size else np.nan))
    return res


def main(argv):
    from gaitjax.rollout import replicate_keys
    from gaitjax.studies import biped as B

    modes = argv or ["static", "sbg", "sbg-alg2"]
    seed = 0
    ev = B.evaluator(B.DURATION)
    rows, labels = B.course_rows(20, seed)
    cells, reps = B.replicate_index(labels)
    for course in B.COURSES:
        for mode in modes:
            idx = [i for i, lab in enumerate(labels) if lab == (course, mode)]
            out, tr = ev.record(B.row_params(ev, [rows[i] for i in idx]),
                                replicate_keys(B.course_seed(seed), cells[idx], reps[idx]))
            succ = np.asarray(out["success"]) > 0
            mg = margins(ev, tr, out)
            m = np.array([x[0] for x in mg]) * 1000
            near = np.array([x[1] for x in mg])

            def q(a):
                return [round(float(v), 1) for v in np.percentile(a, [0, 50, 100])] if a.size else None

            print(json.dumps({"course": course, "mode": mode, "success": int(succ.sum()), "trials": len(idx),
                              "min_margin_mm_successful_min_median_max": q(m[succ]),
                              "min_margin_mm_failed_min_median_max": q(m[~succ]),
                              "ticks_within_5mm_successful_median": (round(float(np.median(near[succ])), 4)
                                                                     if succ.any() else None)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
