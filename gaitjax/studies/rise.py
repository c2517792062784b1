"""RiSE seed, section V: the feedforward pentapedal gait against the feedback behaviour.

Run ``gaitjax study rise -o rise.h5 --plot rise.png``. For each wall angle (75 deg,
the seed's test wall, and vertical), ``--trials`` randomised trials of each controller run as one
batched evaluation (2 x trials rollouts): trial i of the feedforward gait and trial i of the
feedback behaviour climb the same surface, with friction drawn from ``FRICTION`` and grip
strength from ``GRIP``. Grip strength is the foot's load limit (the traction at which its spines
tear out, ``rise.load_limit``); the force pulling a gripping foot onto the wall is
``GRIP_PULL`` times it (``rise.grip``).

- feedforward: the pentapod of ``offsets.rho*``, constant offsets (r = k_p = k_c = 0);
- feedback: the same leg function and starting pentapod, with the deadband force balancing of
  RiSE eq. (11) (rate ``--rate``) and the cosine gait regulation gated to flight, RiSE eq. (15)
  (gain ``--k-c``): RiSE eq. (5).

Force profiles by leg phase (Figs. 8-9) are pooled over each controller's trials from the
rollouts' on-line histograms (:mod:`gaitjax.metrics.rise`): mean, quartiles and Tukey bounds
per 0.1 of leg phase for each leg, computed over the metrics window (after ``--settle``) of
rollouts that have not fallen. The inter-quartile range is compared over the stance bins
(leg phase 0 to ``offsets.duty``, where the desired force is full).

Writes an HDF5 file (one group per wall angle and controller: the profile statistics (6, 10),
the per-trial conditions and metrics, and a summary in attributes) and a PNG like Figs. 8-9.
The file is netCDF-4 (HDF5 dimension scales, see :func:`write_h5`): each group opens with
``xr.open_dataset(path, group="wall_75deg/feedback/profile")``, dimensions ``leg``, ``phase``,
``force``, ``trial``, and the whole file with ``xr.open_datatree(path)``.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from gaitjax.store import netcdf
from gaitjax.errors import OneLineParser, UserError

#: friction and grip strength (load limit, N) ranges of the randomised trials
FRICTION = (0.8, 1.2)
GRIP = (14.0, 24.0)
#: the force pulling a gripping foot onto the wall, per newton of its load limit
GRIP_PULL = 1.0
CONTROLLERS = ("feedforward", "feedback")


def conditions(n_trials: int, seed: int) -> dict[str, np.ndarray]:
    """Randomised surfaces (n_trials,): friction and grip strength."""
    rng = np.random.default_rng(seed)
    return {"friction": rng.uniform(*FRICTION, n_trials), "grip_strength": rng.uniform(*GRIP, n_trials)}


def batch(cond, wall: float, rate: float, k_c: float, law: str = "deadband", k_p: float = 0.0
          ) -> dict[str, np.ndarray]:
    """Flat parameters (2 n,) of one batched evaluation: n feedforward then n feedback trials.
    The feedback uses the deadband law, RiSE eq. (11), at ``rate``, or the proportional law,
    RiSE eqs. (9)-(10), with gain ``k_p``."""
    from gaitjax.gaits.offsets import LAWS

    if law not in LAWS:
        raise UserError(f"--law: expected one of {', '.join(LAWS)}, got {law!r}")
    n = len(cond["friction"])
    fb = np.r_[np.zeros(n), np.ones(n)]
    s = np.tile(cond["grip_strength"], 2)
    return {
        "offsets.law": np.full(2 * n, LAWS[law]),
        "offsets.k_p": k_p * fb,
        "rise.wall": np.full(2 * n, wall),
        "rise.friction": np.tile(cond["friction"], 2),
        "rise.load_limit": s,
        "rise.grip": GRIP_PULL * s,
        "offsets.r": rate * fb,
        "offsets.k_c": k_c * fb,
    }


def stance_bins(duty: float, n_phase: int) -> np.ndarray:
    """Indices of the phase bins lying wholly in stance, [0, duty)."""
    return np.flatnonzero((np.arange(n_phase) + 1) / n_phase <= duty + 1e-9)


def run(*, trials: int = 32, duration: float = 8.0, settle: float = 2.0, seed: int = 0,
        walls_deg=(75.0, 90.0), rate: float = 0.05, k_c: float = 1.0, law: str = "deadband",
        k_p: float = 0.005, log=print):
    """Run the study; returns {wall_deg: {controller: {"metrics", "extras", "stats"}}, ...}."""
    from gaitjax.batch import BatchEvaluator
    from gaitjax.rollout import rollout_keys
    from gaitjax.registry import get_evaluator
    from gaitjax.metrics.rise import profile_stats

    if trials < 1:
        raise UserError(f"--trials must be positive, got {trials}")
    if not 0 < settle < duration:
        raise UserError(f"--settle must lie in (0, duration), got {settle} for duration {duration}")
    ev = get_evaluator("rise", "offsets", float(duration), float(settle))
    bev = BatchEvaluator(ev, extras=True)
    duty = ev.param_set["offsets.duty"].default_number
    cond = conditions(trials, seed)
    keys = rollout_keys(seed, range(2 * trials))
    results = {"conditions": cond, "walls": {}}
    for w in walls_deg:
        t0 = time.perf_counter()
        flat = batch(cond, math.radians(w), rate, k_c, law, k_p)
        done = bev.evaluate(bev.rows(flat, keys))  # one chunk, at most the platform's cap
        met, ex = done.metrics, done.extras
        log(f"wall {w:g} deg: {2 * trials} rollouts of {duration:g} s in {time.perf_counter() - t0:.1f} s")
        per = {}
        for ci, name in enumerate(CONTROLLERS):
            sel = np.arange(ci * trials, (ci + 1) * trials)
            m = {k: v[sel] for k, v in met.items()}
            e = {k: v[sel] for k, v in ex.items()}
            per[name] = {"metrics": m, "extras": e, "stats": profile_stats(e), "params": {k: v[sel] for k, v in flat.items()}}
        results["walls"][w] = per
    results["summary"] = summarize(results, duty)
    results["settings"] = dict(trials=trials, duration=duration, settle=settle, seed=seed, rate=rate, k_c=k_c,
                               law=law, k_p=k_p,
                               duty=duty, friction=FRICTION, grip=GRIP, grip_pull=GRIP_PULL)
    return results


def summarize(results, duty: float) -> dict:
    """Per wall and controller: climb progress, falls, tear-outs, stance IQR; and the IQR ratio."""
    out = {}
    for w, per in results["walls"].items():
        row = {}
        for name, r in per.items():
            m, e, st = r["metrics"], r["extras"], r["stats"]
            bins = stance_bins(duty, st["mean"].shape[1])
            iqr = (st["q3"] - st["q1"])[:, bins]
            rng_ = (st["upper"] - st["lower"])[:, bins]
            up = m["fell"] == 0
            row[name] = {
                # a fallen robot's distance is how far it slid: climb progress is over the others
                "climb_mean_m": float(np.mean(m["distance"][up])) if up.any() else float("nan"),
                "climb_median_m": float(np.median(m["distance"][up])) if up.any() else float("nan"),
                "climb_min_m": float(np.min(m["distance"][up])) if up.any() else float("nan"),
                "climb_max_m": float(np.max(m["distance"][up])) if up.any() else float("nan"),
                "time_upright_mean_s": float(np.mean(m["time_upright"])),
                "falls": int(np.sum(m["fell"])),
                "failed": int(np.sum(m["failed"])),
                "trials": int(len(m["fell"])),
                "tears_per_trial": float(np.mean(e["n_tears"])),
                "stance_iqr_mean_N": float(np.nanmean(iqr)),
                "stance_iqr_per_leg_N": [float(v) for v in np.nanmean(iqr, axis=1)],
                "stance_bounds_range_mean_N": float(np.nanmean(rng_)),
                "stance_traction_mean_N": float(np.nanmean(st["mean"][:, bins])),
            }
        ff, fb = row["feedforward"]["stance_iqr_mean_N"], row["feedback"]["stance_iqr_mean_N"]
        row["iqr_ratio_feedback_over_feedforward"] = float(fb / ff) if ff > 0 else float("nan")
        row["iqr_narrower_with_feedback"] = bool(fb < ff)
        out[w] = row
    return out


#: what each profile statistic is (all per leg and leg-phase bin, pooled over a controller's trials)
_STAT_DOC = {
    "mean": "mean traction", "std": "standard deviation of traction", "q1": "first quartile of traction",
    "median": "median traction", "q3": "third quartile of traction",
    "lower": "lower Tukey bound of traction (the least datum within 1.5 IQR of q1, to a force bin)",
    "upper": "upper Tukey bound of traction (the greatest datum within 1.5 IQR of q3, to a force bin)",
    "min": "least traction", "max": "greatest traction", "count": "control ticks in the bin",
}
_TRIAL_DOC = "randomised trial: trial i of each controller climbs the same surface (conditions/)"


def write_h5(path: str, results) -> None:
    """Write the study's results as netCDF-4-compatible HDF5.

    Every group that holds arrays carries its own dimension scales, so each opens with
    ``xr.open_dataset(path, group=NAME)``: the root (``phase_edges``),
    ``conditions`` (``trial``), and per wall and controller ``wall_<w>deg/<controller>/``
    ``profile`` (``leg`` 1-6, ``phase`` bin centres in turns, ``force`` bin centres in N for
    ``hist``), ``metrics`` and ``params`` (``trial``), ``trials`` (``trial``, ``leg``)."""
    from gaitjax.registry import REGISTRY
    from gaitjax.registry import metrics_for
    from gaitjax.metrics.rise import FORCE_BIN, FORCE_RANGE, N_PHASE, force_edges

    metric_specs = {m.name: m for m in metrics_for("rise")}
    param_set = REGISTRY.param_set("rise", "offsets")
    f_edges = force_edges()
    edges = np.linspace(0.0, 1.0, N_PHASE + 1)
    phase_attrs = dict(units="turn", long_name="leg phase psi_i = phi - rho_i, centre of a bin of "
                                              f"{1.0 / N_PHASE:g} turn (0 = start of stance)")
    leg_attrs = dict(long_name="leg number (1 to 6)")

    def trial_scale(g, n):
        return netcdf.scale(g, "trial", np.arange(n, dtype=np.int64), long_name=_TRIAL_DOC)

    with netcdf.open_file(path, "w") as f:
        f.attrs["description"] = ("RiSE feedforward pentapod vs feedback behaviour: traction force profiles by "
                                  "leg phase (Figs. 8-9), climb progress and falls, randomised trials")
        f.attrs["settings"] = json.dumps(results["settings"])
        f.attrs["summary"] = netcdf.strict_json(results["summary"])
        netcdf.describe(f, "gaitjax study rise: feedforward pentapod vs feedback behaviour on a wall",
                        history="created by gaitjax study rise")
        netcdf.scale(f, "phase_edges", edges, units="turn",
                  description="leg phase psi_i = phi - rho_i bin edges (0 = start of stance)")
        f.attrs["force_hist_range_N"] = FORCE_RANGE
        f.attrs["force_hist_bin_N"] = FORCE_BIN
        cg = f.create_group("conditions")
        cond = results["conditions"]
        tc = trial_scale(cg, len(next(iter(cond.values()))))
        cond_attrs = {"friction": dict(units="1", description="friction coefficient of the surface"),
                      "grip_strength": dict(units="N", description="load limit of a gripping foot (rise.load_limit)")}
        for k, v in cond.items():
            netcdf.variable(cg, k, v, (tc,), **cond_attrs.get(k, {}))
        for w, per in results["walls"].items():
            g = f.create_group(f"wall_{w:g}deg")
            g.attrs["wall_angle_deg"] = w
            g.attrs["summary"] = netcdf.strict_json(results["summary"][w])
            for name, r in per.items():
                h = g.create_group(name)
                n = len(next(iter(r["metrics"].values())))
                # profile statistics (leg, phase) and the pooled histogram (leg, phase, force)
                p = h.create_group("profile")
                leg = netcdf.scale(p, "leg", np.arange(1, 7, dtype=np.int64), **leg_attrs)
                ph = netcdf.scale(p, "phase", 0.5 * (edges[:-1] + edges[1:]), **phase_attrs)
                fo = netcdf.scale(p, "force", 0.5 * (f_edges[:-1] + f_edges[1:]), units="N",
                               long_name=f"traction, centre of a histogram bin of {FORCE_BIN:g} N")
                for k, v in r["stats"].items():
                    netcdf.variable(p, k, np.asarray(v, np.float64), (leg, ph), units="1" if k == "count" else "N",
                            description=_STAT_DOC.get(k, k) + " per leg and leg-phase bin over the metrics "
                            "window, pooled over the trials")
                netcdf.variable(p, "hist", r["extras"]["hist"].sum(axis=0), (leg, ph, fo), compression="gzip",
                        units="1", description="histogram of traction per leg and leg-phase bin, "
                        "pooled over the trials (force_hist_range_N, force_hist_bin_N): a number of control ticks")
                # per-trial metrics, final state and parameters
                m = h.create_group("metrics")
                tm = trial_scale(m, n)
                for k, v in r["metrics"].items():
                    spec = metric_specs.get(k)
                    netcdf.variable(m, k, v, (tm,), units=spec.unit if spec else None,
                            description=spec.doc if spec else None)
                t = h.create_group("trials")
                tt = trial_scale(t, n)
                tl = netcdf.scale(t, "leg", np.arange(1, 7, dtype=np.int64), **leg_attrs)
                trial_attrs = {
                    "n_tears": ((tt,), dict(units="1", description="feet torn out over the trial")),
                    "grip_time": ((tt, tl), dict(units="s", description="time each foot gripped in the window")),
                    "rho": ((tt, tl), dict(units="turn", description="stance phase offsets rho_i at the end")),
                }
                for k in ("n_tears", "grip_time", "rho"):
                    dims, attrs = trial_attrs[k]
                    netcdf.variable(t, k, r["extras"][k], dims, **attrs)
                q = h.create_group("params")
                tq = trial_scale(q, n)
                for k, v in r["params"].items():
                    spec = param_set[k] if k in param_set else None
                    netcdf.variable(q, k, v, (tq,), units=spec.unit if spec else None,
                            description=spec.doc if spec else None)


def plot(path: str, results) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    walls = list(results["walls"])
    rows = [(w, c) for w in walls for c in CONTROLLERS]
    fig, axes = plt.subplots(len(rows), 6, figsize=(16, 2.6 * len(rows)), sharex=True, sharey=True,
                             squeeze=False)
    for ri, (w, c) in enumerate(rows):
        st = results["walls"][w][c]["stats"]
        s = results["summary"][w][c]
        nb = st["mean"].shape[1]
        x = (np.arange(nb) + 0.5) / nb
        for leg in range(6):
            ax = axes[ri, leg]
            ax.fill_between(x, st["q1"][leg], st["q3"][leg], color="C0", alpha=0.25, lw=0)
            ax.plot(x, st["mean"][leg], color="C0", lw=2)
            ax.plot(x, st["q1"][leg], color="C0", lw=0.8)
            ax.plot(x, st["q3"][leg], color="C0", lw=0.8)
            ax.errorbar(x, st["median"][leg], yerr=[st["median"][leg] - st["lower"][leg],
                                                    st["upper"][leg] - st["median"][leg]],
                        fmt="none", ecolor="k", elinewidth=0.8, capsize=2)
            ax.axhline(0.0, color="0.6", lw=0.5)
            if ri == 0:
                ax.set_title(f"leg {leg + 1}")
            if leg == 0:
                ax.set_ylabel(f"{c}\n{w:g} deg wall\ntraction (N)")
            if ri == len(rows) - 1:
                ax.set_xlabel("leg phase")
        axes[ri, 5].text(0.98, 0.95, f"stance IQR {s['stance_iqr_mean_N']:.2f} N\nfalls {s['falls']}/{s['trials']}",
                         transform=axes[ri, 5].transAxes, ha="right", va="top", fontsize=8)
    fig.suptitle("Traction force profiles by leg phase: mean (thick), quartiles (band), Tukey bounds (bars), "
                 "pooled over randomised trials")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(results) -> str:
    from gaitjax.tables import table

    lines = []
    s = results["settings"]
    law = s.get("law", "deadband")
    gain = (f"deadband law, r = {s['rate']:g} turn/s" if law == "deadband"
            else f"proportional law, k_p = {s.get('k_p', 0):g} turn/(N s)")
    lines.append(f"{s['trials']} trials per controller, {s['duration']:g} s each (window from {s['settle']:g} s), "
                 f"feedback: {gain}, k_c = {s['k_c']:g} turn/s")
    for w, row in results["summary"].items():
        lines.append(f"wall {w:g} deg:")
        lines.append(table([[c, f"{r['falls']}/{r['trials']}", f"{r['time_upright_mean_s']:.2f}",
                             f"{r['climb_mean_m']:+.3f}", f"{r['climb_median_m']:+.3f}",
                             f"{r['tears_per_trial']:.1f}", f"{r['stance_iqr_mean_N']:.2f}",
                             f"{r['stance_bounds_range_mean_N']:.2f}"]
                            for c, r in ((c, row[c]) for c in CONTROLLERS)],
                           headers=["controller", "falls", "upright mean (s)", "climb mean (m)",
                                    "climb median (m)", "tear-outs/trial", "stance IQR (N)",
                                    "bounds range (N)"]))
        lines.append("  (climb: over the trials that did not fall)")
        lines.append(f"  IQR feedback / feedforward = {row['iqr_ratio_feedback_over_feedforward']:.3f} "
                     f"({'narrower' if row['iqr_narrower_with_feedback'] else 'not narrower'} with feedback)")
    return "\n".join(lines)


def main(argv=None, prog: str = "gaitjax study rise") -> int:
    ap = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="rise.h5", help="HDF5 results file")
    ap.add_argument("--plot", default=None, help="PNG of the force profiles (Figs. 8-9)")
    ap.add_argument("--trials", type=int, default=32, help="randomised trials per controller")
    ap.add_argument("--duration", type=float, default=8.0, help="simulated seconds per trial")
    ap.add_argument("--settle", type=float, default=2.0, help="start of the metrics window (s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--walls", default="75,90", help="wall angles in degrees, comma separated")
    ap.add_argument("--rate", type=float, default=0.05, help="deadband rate r of RiSE eq. (11), turn/s")
    ap.add_argument("--law", default="deadband", help="force-balancing law: deadband (RiSE eq. (11)) or proportional (RiSE eqs. (9)-(10))")
    ap.add_argument("--k-p", type=float, default=0.005, help="gain of the proportional law, RiSE eq. (10), turn/(N s)")
    ap.add_argument("--k-c", type=float, default=1.0, help="gain of the cosine network, RiSE eq. (15), turn/s")
    a = ap.parse_args(argv)
    try:
        walls = tuple(float(x) for x in a.walls.split(",") if x.strip())
        if not walls or any(not 0.0 <= x <= 100.0 for x in walls):
            raise UserError(f"--walls: angles must lie in [0, 100] degrees, got {a.walls!r}")
    except ValueError:
        print(f"gaitjax: error: --walls: expected numbers like 75,90, got {a.walls!r}", file=sys.stderr)
        return 2
    if a.trials < 1 or not 0 < a.settle < a.duration:
        print(f"gaitjax: error: need --trials >= 1 and 0 < --settle < --duration, got {a.trials}, {a.settle:g}, "
              f"{a.duration:g}", file=sys.stderr)
        return 2
    from gaitjax.runtime import setup

    setup()  # as the gaitjax command does: quiet logs, GAITJAX_CACHE (default ~/.cache/gaitjax)
    try:
        res = run(trials=a.trials, duration=a.duration, settle=a.settle, seed=a.seed, walls_deg=walls,
                  rate=a.rate, k_c=a.k_c, law=a.law, k_p=a.k_p, log=lambda s: print(s, file=sys.stderr, flush=True))
        write_h5(a.output, res)
        if a.plot:
            plot(a.plot, res)
    except UserError as e:
        print(f"gaitjax: error: {e}", file=sys.stderr)
        return 2
    print(report(res))
    print(f"wrote {a.output}" + (f" and {a.plot}" if a.plot else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
