"""Bad inputs to every subcommand: each is one line on stderr with exit status 2, no traceback,
nothing compiled, and no file changed or created.

The command runs as a subprocess (``python -m gaitjax``), a few at a time, in one folder of
inputs: spec files, small results files written with the store (no rollout: the metrics are
made up), an optimisation file, damaged and empty files. ``GAITJAX_TEST_NO_COMPILE`` makes
building an evaluator (the way to every compile) an internal error, so a case that got as far
as compiling fails here with status 1: every refusal below comes before the first compile.
Every file of the folder is hashed before and after, and the folder must hold the same files.
"""

import hashlib
import importlib.util
import os
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

HEAD = 'robot = "minitaur"\ngait = "ellipse"\nduration = 1.0\nsettle = 0.2\n'
PERIOD = '[[axes]]\nparam = "ellipse.period"\nvalues = [0.3, 0.4, 0.5]\n'
LAG = '[[axes]]\nparam = "ellipse.lag"\nvalues = [0, "pi"]\n'
REPS = "[replicates]\nn = 3\nresamples = 100\n"
FREE = textwrap.dedent("""
    [[free]]
    param = "ellipse.period"
    low = 0.25
    high = 1.0
    init = 0.5

    [[free]]
    param = "ellipse.lag"
    low = 0
    high = "2pi"

    [optimize]
    method = "cmaes"
    max_evals = 16
    popsize = 8
""")
HUGE_AXES = "".join(f'[[axes]]\nparam = "ellipse.{p}"\nlinspace = [{lo}, {hi}, 1000]\n'
                    for p, lo, hi in (("period", 0.25, 1.0), ("lag", 0, '"2pi"'), ("a", 0.2, 0.6)))

