"""Does a model lever hold a study's findings? The speed issue's "keep what holds fidelity".

Runs one replicated sweep spec (``[replicates]`` needed) on the robot's model as shipped, once
per variant (a physics step of ``--timesteps``, or a model change of ``--variant``, the grammar
of ``benchmarks/model_variants.py``), and once more on the shipped model with another seed
(``--baseline-seed``: the noise floor of two draws of the same model), each in a fresh process
through ``gaitjax sweep``; then ``gaitjax compare`` of every run against the first (the shipped
model, the spec's seed), and a table of the comparisons with each run's wall time:

    python benchmarks/variant_fidelity.py sweeps/minitaur_replicates_cpu.toml \
        --timesteps 0.002,0.004 --out /tmp/dt --chunk 32
    python benchmarks/variant_fidelity.py sweeps/minitaur_replicates_cpu.toml --out /tmp/lev \
        --variant "ls3:opt.ls_iterations=3" --variant "notorso:drop_pairs=torso_*" --chunk 32

With ``--timesteps`` the first step is the reference (the model's own step gives the same run
as the shipped model). The control tick is the physics step, so the servo runs at that rate.

The rule (fixed before the first run, from the speed issue's fidelity target): a variant holds
fidelity when, against the reference, survival agrees (Fisher exact p >= 0.05) in at least 95 %
of the cells and the mean CoT differs significantly (permutation test, Benjamini-Hochberg
q < 0.05) in no more of the testable cells than between the two seeds of the reference, and
each panel's minimum is the same kind of gait (:func:`gaitjax.analysis.cell_gait`; for gaits it
cannot name, the table shows the minimum's place only). The table's last column applies it.

The files record the robot by name only: a variant's file says so in this script's table and in
its own name (``ls3.h5``), not in its attributes. Exit status 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import model_variants as mv  # noqa: E402


def _one(spec: str, variant: str, out: str, seed: int | None, chunk: int | None) -> int:
    """In this process: the spec's robot with the variant's model, then the sweep."""
    import tomllib

    from gaitjax.cli import main

    name = tomllib.loads(Path(spec).read_text())["robot"]
    v = mv.parse(variant)
    r = mv.install(name, v)
    m = r.mj_model
    print(f"variant_fidelity: {name}, variant {v.label}: opt.timestep {m.opt.timestep:g} s, "
          f"solver {int(m.opt.solver)} ({m.opt.iterations} / {m.opt.ls_iterations} iterations), "
          f"constraint rows {mv.constraint_rows(m)}", flush=True)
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


def _verdict(s: dict, floor: int, same_gaits: bool) -> str:
    """The rule of the module docstring, on one comparison."""
    n = int(s["cells"])
    surv_ok = s["survival_agree"] >= 0.95 * n
    cot_ok = int(s["better"]) + int(s["worse"]) <= floor
    why = [w for ok, w in ((surv_ok, "survival"), (cot_ok, "CoT"), (same_gaits, "minima's gaits")) if not ok]
    return "holds" if not why else "fails (" + ", ".join(why) + ")"


def _gait_kinds(mins: list[str]) -> list[str]:
    return [m.rsplit(", ", 1)[-1] if ", " in m else "" for m in mins]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("spec")
    ap.add_argument("--timesteps", default=None,
                    help="physics steps (s), the first the reference (for example 0.002,0.004)")
    ap.add_argument("--variant", action="append", default=[],
                    help="NAME:EDIT[;EDIT...] (benchmarks/model_variants.py); repeat for more")
    ap.add_argument("--baseline-seed", type=int, default=1, help="the reference again at this seed")
    ap.add_argument("--out", default=None, help="folder for the files (required)")
    ap.add_argument("--chunk", type=int, default=None, help="rollouts per chunk (32 on a 2-core CPU)")
    ap.add_argument("--table-only", action="store_true", help="only the table, from the files in --out")
    ap.add_argument("--one", default=None, metavar="VARIANT",
                    help="one run only, in this process: the spec on this variant into -o (what each "
                         "run of the table is; also a variant at another --seed)")
    ap.add_argument("--seed", type=int, default=None, help="with --one: the rollouts' seed")
    ap.add_argument("-o", dest="o", default=None, metavar="FILE", help="with --one: the results file")
    a = ap.parse_args(argv)
    if not Path(a.spec).is_file():
        print(f"variant_fidelity: error: no such spec file: {a.spec}", file=sys.stderr)
        return 2
    if a.one is not None:
        if not a.o:
            print("variant_fidelity: error: --one needs -o FILE", file=sys.stderr)
            return 2
        try:
            return _one(a.spec, a.one, a.o, a.seed, a.chunk)
        except mv.VariantError as e:
            print(f"variant_fidelity: error: {e}", file=sys.stderr)
            return 2
    if a.out is None:
        print("variant_fidelity: error: --out FOLDER is required", file=sys.stderr)
        return 2
    variants = []
    if a.timesteps:
        try:
            steps = [float(x) for x in a.timesteps.split(",") if x.strip()]
        except ValueError:
            print(f"variant_fidelity: error: --timesteps must be numbers, got {a.timesteps!r}", file=sys.stderr)
            return 2
        if not steps or any(not (0 < s <= 0.02) for s in steps):
            print(f"variant_fidelity: error: every timestep must lie in (0, 0.02] s, got {a.timesteps!r}",
                  file=sys.stderr)
            return 2
        variants += [f"dt{s:g}:opt.timestep={s!r}" for s in steps]
    else:
        variants.append("base")
    variants += a.variant
    try:
        parsed = [mv.parse(v) for v in variants]
    except mv.VariantError as e:
        print(f"variant_fidelity: error: {e}", file=sys.stderr)
        return 2
    names = [v.name for v in parsed]
    if len(set(names)) != len(names):
        print(f"variant_fidelity: error: variant names repeat: {', '.join(names)}", file=sys.stderr)
        return 2
    work = Path(a.out)
    work.mkdir(parents=True, exist_ok=True)
    ref = parsed[0]
    runs = [(v.name, v, None) for v in parsed] + [(f"{ref.name}_seed{a.baseline_seed}", ref, a.baseline_seed)]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    wall = {}
    import time

    for tag, v, seed in ([] if a.table_only else runs):
        out = work / f"{tag}.h5"
        text = variants[parsed.index(v)]
        cmd = [sys.executable, __file__, a.spec, "--one", text, "-o", str(out)]
        cmd += ["--seed", str(seed)] if seed is not None else []
        cmd += ["--chunk", str(a.chunk)] if a.chunk else []
        flags = mv.xla_flags(v)
        run_env = dict(env, XLA_FLAGS=" ".join([env.get("XLA_FLAGS", "")] + flags).strip()) if flags else env
        print(f"== {tag}: {' '.join(cmd[1:])}" + (f"  (XLA_FLAGS {run_env['XLA_FLAGS']})" if flags else ""),
              flush=True)
        t0 = time.time()
        rc = subprocess.run(cmd, env=run_env).returncode
        wall[tag] = time.time() - t0
        if rc != 0:
            print(f"variant_fidelity: error: the run {tag} exited with status {rc}", file=sys.stderr)
            return rc
    ref_path = str(work / f"{runs[0][0]}.h5")
    floor_tag = runs[-1][0]
    floor = _summary(ref_path, str(work / f"{floor_tag}.h5"))
    floor_n = int(floor["better"]) + int(floor["worse"])
    ref_kinds = _gait_kinds(_minima(ref_path))
    print(f"\nagainst {runs[0][0]} (the spec's seed); the noise floor ({floor_tag}): {floor_n} cells' CoT differ")
    print("| run | wall s | cells | testable | mean CoT lower / higher (q < 0.05) | survival agrees "
          "| panel minima (mean CoT over survivors) | the rule |")
    print("|---|---:|---:|---:|---|---:|---|---|")
    for tag, _, _ in runs:
        path = str(work / f"{tag}.h5")
        mins = _minima(path)
        w = f"{wall[tag]:.1f}" if tag in wall else ""
        if path == ref_path:
            print(f"| {tag} (reference) | {w} | | | | | {'; '.join(mins)} | |")
            continue
        s = _summary(ref_path, path)
        n = int(s["cells"])
        same = _gait_kinds(mins) == ref_kinds
        if tag == floor_tag:  # the rule's gait check, applied to two draws of the same model
            verdict = "(the noise floor" + ("" if same else "; its minima's gaits differ too") + ")"
        else:
            verdict = _verdict(s, floor_n, same)
        print(f"| {tag} | {w} | {n} | {int(s['testable'])} | {int(s['better'])} / {int(s['worse'])} | "
              f"{int(s['survival_agree'])} / {n} ({100 * s['survival_agree'] / n:.1f} %) | {'; '.join(mins)} "
              f"| {verdict} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
