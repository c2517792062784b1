"""Does a longer physics step hold a study's findings? The speed issue's "a 4 ms step where the
gait metrics do not move (checked against 2 ms over replicates)".

Runs one replicated sweep spec (``[replicates]`` needed) once per physics step of
``--timesteps`` (the robot's model with ``opt.timestep`` set; its control tick is the physics
step, so the servo runs at that rate too) and once more at the model's own step with another
seed (``--baseline-seed``: the noise floor of two draws of the same model), each in a fresh
process through ``gaitjax sweep``; then ``gaitjax compare`` of every run against the first
(the model's own step, the spec's seed), and a table of the comparisons:

    python benchmarks/timestep_fidelity.py sweeps/minitaur_replicates_cpu.toml \
        --timesteps 0.002,0.004 --out /tmp/dt --chunk 64

The rule (fixed before the first run, from the speed issue's fidelity target): a step holds
fidelity when, against the model's own step, survival agrees (Fisher exact p >= 0.05) in at
least 95 % of the cells and the mean CoT differs significantly (permutation test,
Benjamini-Hochberg q < 0.05) in no more of the testable cells than between the two seeds of the
model's own step, and each panel's minimum is the same kind of gait
(:func:`gaitjax.gaits.ellipse.gait_name` for the ellipse gait; for other gaits the table shows the
minimum's place only).

The files record the robot by name only: a file of another step says so in this script's table
and in its own name (``dt0.004.h5``), not in its attributes. Exit status 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

def _one(spec: str, timestep: float, out: str, seed: int | None, chunk: int | None) -> int:
    """In this process: the spec's robot with ``opt.timestep = timestep``, then the sweep."""
    import copy
    import dataclasses
    import tomllib

    from gaitjax import robots
    from gaitjax.cli import main

    name = tomllib.loads(Path(spec).read_text())["robot"]
    r = robots.get_robot(name)
    model = copy.deepcopy(r.mj_model)
    model.opt.timestep = timestep
    clone = dataclasses.replace(r)
    clone.__dict__["mj_model"] = model  # the cached property, filled before anything reads it
    robots.ROBOTS[name] = clone
    print(f"timestep_fidelity: {name} at opt.timestep = {timestep:g} s ({round(1.0 / timestep)} steps "
          "a simulated second, the control tick the same)", flush=True)
    args = ["sweep", spec, "-o", out, "-q"]
    if seed is not None:
        args += ["--seed", str(seed)]
    if chunk:
        args += ["--chunk", str(chunk)]
    return main(args)


def _summary(a: str, b: str) -> dict:
    """The cell-by-cell comparison of CoT (``gaitjax compare``'s, :func:`gaitjax.compare.compare_files`)."""
    from gaitjax.compare import compare_files

    return compare_files(a, b, "cot").summary


def _minima(path: str) -> list[str]:
    """Each panel's minimum of the mean CoT over survivors (cells surviving >= 50 %), named."""
    from gaitjax.analysis import cell_gait
    from gaitjax.store.panels import load_results, panel_minima

    attrs = load_results(path, "cot", "mean").attrs
    out = []
    for pm in panel_minima(path, "cot", stat="mean", min_survival=0.5):
        label = ", ".join(f"{v}" for v in pm.panel.values()) or "all"
        if pm.value is None:
            out.append(f"{label}: no cell surviving >= 50 %")
            continue
        where = ", ".join(f"{k.split('.')[-1]} {v:.3g}" for k, v in pm.point.items()
                          if k not in pm.panel and not isinstance(v, str))
        kind = cell_gait(pm.point, attrs)
        out.append(f"{label}: {pm.value:.4g} at {where}{', ' + kind if kind else ''}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("spec")
    ap.add_argument("--timesteps", default="0.002,0.004", help="physics steps (s), the first the reference")
    ap.add_argument("--baseline-seed", type=int, default=1, help="the reference step again at this seed")
    ap.add_argument("--out", default=None, help="folder for the files (required)")
    ap.add_argument("--chunk", type=int, default=None, help="rollouts per chunk (64 on a 2-core CPU)")
    ap.add_argument("--one", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("-o", dest="o", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one is not None:
        return _one(a.spec, a.one, a.o, a.seed, a.chunk)
    if a.out is None:
        print("timestep_fidelity: error: --out FOLDER is required", file=sys.stderr)
        return 2
    if not Path(a.spec).is_file():
        print(f"timestep_fidelity: error: no such spec file: {a.spec}", file=sys.stderr)
        return 2
    try:
        steps = [float(x) for x in a.timesteps.split(",") if x.strip()]
    except ValueError:
        print(f"timestep_fidelity: error: --timesteps must be numbers, got {a.timesteps!r}", file=sys.stderr)
        return 2
    if not steps or any(not (0 < s <= 0.02) for s in steps):
        print(f"timestep_fidelity: error: every timestep must lie in (0, 0.02] s, got {a.timesteps!r}",
              file=sys.stderr)
        return 2
    work = Path(a.out)
    work.mkdir(parents=True, exist_ok=True)
    runs = [(f"dt{s:g}", s, None) for s in steps] + [(f"dt{steps[0]:g}_seed{a.baseline_seed}", steps[0],
                                                      a.baseline_seed)]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    for tag, s, seed in runs:
        out = work / f"{tag}.h5"
        cmd = [sys.executable, __file__, a.spec, "--one", str(s), "-o", str(out)]
        cmd += ["--seed", str(seed)] if seed is not None else []
        cmd += ["--chunk", str(a.chunk)] if a.chunk else []
        print(f"== {tag}: {' '.join(cmd[1:])}", flush=True)
        rc = subprocess.run(cmd, env=env).returncode
        if rc != 0:
            print(f"timestep_fidelity: error: the run {tag} exited with status {rc}", file=sys.stderr)
            return rc
    ref = str(work / f"{runs[0][0]}.h5")
    print(f"\nagainst {runs[0][0]} (the spec's seed):")
    print("| run | cells | testable | mean CoT lower / higher (q < 0.05) | survival agrees | panel minima (mean CoT over survivors) |")
    print("|---|---:|---:|---|---:|---|")
    for tag, _, _ in runs:
        path = str(work / f"{tag}.h5")
        mins = "; ".join(_minima(path))
        if path == ref:
            print(f"| {tag} (reference) | | | | | {mins} |")
            continue
        s = _summary(ref, path)
        n = int(s["cells"])
        print(f"| {tag} | {n} | {int(s['testable'])} | {int(s['better'])} / {int(s['worse'])} | "
              f"{int(s['survival_agree'])} / {n} ({100 * s['survival_agree'] / n:.1f} %) | {mins} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
