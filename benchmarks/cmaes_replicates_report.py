"""How often does CMA-ES on the replicate-mean cost reach the grid minimum's interval?

Reads a replicated grid (``gaitjax sweep sweeps/minitaur_refined_replicates.toml``) and one or
more optimisation files of the same space (``gaitjax optimize
sweeps/minitaur_refined_cmaes_replicates.toml`` at several replicate counts n, the same
rollouts per run), and for every symmetry and every independent run says whether the run's
best, re-evaluated on fresh rollouts, reaches the grid minimum's interval: its re-evaluated mean
is at most the upper end of the interval of the grid minimum's mean (not significantly worse
than the best cell). Also the rollouts each run used (samples x n, plus the re-evaluation and
any selection among candidates), and the same comparison by the optimiser's own cost: the
grid's best cell by mean x (1 + fraction failed), with a bootstrap interval over its replicates,
against each run's re-evaluated cost (the grid minimum above is the least mean over survivors
among the cells surviving half their rollouts, which CMA-ES does not minimise).

The grid minimum is the best of thousands of noisy cells, so its own replicates flatter it (the
winner's curse). ``--reference-spec BASE.toml -o SPEC`` writes a spec that re-evaluates each
panel's minimum cell on ``--n`` fresh rollouts (another seed); ``--reference FILE`` (that spec's
result) then also reports every run against the re-evaluated minimum's interval.

usage: python benchmarks/cmaes_replicates_report.py GRID.h5 OPT_n1.h5 [OPT_n2.h5 ...] [--json OUT]
                                                    [--reference REF.h5]
       python benchmarks/cmaes_replicates_report.py GRID.h5 --reference-spec BASE.toml -o SPEC.toml
                                                    [--n 32] [--seed 1234]
"""

from __future__ import annotations

import argparse
import json

import h5py
import numpy as np


def grid_minima(path: str) -> dict:
    """{symmetry label: (mean, lo, hi, survival, n cells, n rollouts)} of the grid's best cell
    per symmetry (cells with survival >= 0.5)."""
    from gaitjax.store.panels import panel_minima

    out = {}
    with h5py.File(path, "r") as f:
        total = int(np.prod(f["cot"].shape))
    for pm in panel_minima(path, "cot", x="ellipse.period", y="ellipse.lag"):
        sym = pm.panel.get("ellipse.symmetry", "all")
        out[sym] = dict(mean=pm.value, lo=pm.lo, hi=pm.hi, survival=pm.survival,
                        at={k: v for k, v in pm.point.items() if k != "ellipse.symmetry"},
                        grid_rollouts=total)
    return out


def grid_objective_minima(path: str, objective: str = "mean", quantile: float = 0.75,
                          penalty: float = 1.0, resamples: int = 2000, seed: int = 0) -> dict:
    """{symmetry: dict(value, lo, hi, survival, at)}: each panel's best cell by the optimiser's
    own cost (``replicate_objective`` of its 8 replicates: the mean over survivors x (1 +
    penalty x fraction failed) by default) and a bootstrap interval of that cost over the
    cell's replicates (``resamples`` resamples, ``seed``). This is the target CMA-ES is
    actually pointed at; the grid minimum of ``grid_minima`` is the least mean over the
    survivors among cells that survive half their rollouts, another statistic."""
    from gaitjax.optimize.run import replicate_objective

    with h5py.File(path, "r") as f:
        names = json.loads(f.attrs["axis_names"])
        cot = f["cot"][()]
        alive = (f["failed"][()] == 0) if "failed" in f else np.isfinite(cot)
        coords = {k: f[k][()] for k in names}
    si = names.index("ellipse.symmetry") if "ellipse.symmetry" in names else None
    rng = np.random.default_rng(seed)
    out = {}
    syms = coords[names[si]] if si is not None else [b"all"]
    for p, sym in enumerate(syms):
        sel = [slice(None)] * len(names)
        if si is not None:
            sel[si] = p
        c, a = cot[tuple(sel)], alive[tuple(sel)]
        cost = replicate_objective(c, a, objective, quantile, penalty)
        flat = int(np.argmin(cost))
        idx = np.unravel_index(flat, cost.shape)
        rc, ra = c[idx], a[idx]
        k = rng.integers(0, rc.size, (resamples, rc.size))
        bs = replicate_objective(rc[k], ra[k], objective, quantile, penalty)
        bs = bs[np.isfinite(bs)]
        lo, hi = (np.quantile(bs, [0.025, 0.975]) if bs.size else (np.inf, np.inf))
        rest = [k for i, k in enumerate(names) if i != si]
        label = sym.decode() if isinstance(sym, bytes) else str(sym)
        out[label] = dict(value=float(cost[idx]), lo=float(lo), hi=float(hi), survival=float(ra.mean()),
                          at={k: float(coords[k][i]) for k, i in zip(rest, idx)})
    return out


