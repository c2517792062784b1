"""The ``gaitjax`` command.

    gaitjax [--debug] COMMAND ...
    gaitjax sweep SPEC.toml [-o OUT.h5] [--chunk N] [--rechunk] [--overwrite] [--yes] [--plot PNG] [-v]
                  [--distributed [--coordinator HOST:PORT --num-processes N --process-id I]]
    gaitjax optimize SPEC.toml [-o OUT.h5] [--method cmaes|nelder-mead] [--max-evals N]
                  [--overwrite] [--yes] [--stop-after SECONDS] [-v]
    gaitjax refine SPEC.toml [--from OPT.h5] [-o OUT.h5] [--steps 20] [--lr 0.02] [--seeds 8]
    gaitjax diagram SPEC.toml --at period=0.33,lag=0.9pi [-o PNG] [--cycles 2] [--torus]
    gaitjax render SPEC.toml --at period=0.33,lag=0.9pi [-o gait.mp4|gait.gif] [--fps 30]
    gaitjax plot OUT.h5 [-o PNG] [--metric cot] [--x NAME] [--y NAME] [--heatmap GRID.h5]
    gaitjax info OUT.h5
    gaitjax regions OUT.h5 [--factor 2]
    gaitjax study rise|biped [OPTIONS]       (gaitjax study NAME --help)
    gaitjax check SPEC.toml
    gaitjax params [ROBOT [GAIT]]
    gaitjax examples [NAME|all|notebooks] [--copy] [-o DIR]
    gaitjax --version

SPEC is a spec file's path or the name of a shipped example (``gaitjax examples`` lists them;
``gaitjax sweep minitaur_cpu``): a file of that name in the working directory wins.

Every option, output path and input file is checked before anything is compiled
(:mod:`gaitjax.preflight`). A user mistake (unknown parameter, bad range, missing file, an
output that is a spec, a wrong format, a sweep above the size limit without --yes, ...) prints
one line ``gaitjax: error: ...`` on stderr and exits with status 2, without a traceback. An
unexpected error (a bug) prints one line ``gaitjax: internal error ...`` naming where it
happened and the file the full traceback was written to, and exits with status 1;
``gaitjax --debug ...`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
from pathlib import Path

from gaitjax.errors import (EXIT_INTERNAL_ERROR, EXIT_USER_ERROR, OneLineParser, UserError,
                            fraction, nonnegative_float, nonnegative_int, one_line, open_fraction,
                            positive_float, positive_int)
from gaitjax.preflight import MAX_FILE_BYTES, MAX_ROLLOUTS
from gaitjax.runtime import (deterministic_requested, enable_compile_cache, enable_deterministic,
                             quiet_jax_logs)

EXIT_INTERRUPTED = 130
#: an optimisation paused by --stop-after (sysexits' EX_TEMPFAIL: the same command goes on)
EXIT_PAUSED = 75
MAX_ROLLOUTS_TEXT = f"10^{round(math.log10(MAX_ROLLOUTS))}"
MAX_FILE_TEXT = f"{MAX_FILE_BYTES / 1024 ** 3:g} GiB"
#: where diagram and render --help say why their numbers may differ from the sweep's
_RECORD_DOC = ("Records one rollout of the gait at --at. A point of the spec's grid is recorded "
               "with that sweep cell's rollout key (same initial velocity and noise), yet its "
               "numbers (CoT, speed) may differ from the sweep's in the last digits, more where "
               "the gait is near a slip or fall: the recording is one rollout compiled alone, "
               "while the sweep evaluated the cell inside a batched chunk of another shape, and "
               "XLA rounds differently compiled programs differently (float32), which the "
               "contact dynamics amplify. Only a sweep's own chunks reproduce its numbers to the "
               "bit.")


def _pixels(text: str) -> int:
    """An ``argparse`` type: an image size in pixels, at least 16."""
    import argparse

    v = positive_int(text)
    if v < 16:
        raise argparse.ArgumentTypeError(f"must be at least 16 pixels, got {text!r}")
    return v
#: the status of a command whose output pipe was closed early (``gaitjax params | head -1``),
#: as a process killed by SIGPIPE has in a shell
EXIT_BROKEN_PIPE = 141


class _LazyRegistry:
    """The registry, imported (with JAX and MuJoCo, a second or two) only when a spec gets as
    far as naming its robot: a missing, unreadable or malformed spec file is refused at once."""

    def __getattr__(self, name):
        from gaitjax.registry import REGISTRY

        return getattr(REGISTRY, name)


def _spec_path(spec_arg: str) -> str:
    """The spec file a SPEC argument names (a path, or a shipped example's name)."""
    from gaitjax.shipped import resolve_spec

    return resolve_spec(spec_arg)


def _load(spec_path: str):
    from gaitjax.sweep.spec import load_spec

    return load_spec(_spec_path(spec_path), _LazyRegistry())


@contextlib.contextmanager
def _stage(desc: str, show: bool):
    """A progress line for a step that reports no progress of its own (compiling and running
    one rollout): its elapsed time ticks on stderr until the step is done."""
    if not show:
        yield
        return
    import threading

    from tqdm import tqdm

    bar = tqdm(total=1, desc=desc, file=sys.stderr, bar_format="{desc}: {elapsed}", leave=False)
    stop = threading.Event()

    def tick():
        while not stop.wait(0.5):
            bar.refresh()

    ticker = threading.Thread(target=tick, daemon=True)
    ticker.start()
    try:
        yield
    finally:
        stop.set()
        ticker.join()
        bar.close()


def _lead_process() -> bool:
    """Whether this is process 0 (the one that writes files) of a multi-process run."""
    import jax

    return jax.process_index() == 0


def cmd_sweep(a) -> int:
    from gaitjax import preflight

    distributed = (a.distributed or a.coordinator or a.num_processes is not None
                   or a.process_id is not None)
    if distributed:
        # before anything touches a JAX backend
        from gaitjax.sweep.shard import init_distributed

        init_distributed(a.coordinator, a.num_processes, a.process_id)
    lead = _lead_process() if distributed else True
    if lead and (a.output or a.plot):  # the outputs named: checked before the spec is parsed
        path = _spec_path(a.spec)
        if a.output:
            preflight.results_output(a.output, spec=path)
        if a.plot:
            preflight.plot_file(a.plot, "heat map", spec=path, option="--plot",
                                others=[("-o", a.output)] if a.output else ())
    spec = _load(a.spec)
    if spec.is_optimization:
        raise UserError(f"{a.spec}: has [[free]] parameters: run it with 'gaitjax optimize'")
    if a.seed is not None:
        spec = spec.with_seed(a.seed)
    out = a.output or f"{spec.name}.h5"
    # every check before the first compile (and before anything is created)
    preflight.metric_name(a.metric, spec.robot)
    if lead:  # process 0 writes the files: their paths need only make sense there
        from gaitjax.registry import metrics_for
        from gaitjax.store.sweep import check_existing, check_space

        preflight.results_output(out, spec=spec)
        if a.plot:
            preflight.plot_file(a.plot, "heat map", spec=spec, option="--plot",
                                others=[("-o", out)])
        metrics = metrics_for(spec.robot)
        resumed = check_existing(out, spec, [m.name for m in metrics], a.overwrite)
        size = preflight.sweep_size(spec, out, overwrite=a.overwrite)
        size.require_yes(a.spec, a.yes)
        if resumed is None:
            check_space(out, spec, metrics)
    quiet_jax_logs()
    enable_compile_cache()
    from gaitjax.runner import check_resume, run_sweep
    from gaitjax.sweep.memory import fmt_bytes
    from gaitjax.sweep.shard import placement

    place = placement()
    if not place.multi_process:
        check_resume(spec, out, chunk=a.chunk, n_devices=place.n, rechunk=a.rechunk,
                     overwrite=a.overwrite)
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if lead else (lambda msg: None)
    say(f"gaitjax: {spec.name}: {spec.robot} / {spec.gait}, {spec.describe_size()} of "
        f"{spec.duration:g} s -> {out}")
    if lead:
        size = preflight.sweep_size(spec, out, devices=place.describe(), overwrite=a.overwrite)
        if size.left:
            for line in size.lines()[1:]:
                say(f"gaitjax: {line}")
    rep = run_sweep(spec, out, chunk=a.chunk, overwrite=a.overwrite,
                    progress=not (a.quiet or a.verbose), verbose=a.verbose, rechunk=a.rechunk)
    if rep.computed == 0 and rep.done_before == rep.total:
        say(f"gaitjax: {out} is already complete ({rep.total} rollouts); nothing to do")
    else:
        rate = rep.computed / rep.compile_and_run_s if rep.compile_and_run_s > 0 else float("nan")
        mem = f", {fmt_bytes(rep.bytes_per_rollout)}/rollout" if rep.bytes_per_rollout >= 0 else ""
        extra = "".join([
            f", {rep.nan} NaN flagged as diverged" if rep.nan else "",
            f", {rep.splits} out-of-memory split(s)" if rep.splits else ""])
        say(f"gaitjax: computed {rep.computed} rollouts in {rep.n_chunks} chunk(s) of {rep.chunk}"
            f" ({rep.chunk_per_device}/device x {rep.n_devices} {rep.device}, {rep.chunk_limit}{mem};"
            f" {rep.evaluated} evaluated with padding) in {rep.compile_and_run_s:.1f} s (compile"
            f" {rep.compile_s:.1f} s, {rate:.1f} rollouts/s); {rep.done}/{rep.total} done,"
            f" {rep.failed} failed{extra}")
    if rep.interrupted:
        say(f"gaitjax: interrupted after {rep.done}/{rep.total} rollouts"
            f" ({100 * rep.done / rep.total:.0f} %); run the same command again to compute the"
            f" remaining {rep.total - rep.done}")
        return EXIT_INTERRUPTED
    if a.plot and lead:
        from gaitjax.plot import plot_heatmaps

        png = plot_heatmaps(out, a.plot, metric=a.metric)
        say(f"gaitjax: wrote {png}")
    return 0


def cmd_optimize(a) -> int:
    from gaitjax import preflight

    path = _spec_path(a.spec)  # the files named: checked before the spec is parsed
    if a.output:
        preflight.results_output(a.output, spec=path, inputs=[a.heatmap] if a.heatmap else [])
    if a.plot:
        preflight.plot_file(a.plot, "samples plot", spec=path, option="--plot",
                            others=[("-o", a.output)] if a.output else ())
    if a.heatmap:
        preflight.input_file(a.heatmap, "results file")
    spec = _load(a.spec)
    if not spec.is_optimization:
        raise UserError(f"{a.spec}: has no [[free]] parameters to optimise (see 'gaitjax params "
                        f"{spec.robot} {spec.gait}' for names, or run it with 'gaitjax sweep')")
    if a.seed is not None:
        spec = spec.with_seed(a.seed)
    changes = {}
    if a.method:
        changes["method"] = a.method
    if a.max_evals is not None:
        changes["max_evals"] = a.max_evals
    if changes:
        spec = spec.with_optimize(**changes)
    out = a.output or f"{spec.name}.h5"
    # every check before the first compile (and before anything is created)
    preflight.metric_name(spec.optimize.metric, spec.robot, option="[optimize] metric")
    preflight.results_output(out, spec=spec, inputs=[a.heatmap] if a.heatmap else [])
    if a.heatmap and not a.plot:
        raise UserError("--heatmap draws a sweep under the samples of --plot PNG: give --plot too")
    if a.plot:
        preflight.plot_file(a.plot, "samples plot", spec=spec, option="--plot",
                            others=[("-o", out)], inputs=[a.heatmap] if a.heatmap else [])
    if a.heatmap:
        preflight.heatmap_file(a.heatmap, metric=spec.optimize.metric, free=spec.free_names)
    from gaitjax.optimize import outer_points, run_optimize
    from gaitjax.optimize.run import _capacity
    from gaitjax.store.optimization import check_existing

    o = spec.optimize
    npts = len(outer_points(spec))
    cap = _capacity(spec, len(spec.free))[0]
    resumed = check_existing(out, spec, cap, a.overwrite)
    size = preflight.optimize_size(spec, npts, cap, new_file=not resumed)
    size.require_yes(a.spec, a.yes)
    quiet_jax_logs()
    enable_compile_cache()
    print(f"gaitjax: {spec.name}: {spec.robot} / {spec.gait}, {o.method} over "
          f"{', '.join(spec.free_names)} minimising {o.metric}, {npts} optimisation(s) of at most "
          + (f"{o.max_evals} samples x {spec.n_replicates} replicates of {spec.duration:g} s"
             if spec.replicated else f"{o.max_evals} rollouts of {spec.duration:g} s")
          + f" -> {out}", file=sys.stderr, flush=True)
    if not resumed:
        print(f"gaitjax: {size.lines()[1]}", file=sys.stderr, flush=True)
    rep = run_optimize(spec, out, overwrite=a.overwrite, progress=not (a.quiet or a.verbose),
                       verbose=a.verbose, stop_after=a.stop_after)
    if rep.already_complete:
        print(f"gaitjax: {out} is already complete; nothing to do", file=sys.stderr)
        for pr in rep.points:
            print(f"gaitjax: {pr.label}: best {rep.metric} {pr.cost:.4g} after {pr.evals} rollouts",
                  file=sys.stderr)
        return 0
    print(f"gaitjax: {rep.computed} rollouts simulated"
          + (f", {rep.replayed} replayed from the file" if rep.replayed else "")
          + (f", {rep.reevaluated} re-evaluating the best" if rep.reevaluated else "")
          + f" (batches of {rep.batch}, {rep.evaluated} with padding) in {rep.wall_s:.1f} s",
          file=sys.stderr)
    if rep.paused:
        print(f"gaitjax: paused after {a.stop_after:g} s (--stop-after); run the same command "
              "again to go on", file=sys.stderr)
        return EXIT_PAUSED
    if rep.interrupted:
        print("gaitjax: interrupted; run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    if a.plot:
        from gaitjax.plot import plot_samples

        print(f"gaitjax: wrote {plot_samples(out, a.plot, heatmap=a.heatmap)}", file=sys.stderr)
    return 0


def cmd_refine(a) -> int:
    from gaitjax import preflight

    path = _spec_path(a.spec)  # the files named: checked before the spec is parsed
    if a.start:
        preflight.optimization_file(a.start, "optimisation file (--from)")
    if a.output:
        preflight.results_output(a.output, spec=path, inputs=[a.start] if a.start else [])
    spec = _load(a.spec)
    if not spec.is_optimization:
        raise UserError(f"{a.spec}: has no [[free]] parameters to refine")
    if a.start:
        preflight.optimization_file(a.start, "optimisation file (--from)")
    out = a.output or f"{spec.name}_refined.h5"
    preflight.results_output(out, spec=spec, inputs=[a.start] if a.start else [])
    if os.path.exists(out) and preflight.results_kind(out) != "refine":
        raise UserError(f"{out}: exists and is not a refinement file (gaitjax refine replaces only "
                        "its own files); choose another -o")
    from gaitjax.refine import run_refine, start_points, summary_lines

    start_points(spec, a.start)  # the --from file fits the spec: checked before the compile
    quiet_jax_logs()
    enable_compile_cache()
    print(f"gaitjax: refining {', '.join(spec.free_names)} of {spec.name} by {a.optimizer} on the mean "
          f"{spec.optimize.metric} of {a.seeds} seeds, {a.steps} steps from "
          f"{a.start or 'the spec init'} -> {out}", file=sys.stderr, flush=True)
    res = run_refine(spec, out, start=a.start, steps=a.steps, lr=a.lr, seeds=a.seeds,
                     optimizer=a.optimizer, verbose=a.verbose)
    for r in res:
        for line in summary_lines(r, spec.free_names, spec.optimize.metric):
            print(line)
    return 0


def _point(a, spec):
    """The --at point's parameters (checked before any compile), and a note on where it lies."""
    from gaitjax.viz import grid_cell, parse_at, point_params

    at = parse_at(a.at)
    vals = point_params(spec, at)
    cell = grid_cell(spec, vals)
    where = (f"the rollout key of the sweep's cell {cell}" if cell is not None
             else "off the spec's grid: the rollout key of cell 0")
    return at, vals, where


def _gait_note(rec, where: str) -> str:
    from gaitjax.viz import SAME_GAIT_NOTE

    m = rec.metrics
    return (f"gaitjax: CoT {float(m['cot']):.4g}, speed {float(m['speed']):.3g} m/s"
            f"{', fell' if int(m['fell']) else ''} ({where}); note: {SAME_GAIT_NOTE}")


def cmd_diagram(a) -> int:
    from gaitjax import preflight
    from gaitjax.viz import diagram_figure, record, require_clock_gait, torus_figure

    if a.output:  # checked before the spec is parsed
        preflight.plot_file(a.output, "diagram", spec=_spec_path(a.spec))
    spec = _load(a.spec)
    if a.torus:
        require_clock_gait(spec.gait)  # before any compile
    out = a.output or f"{spec.name}_{'torus' if a.torus else 'footfalls'}.png"
    preflight.plot_file(out, "diagram", spec=spec)
    at, vals, where = _point(a, spec)
    quiet_jax_logs()
    with _stage(f"gaitjax: recording {spec.duration:g} s of {spec.name} (compile and run)",
                not a.quiet):
        rec = record(spec, at, values=vals)
    from gaitjax.plot import save_png

    fig = torus_figure(rec, cycles=a.cycles) if a.torus else diagram_figure(rec, cycles=a.cycles)
    print(save_png(fig, out))
    if not a.quiet:
        print(_gait_note(rec, where), file=sys.stderr)
    return 0


def _default_video(name: str) -> str:
    """``NAME.mp4`` where the video extra is installed, else ``NAME.gif``."""
    import importlib.util

    have = all(importlib.util.find_spec(m) is not None for m in ("imageio", "imageio_ffmpeg"))
    return f"{name}.mp4" if have else f"{name}.gif"


def cmd_render(a) -> int:
    from gaitjax import preflight
    from gaitjax.viz import record, render_frames, write_video

    if a.output:  # checked before the spec is parsed
        preflight.video_file(a.output, spec=_spec_path(a.spec))
    spec = _load(a.spec)
    out = a.output or _default_video(spec.name)
    preflight.video_file(out, spec=spec)
    preflight.offscreen_gl()  # no OpenGL context: said now, not after the rollout
    at, vals, where = _point(a, spec)
    quiet_jax_logs()
    with _stage(f"gaitjax: recording {spec.duration:g} s of {spec.name} (compile and run)",
                not a.quiet):
        rec = record(spec, at, values=vals)
    frames, fps = render_frames(rec, fps=a.fps, width=a.width, height=a.height,
                                distance=a.distance, progress=not a.quiet)
    print(write_video(frames, fps, out))
    m = rec.metrics
    print(f"gaitjax: {len(frames)} frames at {fps:.3g} fps; speed {float(m['speed']):.3g} m/s, "
          f"CoT {float(m['cot']):.4g}{', fell' if int(m['fell']) else ''}", file=sys.stderr)
    if not a.quiet:
        print(_gait_note(rec, where), file=sys.stderr)
    return 0


def cmd_plot(a) -> int:
    from gaitjax import preflight

    preflight.input_file(a.results, "results file")
    if preflight.results_kind(a.results) == "optimize":
        from gaitjax.optimize.report import compare_with_grid
        from gaitjax.plot import plot_samples
        from gaitjax.store.optimization import load_optimization

        d = load_optimization(a.results)
        png = a.output or str(Path(a.results).with_suffix("")) + "_samples.png"
        preflight.plot_file(png, "samples plot",
                            inputs=[a.results] + ([a.heatmap] if a.heatmap else []))
        if a.heatmap:
            preflight.heatmap_file(a.heatmap, metric=d.metric, free=d.free)
        print(plot_samples(a.results, png, heatmap=a.heatmap, x=a.x, y=a.y))
        if a.heatmap:
            for line in compare_with_grid(a.results, a.heatmap):
                print(line)
        return 0
    if a.heatmap:
        raise UserError(f"{a.results}: --heatmap applies to an optimisation file only")
    preflight.sweep_file(a.results, "plot", metric=a.metric, stat=a.stat, axes=True)
    png = a.output or str(Path(a.results).with_suffix("")) + f"_{a.metric}.png"
    preflight.plot_file(png, "heat map", inputs=[a.results])
    from gaitjax.plot import plot_heatmaps

    png = plot_heatmaps(a.results, png, metric=a.metric, x=a.x, y=a.y,
                        log={"auto": None, "on": True, "off": False}[a.log], stat=a.stat,
                        min_survival=a.min_survival)
    print(png)
    return 0


def cmd_info(a) -> int:
    from gaitjax import preflight

    preflight.input_file(a.results, "results file")
    if preflight.results_kind(a.results) == "optimize":
        from gaitjax.optimize.report import info_lines

        print("\n".join(info_lines(a.results)))
        return 0
    from gaitjax.store.sweep import read_results

    axes, metrics, attrs = read_results(a.results)
    done = metrics.get("done")
    print(f"{a.results}: {attrs.get('name', '?')} ({attrs.get('robot', '?')} / {attrs.get('gait', '?')})")
    print(f"  duration {attrs.get('duration')} s, settle {attrs.get('settle')} s, seed {attrs.get('seed')}")
    for name, vals in axes.items():
        lo, hi = (vals[0], vals[-1]) if len(vals) else ("", "")
        print(f"  axis {name}: {len(vals)} values, {lo} .. {hi}")
    n = None
    n_rep = int(attrs.get("replicates", 0) or 0)
    if n_rep:
        print(f"  replicates: {n_rep} per cell (dimension 'replicate'); per-cell reductions "
              f"{'written' if int(attrs.get('reduced', 0)) else 'not yet written (computed on reading)'}"
              f": survival, <metric>.mean/.median/.std/.n, {100 * float(attrs.get('ci_level', 0.95)):g} % "
              f"intervals <metric>.mean_lo/_hi, .median_lo/_hi ({attrs.get('ci_method', '')}, "
              f"{attrs.get('bootstrap_resamples', '?')} resamples, seed {attrs.get('bootstrap_seed', '?')})")
    randomized = set(attrs.get("randomized_names") or [])
    for name, v in metrics.items():
        n = v.size
        if name == "done":
            continue
        what = "randomized per rollout" if name in randomized else "metric"
        print(f"  {what} {name}: shape {v.shape}")
    if done is not None:
        print(f"  progress: {int((done == 1).sum())}/{done.size} done, complete={int(attrs.get('complete', 0))}")
    elif n is not None:
        print(f"  complete={int(attrs.get('complete', 0))}")
    run = {k: attrs[k] for k in ("chunk", "chunk_per_device", "n_devices", "device_kind", "deterministic")
           if k in attrs}
    if run:
        det = ""
        on_cpu = str(run.get("device_kind", "")).lower() == "cpu"
        if "deterministic" in run and int(run["deterministic"]):
            det = "; deterministic XLA ops (bit-reproducible on a GPU)"
        elif "deterministic" in run and not on_cpu:
            det = "; XLA's default GPU ops (not bit-reproducible run to run: gaitjax --deterministic)"
        print(f"  computed in chunks of {run.get('chunk')} ({run.get('chunk_per_device')}/device x "
              f"{run.get('n_devices')} {run.get('device_kind')}): a resume keeps that shape{det}")
    v = attrs.get("versions")
    if isinstance(v, str):
        v = json.loads(v)
    if v:
        print("  versions: " + ", ".join(f"{k} {val}" for k, val in v.items()))
    return 0


def cmd_regions(a) -> int:
    from gaitjax import preflight

    preflight.sweep_file(a.results, "regions", metric=a.metric, stat=a.stat, min_axes=2)
    from gaitjax.analysis import low_cost_regions

    regions = low_cost_regions(a.results, metric=a.metric, factor=a.factor, min_size=a.min_size,
                               stat=a.stat, min_survival=a.min_survival)
    from gaitjax.tables import regions_table

    if regions:
        print(regions_table(regions, a.metric))
    else:  # say which condition left nothing
        need = [f"finite {a.metric}"]
        if a.min_size > 1:
            need.append(f"at least {a.min_size} connected cells")
        print(f"{a.results}: no region of {' and '.join(need)} within {a.factor:g}x of its panel's minimum"
              + (f" (cells need survival >= {a.min_survival:g})" if _replicated(a.results) else ""))
    return 0


def _replicated(path) -> bool:
    from gaitjax.store.sweep_read import read_header

    return bool(read_header(path).replicates)


def cmd_compare(a) -> int:
    from gaitjax import preflight

    png = a.output or (str(Path(a.b).with_suffix("")) + f"_vs_{Path(a.a).stem}_{a.metric}.png")
    if a.output:
        preflight.plot_file(png, "comparison plot", inputs=[a.a, a.b])
    for path in (a.a, a.b):
        preflight.sweep_file(path, "compare", metric=a.metric, replicated=True, axes=True)
    preflight.plot_file(png, "comparison plot", inputs=[a.a, a.b])
    from gaitjax.compare import compare_figure, compare_files
    from gaitjax.plot import save_png

    c = compare_files(a.a, a.b, metric=a.metric, stat=a.stat, level=a.level,
                      resamples=a.resamples, seed=a.seed, fdr=not a.no_fdr)
    for line in c.lines():
        print(line)
    print(save_png(compare_figure(c, x=a.x, y=a.y), png))
    return 0


def cmd_study(a) -> int:
    import importlib

    from gaitjax.studies import STUDIES

    return importlib.import_module(STUDIES[a.name][0]).main(a.args, prog=f"gaitjax study {a.name}")


def cmd_check(a) -> int:
    from gaitjax import preflight

    spec = _load(a.spec)
    what = "outer grid" if spec.is_optimization else "grid"
    size = (f"{what} {' x '.join(map(str, spec.shape)) or '1'} = {spec.size} optimisations"
            if spec.is_optimization else spec.describe_size())
    print(f"{a.spec}: ok: {spec.robot} / {spec.gait}, {size} of {spec.duration:g} s (settle "
          f"{spec.settle:g} s), seed {spec.seed}")
    for ax in spec.axes:
        print(f"  {ax.param}: {ax.size} values")
    if spec.replicated:
        r = spec.replicates
        per = (f"sample (so up to {spec.optimize.max_evals * r.n} rollouts per grid point)"
               if spec.is_optimization else f"cell (so {spec.n_runs} rollouts)")
        print(f"  replicates: {r.n} per {per}, bootstrap {r.resamples} resamples, "
              f"{100 * r.level:g} % intervals")
    for rz in spec.randomize:
        print(f"  randomized per rollout: {rz.describe()}")
    if spec.is_optimization:
        from gaitjax.optimize import outer_points
        from gaitjax.optimize.run import _capacity

        o = spec.optimize
        print(f"  optimisation: {o.method} minimising {o.metric}, at most {o.max_evals} {'samples' if spec.replicated else 'rollouts'} per"
              f" grid point (so {o.max_evals * spec.size} in all)")
        for fr in spec.free:
            print(f"  free {fr.param}: [{fr.low:g}, {fr.high:g}], start {fr.init:g}")
        work = preflight.optimize_size(spec, len(outer_points(spec)),
                                       _capacity(spec, len(spec.free))[0])
    else:
        work = preflight.sweep_size(spec)
    # a sweep's first line (its size) is the header's already
    for line in work.lines()[0 if spec.is_optimization else 1:]:
        print(f"  {line}")
    warning = work.warning()
    if warning:
        print(f"  {warning}")
        print(f"gaitjax: {a.spec}: {warning}", file=sys.stderr)
    return 0


def cmd_params(a) -> int:
    from gaitjax.registry import REGISTRY

    if a.robot:  # an unknown robot (or a faulty description file): one line, status 2
        from gaitjax.robots import get_robot

        get_robot(a.robot)
    robots = [a.robot] if a.robot else REGISTRY.robots()
    for r in robots:
        gaits = [a.gait] if a.gait else REGISTRY.gaits()
        for g in gaits:
            try:
                ps = REGISTRY.param_set(r, g)
            except UserError:
                if a.gait:  # asked for this pair: say why it does not fit
                    raise
                continue  # listing everything: only the pairs that fit
            from gaitjax.tables import params_table

            print(f"{r} / {g}:")
            print(params_table(ps.specs))
    return 0


def _stat_args(s) -> None:
    """--stat and --min-survival: how a replicated file's cells are read."""
    from gaitjax.store import STATS

    s.add_argument("--stat", choices=STATS, default=None,
                   help="replicated files: the statistic of each cell over its surviving "
                        "replicates (default mean), its survival, or ci (the width of the "
                        "interval of the mean)")
    s.add_argument("--min-survival", type=fraction, default=0.5, metavar="FRACTION",
                   help="replicated files: cells surviving less are hatched and never a "
                        "panel's best (default 0.5)")


def cmd_examples(a) -> int:
    from gaitjax import shipped

    specs, notebooks = shipped.example_specs(), shipped.example_notebooks()
    if not specs:
        raise UserError("no example specs ship with this installation of gaitjax")
    copy = a.copy or a.output is not None
    if a.name is None or (a.name == "all" and not copy):
        width = max(map(len, specs))
        for name, path in specs.items():
            print(f"{name:<{width}}  {shipped.description(path)}")
        print(f"gaitjax: {len(specs)} example specs: run one by name ('gaitjax sweep minitaur_cpu'),"
              " print it ('gaitjax examples NAME'), copy it ('gaitjax examples NAME --copy [-o DIR]',"
              f" NAME 'all' for every spec, 'notebooks' for the {len(notebooks)} notebooks)",
              file=sys.stderr)
        return 0
    by_stem = {p.stem: p for p in notebooks}
    if a.name == "notebooks" or (a.name in by_stem and a.name not in specs):
        chosen = notebooks if a.name == "notebooks" else [by_stem[a.name]]
        if not chosen:
            raise UserError("no notebooks ship with this installation of gaitjax")
        if not copy:
            for p in chosen:
                print(f"{p.stem:<24}  {_notebook_title(p)}")
            print(f"gaitjax: copy {'them' if len(chosen) > 1 else 'it'} with 'gaitjax examples"
                  f" {a.name} --copy [-o DIR]'", file=sys.stderr)
            return 0
    elif a.name == "all":
        chosen = list(specs.values())
    else:
        try:
            chosen = [shipped.example_spec(a.name)]
        except UserError:
            near = shipped.close_names(a.name, [*specs, *by_stem, "all", "notebooks"])
            hint = f"did you mean {' or '.join(near)}? " if near else ""
            raise UserError(f"no example {a.name!r} ({hint}'gaitjax examples' lists them)") from None
        if not copy:
            sys.stdout.write(chosen[0].read_text(encoding="utf-8"))
            return 0
    dest = Path(a.output or ".")
    if dest.exists() and not dest.is_dir():
        raise UserError(f"{dest}: exists and is not a directory")
    clash = [dest / p.name for p in chosen if (dest / p.name).exists()]
    if clash:
        more = f" (and {len(clash) - 1} more)" if len(clash) > 1 else ""
        raise UserError(f"{clash[0]}: already exists{more}; nothing copied (remove it, or copy"
                        " into another directory with -o DIR)")
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for p in chosen:
            with open(dest / p.name, "xb") as f:  # never overwrites, even in a race
                f.write(p.read_bytes())
            print(dest / p.name)
    except FileExistsError as e:
        raise UserError(f"{e.filename}: already exists; not overwritten") from None
    except OSError as e:
        raise UserError(f"{e.filename or dest}: cannot write ({e.strerror or e})") from None
    return 0


def _notebook_title(path: Path) -> str:
    """The first line of a notebook's first markdown cell, without its '#'s ('' if none)."""
    try:
        cells = json.loads(path.read_text(encoding="utf-8")).get("cells", [])
        md = next(c for c in cells if c.get("cell_type") == "markdown")
        src = md.get("source", "")
        src = "".join(src) if isinstance(src, list) else str(src)
        return src.strip().splitlines()[0].lstrip("#").strip()
    except (OSError, ValueError, StopIteration, IndexError, AttributeError):
        return ""


def _version() -> str:
    import gaitjax

    return gaitjax.__version__


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="gaitjax", description="Batched MJX parameter sweeps of legged-robot gaits.",
                      epilog="SPEC: a spec file, or a shipped example's name (gaitjax examples).")
    p.add_argument("--version", action="version", version=f"gaitjax {_version()}")
    p.add_argument("--debug", action="store_true",
                   help="show the full traceback of an unexpected error (a bug) instead of "
                        "writing it to a file")
    p.add_argument("--deterministic", action="store_true",
                   help="bit-reproducible GPU runs (XLA's deterministic ops; also "
                        "GAITJAX_DETERMINISTIC=1): two runs of a spec, or a resume and a straight "
                        "run, then agree to the bit on a GPU as they do on a CPU, at some speed")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=OneLineParser)

    s = sub.add_parser("sweep", help="evaluate a sweep spec's grid and write an HDF5 file")
    s.add_argument("spec", help="sweep spec (TOML)")
    s.add_argument("-o", "--output", help="results file (default: <spec name>.h5)")
    s.add_argument("--chunk", type=positive_int,
                   help="rollouts per batched evaluation, a multiple of the device count (default:"
                        " chosen from free device memory; a resume keeps the chunk OUT was started"
                        " with)")
    s.add_argument("--rechunk", action="store_true",
                   help="resume OUT in another chunk size (--chunk) or on another device count than"
                        " it was started with; its remaining rollouts then differ from a straight"
                        " run's in the last bits (refused without this flag)")
    s.add_argument("--overwrite", action="store_true",
                   help="replace a results file of another spec (or a damaged one)")
    s.add_argument("--yes", action="store_true",
                   help=f"run a sweep above the size limit ({MAX_ROLLOUTS_TEXT} rollouts or a "
                        f"{MAX_FILE_TEXT} file), which is refused without it")
    s.add_argument("--plot", metavar="PNG", help="also write a heat map of --metric (.png)")
    s.add_argument("--metric", default="cot", help="metric for --plot (default cot)")
    s.add_argument("--seed", type=int, help="override the spec's seed (an independent repeat with "
                   "other rollout noise)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    s.add_argument("-v", "--verbose", action="store_true", help="one line per chunk (no progress bar)")
    g = s.add_argument_group("several hosts (jax.distributed; run the same command on every host)")
    g.add_argument("--distributed", action="store_true",
                   help="join JAX's multi-process runtime (settings found from the cluster's environment)")
    g.add_argument("--coordinator", metavar="HOST:PORT", help="address of process 0's coordinator")
    g.add_argument("--num-processes", type=int, metavar="N", help="number of processes")
    g.add_argument("--process-id", type=int, metavar="I", help="this process's index, 0..N-1")
    s.set_defaults(func=cmd_sweep)

    s = sub.add_parser("optimize", help="optimise a spec's [[free]] parameters (CMA-ES or Nelder-Mead)")
    s.add_argument("spec", help="optimisation spec (TOML with [[free]] and [optimize])")
    s.add_argument("-o", "--output", help="results file (default: <spec name>.h5)")
    s.add_argument("--method", choices=("cmaes", "nelder-mead"), help="override [optimize] method")
    s.add_argument("--max-evals", type=positive_int, help="override [optimize] max_evals")
    s.add_argument("--seed", type=int, help="override the spec's seed (an independent repeat: "
                   "other rollout noise and other CMA-ES samples)")
    s.add_argument("--overwrite", action="store_true", help="replace a results file of another spec")
    s.add_argument("--yes", action="store_true",
                   help=f"run an optimisation above the size limit ({MAX_ROLLOUTS_TEXT} rollouts or "
                        f"a {MAX_FILE_TEXT} file), which is refused without it")
    s.add_argument("--plot", metavar="PNG", help="also plot the samples (over --heatmap if given)")
    s.add_argument("--heatmap", metavar="GRID.h5", help="a sweep of the same axes to plot under the samples")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    s.add_argument("-v", "--verbose", action="store_true", help="one line per generation")
    s.add_argument("--stop-after", type=nonnegative_float, metavar="SECONDS",
                   help="pause after the generation in flight once SECONDS of wall clock have "
                        "passed (compile included); the file is kept resumable and the same "
                        f"command goes on from it (exit status {EXIT_PAUSED})")
    s.set_defaults(func=cmd_optimize)

    s = sub.add_parser("refine", help="gradient refinement (optax, forward-mode through MJX) of the free parameters")
    s.add_argument("spec", help="optimisation spec (its [[free]] box and [optimize] metric)")
    s.add_argument("--from", dest="start", metavar="OPT.h5", help="start at each point's best of this optimisation")
    s.add_argument("-o", "--output", help="results file (default: <spec name>_refined.h5)")
    s.add_argument("--steps", type=nonnegative_int, default=20, help="gradient steps (0: only "
                   "the start's cost and gradient)")
    s.add_argument("--lr", type=positive_float, default=0.02,
                   help="learning rate in box-normalised units")
    s.add_argument("--seeds", type=positive_int, default=8,
                   help="rollouts averaged per cost and gradient")
    s.add_argument("--optimizer", choices=("adam", "sgd"), default="adam")
    s.add_argument("-v", "--verbose", action="store_true", help="one line per step")
    s.set_defaults(func=cmd_refine)

    s = sub.add_parser("diagram", help="footfall diagram (or --torus phase portrait) of one gait of a"
                                       " spec (a recorded rollout)", description=_RECORD_DOC)
    s.add_argument("spec")
    s.add_argument("--at", help="the point: NAME=VALUE,... (e.g. period=0.33,lag=0.9pi)")
    s.add_argument("-o", "--output", help="PNG (default: <spec name>_footfalls.png, or _torus.png)")
    s.add_argument("--cycles", type=positive_float, default=2.0,
                   help="gait cycles shown (the last ones)")
    s.add_argument("--torus", action="store_true",
                   help="the phase portrait on the torus instead (clock gaits: the clock s and the"
                        " leg angles theta, as in the RHex seed's Figs. 2-3)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    s.set_defaults(func=cmd_diagram)

    s = sub.add_parser("render", help="video of one gait of a spec (MuJoCo offscreen renderer)",
                       description=_RECORD_DOC)
    s.add_argument("spec")
    s.add_argument("--at", help="the point: NAME=VALUE,... (e.g. period=0.33,lag=0.9pi)")
    s.add_argument("-o", "--output", help="video: .mp4 (needs gaitjax[video]) or .gif (default: "
                   "<spec name>.mp4 where gaitjax[video] is installed, else .gif)")
    s.add_argument("--fps", type=positive_float, default=30.0)
    s.add_argument("--width", type=_pixels, default=640)
    s.add_argument("--height", type=_pixels, default=480)
    s.add_argument("--distance", type=positive_float, default=1.4,
                   help="camera distance from the base (m)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    s.set_defaults(func=cmd_render)

    s = sub.add_parser("plot", help="heat maps of a results file (samples of an optimisation)")
    s.add_argument("results")
    s.add_argument("-o", "--output", help="PNG (default: <results>_<metric>.png)")
    s.add_argument("--metric", default="cot")
    s.add_argument("--x", help="axis on x")
    s.add_argument("--y", help="axis on y")
    s.add_argument("--heatmap", metavar="GRID.h5",
                   help="for an optimisation file: a sweep of the same axes to draw under the samples")
    s.add_argument("--log", choices=("auto", "on", "off"), default="auto", help="log colour scale")
    _stat_args(s)
    s.set_defaults(func=cmd_plot)

    s = sub.add_parser("compare", help="two replicated maps cell by cell: differences, "
                       "permutation tests, survival")
    s.add_argument("a", metavar="A.h5")
    s.add_argument("b", metavar="B.h5")
    s.add_argument("--metric", default="cot")
    s.add_argument("--stat", choices=("mean", "median"), default="mean",
                   help="the statistic compared (over surviving replicates)")
    s.add_argument("--level", type=open_fraction, default=0.95,
                   help="confidence level (default 0.95)")
    s.add_argument("--resamples", type=positive_int, default=2000,
                   help="permutations and bootstrap resamples per cell (default 2000)")
    s.add_argument("--seed", type=int, default=0, help="seed of the resampling (default 0)")
    s.add_argument("--no-fdr", action="store_true",
                   help="raw p-values (default: Benjamini-Hochberg over the cells)")
    s.add_argument("-o", "--output", help="PNG (default: <B>_vs_<A>_<metric>.png)")
    s.add_argument("--x", help="axis on x")
    s.add_argument("--y", help="axis on y")
    s.set_defaults(func=cmd_compare)

    s = sub.add_parser("info", help="what a results file holds")
    s.add_argument("results")
    s.set_defaults(func=cmd_info)

    s = sub.add_parser("regions", help="connected low-cost regions of each panel and their gaits")
    s.add_argument("results")
    s.add_argument("--metric", default="cot")
    s.add_argument("--factor", type=positive_float, default=2.0,
                   help="region: within this factor of the panel minimum")
    s.add_argument("--min-size", type=positive_int, default=1, help="ignore regions of fewer cells")
    _stat_args(s)
    s.set_defaults(func=cmd_regions)

    from gaitjax.studies import STUDIES

    s = sub.add_parser("study", help="run one of the papers' studies (gaitjax study NAME --help)",
                       description="Run a paper's study; its options follow NAME (gaitjax study NAME --help). "
                       + "; ".join(f"{k}: {v[1]}" for k, v in STUDIES.items()))
    s.add_argument("name", choices=sorted(STUDIES), help="the study")
    s.add_argument("args", nargs=argparse.REMAINDER, help="the study's options")
    s.set_defaults(func=cmd_study)

    s = sub.add_parser("check", help="validate a sweep spec without running it: its size, file "
                       "and estimated time", description="Validate a spec without running it, and "
                       "say how large its run is: rollouts, results file, and an estimated time from"
                       " the rollout rates earlier sweeps measured (unknown until one ran). Above "
                       f"{MAX_ROLLOUTS_TEXT} rollouts or a {MAX_FILE_TEXT} file it warns: sweep and "
                       "optimize then need --yes.")
    s.add_argument("spec")
    s.set_defaults(func=cmd_check)

    s = sub.add_parser("params", help="list the parameters a robot and gait accept")
    s.add_argument("robot", nargs="?")
    s.add_argument("gait", nargs="?")
    s.set_defaults(func=cmd_params)

    s = sub.add_parser("examples", help="list, print or copy the example specs and notebooks",
                       description="Without NAME: the example specs, each with its description. "
                       "NAME: print that spec; with --copy or -o DIR: copy it ('all': every spec, "
                       "'notebooks': the notebooks) into DIR, never overwriting a file.")
    s.add_argument("name", nargs="?", help="an example's name, 'all' or 'notebooks'")
    s.add_argument("--copy", action="store_true", help="copy into DIR (default: the working directory)")
    s.add_argument("-o", "--output", metavar="DIR", help="the directory to copy into (implies --copy)")
    s.set_defaults(func=cmd_examples)
    return p


def main(argv=None) -> int:
    """The command: its exit status (0, 2 for a user mistake, 130 when interrupted, 141 when
    its output pipe was closed early)."""
    try:
        try:
            return _main(argv)
        finally:
            sys.stdout.flush()  # a closed pipe shows here, not as a traceback at exit
    except BrokenPipeError:
        # the reader went away (gaitjax params | head -1): no traceback, and none at exit when
        # Python flushes stdout again
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE


def _main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.deterministic or deterministic_requested():
        enable_deterministic()  # before JAX starts its backend
    try:
        return args.func(args)
    except UserError as e:
        print(f"gaitjax: error: {one_line(e)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("gaitjax: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        raise
    except Exception as e:  # noqa: BLE001 - a bug: one line, the traceback in a file
        if args.debug or os.environ.get("GAITJAX_DEBUG", "").strip() not in ("", "0"):
            raise
        return _internal_error(e, argv)


def _internal_error(e: BaseException, argv) -> int:
    """Report an unexpected error in one line on stderr: what failed, where (the innermost
    gaitjax frame), and the file its full traceback was written to (in gaitjax's cache folder,
    else the temporary directory). Returns :data:`EXIT_INTERNAL_ERROR`."""
    import tempfile
    import time
    import traceback

    frames = traceback.extract_tb(e.__traceback__)
    libs = {os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)}
    package = os.path.dirname(os.path.abspath(__file__))

    def ours_(f) -> bool:  # gaitjax's code (installed or not), or code that is no library's
        path = os.path.realpath(f.filename)
        return (path.startswith(os.path.realpath(package) + os.sep)
                or not (any(path.startswith(p + os.sep) for p in libs)
                        or "site-packages" in path))

    ours = [f for f in frames if ours_(f)] or frames
    where = ""
    if ours:
        f = ours[-1]
        shown = (os.path.join("gaitjax", os.path.relpath(f.filename, package))
                 if os.path.abspath(f.filename).startswith(package + os.sep)
                 else os.path.basename(f.filename))
        where = f" in {f.name} ({shown}:{f.lineno})"
    text = "".join(traceback.format_exception(type(e), e, e.__traceback__))
    command = " ".join(["gaitjax", *map(str, sys.argv[1:] if argv is None else argv)])
    head = f"gaitjax {_version()}: {command}\n{time.strftime('%Y-%m-%d %H:%M:%S')}\n\n"
    name = f"gaitjax-error-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.txt"
    from gaitjax.runtime import user_cache_dir

    written = None
    for d in (user_cache_dir(), Path(tempfile.gettempdir())):
        if d is None:
            continue
        try:
            d.mkdir(parents=True, exist_ok=True)
            (d / name).write_text(head + text, encoding="utf-8")
            written = d / name
            break
        except OSError:
            continue
    msg = one_line(f"{type(e).__name__}: {e}")[:200]
    tail = (f"the full traceback is in {written}" if written is not None
            else "the traceback could not be written; rerun with --debug to see it")
    print(f"gaitjax: internal error{where}: {msg} (a bug, not your input: {tail}; "
          "'gaitjax --debug ...' shows it)", file=sys.stderr)
    return EXIT_INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
