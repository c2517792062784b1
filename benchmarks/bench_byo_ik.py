"""What the generic leg IK costs a rollout: quad3's ellipse trot with the damped least-squares
IK (gaitjax.robots.ik) against the same rollout with the IK replaced by constant standing
targets (no IK at all), same batch, same horizon.

    python benchmarks/bench_byo_ik.py [--batch 16] [--duration 2.0] [--repeats 3]

Prints compile and run seconds of each; the run is the best of ``--repeats`` evaluations.
"""

import argparse
import dataclasses
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from gaitjax.gaits import get_gait
from gaitjax.robots import get_robot
from gaitjax.rollout import Evaluator, rollout_keys

QUAD3 = Path(__file__).resolve().parents[1] / "models" / "examples" / "quad3.toml"


def timed(ev, flat, keys, repeats):
    t0 = time.perf_counter()
    ev.evaluate(flat, keys)
    first = time.perf_counter() - t0
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = ev.evaluate(flat, keys)
        runs.append(time.perf_counter() - t0)
    return first - min(runs), min(runs), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    r = get_robot(str(QUAD3))
    stand = jnp.asarray(r.stand_qpos()[r.act_qpos], jnp.float32)
    fixed = dataclasses.replace(r, leg_ik=lambda feet: stand + 0.0 * jnp.sum(feet))
    n = a.batch
    flat = {"ellipse.period": np.full(n, 0.35), "ellipse.lag": np.full(n, np.pi),
            "ellipse.symmetry": np.ones(n), "ellipse.a": np.full(n, 0.3), "ellipse.b": np.full(n, 0.15)}
    keys = rollout_keys(0, range(n))
    steps = n * int(round(a.duration / r.mj_model.opt.timestep))
    for label, robot in (("generic IK", r), ("no IK (standing targets)", fixed)):
        ev = Evaluator(robot, get_gait("ellipse", robot), a.duration, 0.5)
        comp, run, out = timed(ev, flat, keys, a.repeats)
        print(f"{label:<26} compile {comp:6.1f} s, run {run:6.2f} s ({steps / run:8.0f} steps/s),"
              f" distance {float(np.mean(out['distance'])):.3f} m")


if __name__ == "__main__":
    main()