def reference_spec(grid: str, base: str, n: int, seed: int) -> str:
    """A spec re-evaluating the grid's panel minima: ``base`` (the grid's spec file) with its axes
    replaced by the minima's coordinates (their cross product: every panel's minimum is one of
    its cells), ``n`` replicates and seed ``seed``."""
    text = open(base).read()
    head = text[:text.index("[[axes]]")] if "[[axes]]" in text else text
    head = "\n".join(("seed = %d" % seed) if ln.startswith("seed =") else
                     ('name = "grid-minima-reevaluated"' if ln.startswith("name =") else ln)
                     for ln in head.splitlines()) + "\n"
    gm = grid_minima(grid)
    syms = list(gm)
    axes = {"ellipse.symmetry": [f'"{s}"' for s in syms]}
    for k in ("ellipse.period", "ellipse.lag"):
        axes[k] = sorted({repr(float(g["at"][k])) for g in gm.values()})
    out = head
    for k, vals in axes.items():
        out += f"\n[[axes]]\nparam = \"{k}\"\nvalues = [{', '.join(vals)}]\n"
    return out + f"\n[replicates]\nn = {n}\n"


def reference_minima(ref: str, gm: dict) -> dict:
    """{symmetry: (mean, lo, hi, survival)} of the grid minima's cells in the re-evaluation file."""
    import xarray as xr

    out = {}
    ds = xr.open_dataset(ref, engine="h5netcdf")
    for sym, g in gm.items():
        cell = ds.sel({"ellipse.symmetry": sym}).sel({k: float(v) for k, v in g["at"].items()},
                                                     method="nearest")
        out[sym] = dict(mean=float(cell["cot.mean"]), lo=float(cell["cot.mean_lo"]),
                        hi=float(cell["cot.mean_hi"]), survival=float(cell["survival"]))
    return out


def replicate_cost(mean: float, survival: float, opt: dict) -> float:
    """A re-evaluated best's value of the optimiser's cost from its mean over the survivors and
    its survival (the ``mean`` objective: mean x (1 + penalty x fraction failed))."""
    from gaitjax.optimize.run import survival_penalised

    if opt.get("objective", "mean") != "mean" or not np.isfinite(mean):
        return float("nan") if np.isfinite(mean) else float("inf")
    return survival_penalised(float(mean), float(survival), float(opt.get("survival_penalty", 1.0)))