#: (id, arguments, a piece of the error line)
CASES = [
    # the command line itself
    ("no-command", [], "required: cmd"),
    ("unknown-command", ["frobnicate"], "invalid choice: 'frobnicate'"),
    ("unknown-global-option", ["--bogus", "info", "grid2.h5"], "unrecognized arguments"),
    # sweep
    ("sweep-chunk-0", ["sweep", "tiny.toml", "--chunk", "0"], "--chunk: must be a positive"),
    ("sweep-chunk-negative", ["sweep", "tiny.toml", "--chunk", "-3"], "--chunk"),
    ("sweep-chunk-word", ["sweep", "tiny.toml", "--chunk", "abc"], "expected a positive integer"),
    ("sweep-missing-spec", ["sweep", "missing.toml"], "missing.toml: no such spec file"),
    ("sweep-directory-spec", ["sweep", "adir"], "is a directory, not a spec file"),
    ("sweep-non-utf8-spec", ["sweep", "nonutf8.toml"], "not a UTF-8 text file"),
    ("sweep-empty-spec", ["sweep", "empty.toml"], "empty.toml"),
    ("sweep-unknown-parameter", ["sweep", "bad.toml"], "unknown parameter 'ellipse.perod'"),
    ("sweep-spec-as-output", ["sweep", "tiny.toml", "-o", "tiny.toml", "--overwrite"],
     "names the spec file itself"),
    ("sweep-toml-output", ["sweep", "tiny.toml", "-o", "other.toml"], "ends in .toml"),
    ("sweep-hardlink-to-spec", ["sweep", "tiny.toml", "-o", "alias.h5", "--overwrite"],
     "names the spec file itself"),
    ("sweep-symlink-to-spec", ["sweep", "tiny.toml", "-o", "link.h5"], "names the spec file itself"),
    ("sweep-png-output", ["sweep", "tiny.toml", "-o", "out.png"], "not .png"),
    ("sweep-directory-output", ["sweep", "tiny.toml", "-o", "adir"], "names a directory"),
    ("sweep-output-in-missing-dir", ["sweep", "tiny.toml", "-o", "nodir/x.h5"], "does not exist"),
    ("sweep-plot-txt", ["sweep", "tiny.toml", "-o", "t.h5", "--plot", "x.txt"], "as .png, not .txt"),
    ("sweep-plot-is-output", ["sweep", "tiny.toml", "-o", "t.png.h5", "--plot", "t.png.h5"],
     "name the same file"),
    ("sweep-plot-h5", ["sweep", "tiny.toml", "--plot", "tiny.h5"], "as .png, not .h5"),
    ("sweep-plot-missing-dir", ["sweep", "tiny.toml", "-o", "t.h5", "--plot", "nodir/p.png"],
     "does not exist"),
    ("sweep-unknown-metric", ["sweep", "tiny.toml", "-o", "t.h5", "--plot", "t.png", "--metric",
                              "nope"], "unknown metric 'nope' for robot minitaur"),
    ("sweep-huge-without-yes", ["sweep", "huge.toml", "-o", "huge.h5"], "run only with --yes"),
    ("sweep-optimisation-spec", ["sweep", "opt.toml"], "gaitjax optimize"),
    ("sweep-other-specs-file", ["sweep", "tiny.toml", "-o", "grid2.h5"], "a different spec"),
    ("sweep-truncated-output", ["sweep", "tiny.toml", "-o", "trunc.h5"], "truncated file"),
    ("sweep-empty-output", ["sweep", "tiny.toml", "-o", "empty.h5"], "not a readable HDF5"),
    ("sweep-optimisation-file-output", ["sweep", "tiny.toml", "-o", "opt.h5"],
     "is an optimisation file"),
    ("sweep-resume-other-chunk", ["sweep", "part.toml", "-o", "part.h5", "--chunk", "4"],
     "pass --rechunk"),
    ("sweep-negative-seed", ["sweep", "tiny.toml", "-o", "t.h5", "--seed", "-1"], "--seed"),
    ("sweep-num-processes-word", ["sweep", "tiny.toml", "--num-processes", "two"], "invalid int"),
    # optimize
    ("optimize-sweep-spec", ["optimize", "tiny.toml"], "no [[free]] parameters"),
    ("optimize-max-evals-0", ["optimize", "opt.toml", "--max-evals", "0"], "--max-evals"),
    ("optimize-unknown-method", ["optimize", "opt.toml", "--method", "foo"], "invalid choice"),
    ("optimize-spec-as-output", ["optimize", "opt.toml", "-o", "opt.toml"],
     "names the spec file itself"),
    ("optimize-plot-txt", ["optimize", "opt.toml", "-o", "o.h5", "--plot", "s.txt"], "not .txt"),
    ("optimize-heatmap-missing", ["optimize", "opt.toml", "-o", "o.h5", "--plot", "s.png",
                                  "--heatmap", "missing.h5"], "missing.h5: no such file"),
    ("optimize-heatmap-optimisation", ["optimize", "opt.toml", "-o", "o.h5", "--plot", "s.png",
                                       "--heatmap", "opt.h5"], "is an optimisation file"),
    ("optimize-heatmap-other-axes", ["optimize", "opt.toml", "-o", "o.h5", "--plot", "s.png",
                                     "--heatmap", "grid1.h5"], "ellipse.lag"),
    ("optimize-heatmap-without-plot", ["optimize", "opt.toml", "-o", "o.h5", "--heatmap",
                                       "grid2.h5"], "give --plot too"),
    ("optimize-sweep-file-output", ["optimize", "opt.toml", "-o", "grid2.h5"],
     "not a gaitjax optimisation file"),
    ("optimize-huge-without-yes", ["optimize", "opthuge.toml", "-o", "oh.h5"], "--yes"),
    # refine
    ("refine-from-missing", ["refine", "opt.toml", "--from", "missing.h5"], "no such file"),
    ("refine-from-sweep-file", ["refine", "opt.toml", "--from", "grid2.h5"],
     "is a sweep's results file"),
    ("refine-from-empty", ["refine", "opt.toml", "--from", "empty.h5"], "is empty"),
    ("refine-from-unfinished", ["refine", "opt.toml", "--from", "opt.h5", "-o", "r.h5"],
     "no finished optimisation"),
    ("refine-steps-negative", ["refine", "opt.toml", "--steps", "-1"], "--steps"),
    ("refine-seeds-0", ["refine", "opt.toml", "--seeds", "0"], "--seeds"),
    ("refine-lr-negative", ["refine", "opt.toml", "--lr", "-1"], "--lr"),
    ("refine-lr-nan", ["refine", "opt.toml", "--lr", "nan"], "--lr"),
    ("refine-sweep-spec", ["refine", "tiny.toml"], "no [[free]] parameters"),
    ("refine-overwrites-a-sweep", ["refine", "opt.toml", "-o", "grid2.h5"],
     "not a refinement file"),
    # diagram
    ("diagram-cycles-negative", ["diagram", "tiny.toml", "--cycles", "-1"], "--cycles"),
    ("diagram-cycles-0", ["diagram", "tiny.toml", "--cycles", "0"], "--cycles"),
    ("diagram-txt-output", ["diagram", "tiny.toml", "-o", "d.txt"], "not .txt"),
    ("diagram-spec-as-output", ["diagram", "tiny.toml", "-o", "tiny.toml"],
     "names the spec file itself"),
    ("diagram-unknown-parameter", ["diagram", "tiny.toml", "--at", "nope=1"],
     "unknown parameter 'nope'"),
    ("diagram-at-without-value", ["diagram", "tiny.toml", "--at", "period"], "NAME=VALUE"),
    ("diagram-at-out-of-bounds", ["diagram", "tiny.toml", "--at", "period=99"], "upper bound"),
    ("diagram-torus-of-ellipse", ["diagram", "tiny.toml", "--torus"], "not a clock gait"),
    ("diagram-missing-dir", ["diagram", "tiny.toml", "-o", "nodir/d.png"], "does not exist"),
    # render
    ("render-txt-output", ["render", "tiny.toml", "-o", "v.txt"], "not .txt"),
    ("render-fps-0", ["render", "tiny.toml", "--fps", "0"], "--fps"),
    ("render-width-4", ["render", "tiny.toml", "--width", "4"], "at least 16"),
    ("render-height-word", ["render", "tiny.toml", "--height", "tall"], "--height"),
    ("render-distance-negative", ["render", "tiny.toml", "--distance", "-1"], "--distance"),
    ("render-missing-dir", ["render", "tiny.toml", "-o", "nodir/v.gif"], "does not exist"),
    ("render-bad-value", ["render", "tiny.toml", "-o", "v.gif", "--at", "lag=abc"], "--at"),
    # plot
    ("plot-txt-output", ["plot", "grid2.h5", "-o", "x.txt"], "as .png, not .txt"),
    ("plot-input-as-output", ["plot", "grid2.h5", "-o", "grid2.h5"], "names the input file"),
    ("plot-toml-output", ["plot", "grid2.h5", "-o", "grid2.toml"], ".toml"),
    ("plot-unknown-metric", ["plot", "grid2.h5", "--metric", "nope"], "unknown metric 'nope'"),
    ("plot-missing", ["plot", "missing.h5"], "no such file"),
    ("plot-directory", ["plot", "adir"], "is a directory"),
    ("plot-empty", ["plot", "empty.h5"], "is empty"),
    ("plot-truncated", ["plot", "trunc.h5"], "truncated file"),
    ("plot-corrupt", ["plot", "corrupt.h5"], "corrupt.h5"),
    ("plot-heatmap-on-sweep", ["plot", "grid2.h5", "--heatmap", "grid2.h5"],
     "optimisation file only"),
    ("plot-no-axes", ["plot", "grid0.h5"], "no axes"),
    ("plot-unknown-axis", ["plot", "grid2.h5", "--x", "nope", "-o", "p.png"], "nope"),
    ("plot-min-survival-2", ["plot", "rep2.h5", "--min-survival", "2"], "--min-survival"),
    ("plot-unknown-stat", ["plot", "rep2.h5", "--stat", "mode"], "invalid choice"),
    ("plot-std-of-one-draw", ["plot", "grid2.h5", "--stat", "std"], "needs replicates"),
    ("plot-samples-heatmap-missing", ["plot", "opt.h5", "--heatmap", "missing.h5"],
     "no such file"),
    ("plot-samples-txt", ["plot", "opt.h5", "-o", "s.txt"], "not .txt"),
    ("plot-a-spec", ["plot", "tiny.toml"], "not a readable HDF5 file"),
    # info
    ("info-missing", ["info", "missing.h5"], "no such file"),
    ("info-empty", ["info", "empty.h5"], "is empty"),
    ("info-corrupt", ["info", "corrupt.h5"], "corrupt.h5"),
    ("info-directory", ["info", "adir"], "is a directory"),
    ("info-a-spec", ["info", "tiny.toml"], "not a readable HDF5 file"),
    # regions
    ("regions-unknown-metric", ["regions", "grid2.h5", "--metric", "nope"], "unknown metric"),
    ("regions-one-axis", ["regions", "grid1.h5"], "needs 2 numeric axes"),
    ("regions-one-axis-unknown-metric", ["regions", "grid1.h5", "--metric", "nope"],
     "unknown metric"),
    ("regions-no-axes", ["regions", "grid0.h5"], "no axes"),
    ("regions-optimisation-file", ["regions", "opt.h5"], "is an optimisation file"),
    ("regions-factor-negative", ["regions", "grid2.h5", "--factor", "-1"], "--factor"),
    ("regions-min-survival-2", ["regions", "rep2.h5", "--min-survival", "2"], "--min-survival"),
    ("regions-min-size-0", ["regions", "grid2.h5", "--min-size", "0"], "--min-size"),
    ("regions-truncated", ["regions", "trunc.h5"], "truncated file"),
    # compare
    ("compare-single-draw", ["compare", "grid2.h5", "rep2.h5"], "needs replicates"),
    ("compare-optimisation-file", ["compare", "opt.h5", "rep2.h5"], "is an optimisation file"),
    ("compare-txt-output", ["compare", "rep2.h5", "rep2.h5", "-o", "c.txt"], "not .txt"),
    ("compare-level-2", ["compare", "rep2.h5", "rep2.h5", "--level", "2"], "--level"),
    ("compare-resamples-0", ["compare", "rep2.h5", "rep2.h5", "--resamples", "0"],
     "--resamples"),
    ("compare-missing", ["compare", "rep2.h5", "missing.h5"], "no such file"),
    ("compare-unknown-metric", ["compare", "rep2.h5", "rep2.h5", "--metric", "nope"],
     "unknown metric"),
    ("compare-other-grid", ["compare", "rep2.h5", "rep1.h5", "-o", "c.png"], "axes"),
    ("compare-input-as-output", ["compare", "rep2.h5", "rep1.h5", "-o", "rep1.h5"],
     "names the input file"),
    # study
    ("study-unknown", ["study", "nope"], "invalid choice: 'nope'"),
    ("study-rise-trials-0", ["study", "rise", "--trials", "0", "-o", "rise.h5"], "--trials"),
    ("study-rise-bad-walls", ["study", "rise", "--walls", "abc"], "--walls"),
    ("study-rise-unknown-option", ["study", "rise", "--bogus"], "unrecognized arguments"),
    ("study-biped-no-output", ["study", "biped"], "-o/--out"),
    ("study-rise-plot-txt", ["study", "rise", "--plot", "x.txt"], "not .txt"),
    ("study-rise-spec-output", ["study", "rise", "-o", "tiny.toml"], "never overwritten"),
    ("study-biped-png-txt", ["study", "biped", "-o", "b.h5", "--png", "x.txt"], "prefix of PNG"),
    ("study-rhex-png-output", ["study", "rhex", "-o", "x.png"], "not .png"),
    # check
    ("check-missing", ["check", "missing.toml"], "missing.toml: no such spec file"),
    ("check-missing-in-folder", ["check", "adir/missing.toml"], "spec file not found"),
    ("check-non-utf8", ["check", "nonutf8.toml"], "not a UTF-8 text file"),
    ("check-directory", ["check", "adir"], "is a directory"),
    ("check-unknown-parameter", ["check", "bad.toml"], "unknown parameter"),
    ("check-a-results-file", ["check", "grid2.h5"], "not a UTF-8 text file"),
    # params
    ("params-unknown-robot", ["params", "hexapod"], "unknown robot 'hexapod'"),
    ("params-unknown-gait", ["params", "minitaur", "nogait"], "unknown gait 'nogait'"),
    ("params-gait-that-does-not-fit", ["params", "rhex", "ellipse"], "does not fit"),
    # examples
    ("examples-unknown", ["examples", "nope"], "no example 'nope'"),
    ("examples-copy-onto-a-file", ["examples", "minitaur_cpu", "--copy", "-o", "tiny.toml"],
     "not a directory"),
    ("examples-copy-clash", ["examples", "minitaur_cpu", "--copy", "-o", "ex"], "already exists"),
]

