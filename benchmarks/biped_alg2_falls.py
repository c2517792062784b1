"""Where the selector with algorithm 2 falls on course I (gaitjax/studies/BIPED.md, Table 3).

    python benchmarks/biped_alg2_falls.py

runs course I's 20 "sbg-alg2" trials of `gaitjax study biped` (its draws and keys, seed 0),
then records the failed ones and prints, for each, when it fell and when the selector changed
gait (time, from, to; 0 static, 1 multi-phase, 2 pendulum, 3 defensive fall, 4 stopped: the
commanded steps walked). About 4 minutes on 2 CPU cores.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import json

import numpy as np

from gaitjax.studies import biped as B
from gaitjax.rollout import replicate_keys
seed = 0
ev = B.evaluator(B.DURATION)
rows, labels = B.course_rows(20, seed)
cells, reps = B.replicate_index(labels)
want = [i for i, l in enumerate(labels) if l in (("I", "sbg-alg2"),)]
sub = [rows[i] for i in want]
res = B.run_rows(ev, sub, B.course_seed(seed), cells=cells[want], replicates=reps[want])
fell = np.asarray(res["fell"]); up = np.asarray(res["time_upright"]); succ = np.asarray(res["success"])
print("alg2 course I: success", int((succ > 0).sum()), "fell", int((fell > 0).sum()))
fails = [k for k in range(len(want)) if succ[k] == 0]
print("failed trials", fails, "times", [round(float(up[k]), 2) for k in fails], "transitions", [float(np.asarray(res["transitions"])[k]) for k in fails])
# record the failed ones (batch) and the gait sequence of each
frows = [sub[k] for k in fails]
out, tr = ev.record(B.row_params(ev, frows), replicate_keys(B.course_seed(seed), cells[want][fails], reps[want][fails]))
gs = tr.pop("gait_state")
t = ev.time
g = np.asarray(gs.g); sel = np.asarray(gs.selected)
for j, k in enumerate(fails):
    ch = np.nonzero(np.diff(g[j]) != 0)[0]
    seq = [(round(float(t[c + 1]), 2), int(g[j][c]), int(g[j][c + 1])) for c in ch]
    print(json.dumps({"trial": k, "fall_t": round(float(up[k]), 2), "gait_changes": seq,
                      "x_at_fall": float(np.asarray(tr["qpos"])[j][min(len(t) - 1, int(up[k] / (t[1] - t[0])) - 1)][0]) if "qpos" in tr else None}))