def runs_of(path: str) -> dict:
    """Per point label: the runs' re-evaluated bests and the rollouts each used."""
    with h5py.File(path, "r") as f:
        labels = [x.decode() if isinstance(x, bytes) else str(x) for x in f["points/label"][()]]
        content = json.loads(f.attrs["spec_content"])
        n = int(content.get("replicates", {}).get("n", 1))
        opt = content.get("optimize", {})
        # the re-evaluation, and with [optimize] select = k > 1 the k candidates' selection too
        R = int(opt.get("reevaluate", 32))
        k_sel = int(opt.get("select", 1))
        R = R * (k_sel + 1) if k_sel > 1 else R
        B = f["best"]
        done = f["archive/done"][()].astype(bool)
        point, inst = f["archive/point"][()], f["archive/instance"][()]
        out = {}
        for p, lab in enumerate(labels):
            sym = lab.split("=", 1)[-1]
            runs = []
            for i in range(B["run_reeval_mean"].shape[1]):
                samples = int(np.sum(done & (point == p) & (inst == i)))
                runs.append(dict(mean=float(B["run_reeval_mean"][p, i]),
                                 lo=float(B["run_reeval_mean_lo"][p, i]),
                                 hi=float(B["run_reeval_mean_hi"][p, i]),
                                 survival=float(B["run_reeval_survival"][p, i]),
                                 x=[float(v) for v in B["run_x"][p, i]],
                                 objective=float(replicate_cost(B["run_reeval_mean"][p, i],
                                                                B["run_reeval_survival"][p, i], opt)),
                                 samples=samples, rollouts=samples * n + R))
            out[sym] = dict(n=n, runs=runs)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("grid")
    ap.add_argument("opts", nargs="*")
    ap.add_argument("--json")
    ap.add_argument("--reference", help="re-evaluation of the grid minima (--reference-spec's result)")
    ap.add_argument("--reference-spec", metavar="BASE", help="write the re-evaluation spec from BASE")
    ap.add_argument("-o", "--output")
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--seed", type=int, default=1234)
    a = ap.parse_args()
    if a.reference_spec:
        text = reference_spec(a.grid, a.reference_spec, a.n, a.seed)
        with open(a.output or "reference.toml", "w") as f:
            f.write(text)
        print(f"wrote {a.output or 'reference.toml'}")
        return
    gm = grid_minima(a.grid)
    ref = reference_minima(a.reference, gm) if a.reference else {}
    go = grid_objective_minima(a.grid)
    report = {"grid": gm, "grid_objective": go, "runs": {}}
    for sym, g in gm.items():
        print(f"grid {sym}: min mean CoT {g['mean']:.4g} [{g['lo']:.4g}, {g['hi']:.4g}], survival "
              f"{g['survival']:.0%} at {g['at']} ({g['grid_rollouts']} grid rollouts in all)")
        if sym in ref:
            r = ref[sym]
            print(f"  re-evaluated ({a.reference}): {r['mean']:.4g} [{r['lo']:.4g}, {r['hi']:.4g}], "
                  f"survival {r['survival']:.0%}")
        if sym in go:
            o = go[sym]
            print(f"  by the optimiser's cost (mean x (1 + fraction failed)): best cell {o['value']:.4g} "
                  f"[{o['lo']:.4g}, {o['hi']:.4g}], survival {o['survival']:.0%} at {o['at']}")
    report["reference"] = ref
    for path in a.opts:
        with h5py.File(path, "r") as f:
            if not int(f.attrs.get("complete", 0)):
                print(f"{path}: incomplete (stopped before its runs ended, so no run's best was "
                      "re-evaluated): resume it with the same gaitjax optimize command")
                continue
        r = runs_of(path)
        report["runs"][path] = r
        for sym, v in r.items():
            g = gm.get(sym)
            if g is None:
                continue
            # a run without a finite best (every sample failed) is not re-evaluated: it misses
            reached = [bool(np.isfinite(run["mean"]) and run["mean"] <= g["hi"]) for run in v["runs"]]
            roll = [run["rollouts"] for run in v["runs"]]
            means = np.array([run["mean"] for run in v["runs"]])
            fin = means[np.isfinite(means)]
            spread = (f"median {np.median(fin):.4g}, range {fin.min():.4g}-{fin.max():.4g}"
                      if fin.size else "none finite")
            print(f"{path}: n = {v['n']}, {sym}: {sum(reached)} of {len(reached)} runs reach the "
                  f"grid minimum's interval (re-evaluated mean <= {g['hi']:.4g}); re-evaluated "
                  f"means {spread} ({len(fin)} finite); rollouts per run {min(roll)}-{max(roll)}")
            v["reached"] = int(sum(reached))
            if sym in go:
                hi = go[sym]["hi"]
                costs = np.array([run["objective"] for run in v["runs"]])
                o_ok = [bool(np.isfinite(c) and c <= hi) for c in costs]
                fc = costs[np.isfinite(costs)]
                print(f"{path}: n = {v['n']}, {sym}: {sum(o_ok)} of {len(o_ok)} runs reach the interval "
                      f"of the grid's best cell by the optimiser's cost (<= {hi:.4g}); the runs' "
                      f"re-evaluated costs: median {np.median(fc):.4g}, range {fc.min():.4g}-{fc.max():.4g}"
                      if fc.size else f"{path}: n = {v['n']}, {sym}: no finite re-evaluated cost")
                v["reached_objective"] = int(sum(o_ok))
            if sym in ref:
                hi = ref[sym]["hi"]
                r_ok = [bool(np.isfinite(run["mean"]) and run["mean"] <= hi) for run in v["runs"]]
                print(f"{path}: n = {v['n']}, {sym}: {sum(r_ok)} of {len(r_ok)} runs reach the "
                      f"re-evaluated minimum's interval (mean <= {hi:.4g})")
                v["reached_reference"] = int(sum(r_ok))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=1, default=float)


if __name__ == "__main__":
    main()