if importlib.util.find_spec("imageio") is None:  # the video extra is not installed here
    CASES.append(("render-mp4-without-extra", ["render", "tiny.toml", "-o", "v.mp4"],
                  "gaitjax[video]"))


def _fake_sweep(d: Path, name: str, body: str, *, done: int | None = None, run=None):
    """A spec file and its results file with made-up metrics (no rollout is run)."""
    from gaitjax.registry import REGISTRY, metrics_for
    from gaitjax.store.sweep import open_store
    from gaitjax.sweep.spec import parse_spec

    text = f'name = "{name}"\n' + HEAD + body
    (d / f"{name}.toml").write_text(text)
    spec = parse_spec(text, REGISTRY, path=str(d / f"{name}.toml"))
    metrics = metrics_for(spec.robot)
    n = spec.n_runs if done is None else done
    rng = np.random.default_rng(0)
    res = {m.name: (np.zeros(n, np.int8) if m.kind == "flag" else rng.uniform(0.5, 2.0, n))
           for m in metrics}
    with open_store(d / f"{name}.h5", spec, metrics, {"test": "1"}) as st:
        if run:
            st.note_run(run)
        st.write(np.arange(n), res)
        if done is None:
            st.finish()


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    from gaitjax.optimize.run import _capacity, outer_points
    from gaitjax.registry import REGISTRY
    from gaitjax.store.optimization import open_optimization
    from gaitjax.sweep.spec import parse_spec

    d = tmp_path_factory.mktemp("bad-inputs")
    (d / "tiny.toml").write_text('name = "tiny"\n' + HEAD + PERIOD)
    (d / "bad.toml").write_text(HEAD + "[fixed]\nellipse.perod = 0.3\n")
    (d / "empty.toml").write_text("")
    (d / "nonutf8.toml").write_bytes(b'robot = "minitaur"\n# caf\xe9 \xff\n')
    (d / "huge.toml").write_text('name = "huge"\n' + HEAD + HUGE_AXES)
    opt = 'name = "opt"\n' + HEAD + FREE
    (d / "opt.toml").write_text(opt)
    (d / "opthuge.toml").write_text('name = "opthuge"\n' + HEAD + FREE.replace(
        "max_evals = 16", "max_evals = 100000") + "[[axes]]\nparam = \"ellipse.a\"\n"
        "linspace = [0.2, 0.6, 1000]\n")
    os.link(d / "tiny.toml", d / "alias.h5")  # the spec under another name: same inode
    os.symlink("tiny.toml", d / "link.h5")
    (d / "adir").mkdir()
    (d / "ex").mkdir()
    (d / "ex" / "minitaur_cpu.toml").write_text("# an edited copy\n")
    _fake_sweep(d, "grid2", PERIOD + LAG)
    _fake_sweep(d, "grid1", PERIOD)
    _fake_sweep(d, "grid0", "")
    _fake_sweep(d, "rep2", PERIOD + LAG + REPS)
    _fake_sweep(d, "rep1", PERIOD + REPS)
    # a sweep started in chunks of 2 and stopped after its first chunk
    _fake_sweep(d, "part", PERIOD + LAG, done=2,
                run={"chunk": 2, "chunk_per_device": 2, "n_devices": 1, "device_kind": "cpu",
                     "bytes_per_rollout": -1, "chunk_limit": "--chunk"})
    spec = parse_spec(opt, REGISTRY, path=str(d / "opt.toml"))
    cap, _ = _capacity(spec, len(spec.free))
    open_optimization(str(d / "opt.h5"), spec, outer_points(spec), cap, {"test": "1"},
                      False).close()
    data = (d / "grid2.h5").read_bytes()
    (d / "trunc.h5").write_bytes(data[: len(data) // 3])
    rng = np.random.default_rng(1)
    (d / "corrupt.h5").write_bytes(data[:512] + rng.bytes(len(data) - 512))
    (d / "empty.h5").write_bytes(b"")
    return d


def _snapshot(d: Path) -> dict:
    """Every entry under ``d``: a file's SHA-256, a link's target, a directory's name."""
    out = {}
    for p in sorted(d.rglob("*")):
        rel = str(p.relative_to(d))
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif p.is_dir():
            out[rel] = "dir"
        else:
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _run(d: Path, args: list[str]):
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "GAITJAX_TEST_KILL")}
    env.update(GAITJAX_CACHE="off", GAITJAX_TEST_NO_COMPILE="1", PYTHONUNBUFFERED="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]),
               TMPDIR=str(d.parent / f"{d.name}-tmp"))
    return subprocess.run([sys.executable, "-m", "gaitjax", *args], capture_output=True,
                          text=True, cwd=d, env=env, timeout=180)


