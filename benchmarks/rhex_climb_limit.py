"""What stops RHex's hand-made climbing gait at 15-17.5 degrees (gaitjax/studies/RHEX.md).

    gaitjax sweep sweeps/rhex_climb_limit_cpu.toml -o limit.h5 --chunk 64
    python benchmarks/rhex_climb_limit.py limit.h5

reads the replicated sweep of the climbing gait over the slope, the feet's friction and the
hip servos' stiffness and prints, per angle and cell, the successes of the slope rule (I1)
(``gaitjax.studies.rhex_slopes.success``) with their Clopper-Pearson 95 % interval, the falls,
Fisher's exact p against the shipped values' cell at the same angle, and the verdict of the rule
RHEX.md fixed before the run: a property is named a limit of the climb where, changed alone, it
brings the success at 20 degrees to at least 8 of 16 with Fisher's p below 0.05 against the
shipped cell; where only both together do, the pair is named; else neither is the limit.
Exit status 2 on a missing or unsuitable file.
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

AXES = ("terrain.climb", "terrain.friction", "servo.kp")


def main(argv) -> int:
    from gaitjax.errors import UserError
    from gaitjax.stats import fisher_exact_p
    from gaitjax.store.sweep_read import read_results
    from gaitjax.studies.intervals import binomial_interval
    from gaitjax.studies.rhex_slopes import success

    if len(argv) != 1 or not os.path.isfile(argv[0]):
        print(f"rhex_climb_limit: error: no such results file: {argv[0] if argv else '(none given)'}",
              file=sys.stderr)
        return 2
    try:
        axes, data, attrs = read_results(argv[0])
    except UserError as e:
        print(f"rhex_climb_limit: error: {e}", file=sys.stderr)
        return 2
    if list(axes) != list(AXES) or not attrs.get("replicates") or not np.asarray(data["done"]).all():
        print(f"rhex_climb_limit: error: {argv[0]} is not a finished replicated sweep over {', '.join(AXES)}",
              file=sys.stderr)
        return 2
    window = float(attrs["duration"]) - float(attrs["settle"])
    ok = success("climb", data, window)  # (angle, friction, kp, replicate)
    fell = np.asarray(data["fell"]) == 1
    ang = np.degrees(np.asarray(axes["terrain.climb"], np.float64))
    fr, kp = np.asarray(axes["terrain.friction"]), np.asarray(axes["servo.kp"])
    n = ok.shape[-1]
    print(f"{argv[0]}: the climbing gait, {n} replicates a cell, success (I1) over a {window:g} s window")
    print("| angle | friction | kp | success [95 %] | fell | Fisher p against the shipped cell |")
    print("|---:|---:|---:|---|---:|---:|")
    k = ok.sum(-1)
    for a in range(len(ang)):
        for i in range(len(fr)):
            for j in range(len(kp)):
                lo, hi = binomial_interval(int(k[a, i, j]), n)
                p = fisher_exact_p(int(k[a, i, j]), n, int(k[a, 0, 0]), n)
                print(f"| {ang[a]:.1f} | {fr[i]:g} | {kp[j]:g} | {int(k[a, i, j])} [{lo:.2f}, {hi:.2f}] | "
                      f"{int(fell[a, i, j].sum())} | {'' if (i, j) == (0, 0) else f'{p:.3g}'} |")
    a20 = int(np.argmin(np.abs(ang - 20.0)))

    def named(i, j):
        return k[a20, i, j] >= n / 2 and fisher_exact_p(int(k[a20, i, j]), n, int(k[a20, 0, 0]), n) < 0.05

    alone = [name for name, (i, j) in (("the feet's friction", (1, 0)), ("the servos' stiffness", (0, 1)))
             if named(i, j)]
    if alone:
        verdict = "named a limit of the climb: " + " and ".join(alone)
    elif named(1, 1):
        verdict = "named: the feet's friction and the servos' stiffness together"
    else:
        verdict = "neither the feet's friction nor the servos' stiffness is the limit"
    print(f"rule at {ang[a20]:.1f} deg: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