@pytest.fixture(scope="module")
def results(inputs):
    """Every case run once (two at a time: the machine's cores), and the folder before/after."""
    (inputs.parent / f"{inputs.name}-tmp").mkdir(exist_ok=True)
    before = _snapshot(inputs)
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = dict(zip([c[0] for c in CASES],
                        pool.map(lambda c: _run(inputs, c[1]), CASES)))
    return runs, before, _snapshot(inputs)


def test_there_are_many_distinct_bad_inputs_across_every_subcommand():
    ids = [c[0] for c in CASES]
    assert len(ids) == len(set(ids)) and len({tuple(c[1]) for c in CASES}) == len(CASES)
    assert len(CASES) >= 40
    from gaitjax.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "cmd")
    covered = {c[1][0] for c in CASES if c[1] and c[1][0] in sub.choices}
    assert covered == set(sub.choices), set(sub.choices) - covered


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_a_bad_input_is_one_line_with_status_2(results, case):
    name, args, needle = case
    r = results[0][name]
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2, (args, r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    assert len(lines) == 1 and lines[0].startswith("gaitjax: error: "), r.stderr
    assert needle in lines[0], (needle, lines[0])


def test_no_input_file_changed_and_nothing_was_created(results, inputs):
    _, before, after = results
    changed = sorted(k for k in before if after.get(k) != before[k])
    created = sorted(set(after) - set(before))
    assert not changed and not created, (changed, created)
    assert not list((inputs.parent / f"{inputs.name}-tmp").iterdir())  # no traceback files
