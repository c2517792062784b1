"""Faults a long sweep must survive: kills at any point, signals, out-of-memory, NaN rollouts,
corrupt or edited inputs, full or unwritable disks.

Every sweep here is one small spec (4 x 6 = 24 rollouts of DURATION s) in chunks of BATCH, so the
in-process runs reuse the session's compiled evaluator. The SIGKILL chain runs the CLI in
subprocesses sharing one persistent compilation cache (the first compiles, the others load it).
"""

import errno
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import BATCH, DURATION, SETTLE

REPO = Path(__file__).resolve().parents[1]

SPEC_TEXT = textwrap.dedent(f"""
    name = "faults"
    robot = "minitaur"
    gait = "ellipse"
    duration = {DURATION}
    settle = {SETTLE}
    seed = 11

    [fixed]
    ellipse.symmetry = "antisymmetric"
    ellipse.a = 0.3
    ellipse.b = 0.2

    [[axes]]
    param = "ellipse.period"
    linspace = [0.3, 0.5, 4]

    [[axes]]
    param = "ellipse.lag"
    linspace = ["0.5pi", "1.5pi", 6]
""")
N = 24
METRIC_NAMES = ("cot", "cot_mech", "distance", "speed", "lateral", "energy_elec", "energy_mech",
                "power", "height", "tilt_max", "time_upright", "fell", "diverged", "failed")


def load(text=SPEC_TEXT):
    from gaitjax.registry import REGISTRY
    from gaitjax.sweep.spec import parse_spec

    return parse_spec(text, REGISTRY, path="faults.toml")


def metrics_of(path):
    with h5py.File(path, "r") as f:
        return {m: f[m][()] for m in METRIC_NAMES}, f["done"][()].astype(bool)


def assert_same(a_path, b_path):
    a, da = metrics_of(a_path)
    b, db = metrics_of(b_path)
    assert da.all() and db.all()
    for m in METRIC_NAMES:
        np.testing.assert_array_equal(a[m], b[m], err_msg=m)  # bit-identical, NaN == NaN


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("faults")
    p = d / "faults.toml"
    p.write_text(SPEC_TEXT)
    return p


@pytest.fixture(scope="module")
def reference(spec_file, evaluator):
    """The sweep run straight through, in process (chunks of BATCH)."""
    from gaitjax.runner import run_sweep

    out = spec_file.parent / "reference.h5"
    rep = run_sweep(load(), str(out), chunk=BATCH, progress=False)
    assert rep.complete and rep.computed == N and rep.evaluated == N
    assert rep.nan == 0 and rep.splits == 0
    return out


def test_reference_records_chunk_devices_and_memory(reference):
    with h5py.File(reference, "r") as f:
        a = f.attrs
        assert (int(a["chunk"]), int(a["chunk_per_device"]), int(a["n_devices"])) == (BATCH, BATCH, 1)
        assert a["chunk_limit"] == "--chunk" and a["device_kind"] == "cpu"
        assert 1_000 < int(a["bytes_per_rollout"]) < 10_000_000
        assert "run: chunks of 8 = 8/device x 1 x cpu" in a["history"]
        failed = f["failed"][()]
    assert 0 < (failed == 0).sum()  # some gaits walk: the float comparisons mean something


# ---- SIGKILL at several points, resumed: same numbers, only the chunk in flight recomputed ---


def _cli(spec_file, out, cache, kill=None, timeout=240, deterministic=False):
    env = dict(os.environ, GAITJAX_CACHE=str(cache), PYTHONUNBUFFERED="1")
    env.pop("XLA_FLAGS", None)
    env.pop("GAITJAX_TEST_KILL", None)
    env.pop("GAITJAX_DETERMINISTIC", None)
    if kill:
        env["GAITJAX_TEST_KILL"] = kill
    if deterministic:  # XLA's deterministic ops (gaitjax --deterministic): CPU numbers unchanged
        env["GAITJAX_DETERMINISTIC"] = "1"
    r = subprocess.run([sys.executable, "-m", "gaitjax.cli", "sweep", str(spec_file), "-o", str(out),
                        "--chunk", str(BATCH), "-v"], capture_output=True, text=True, env=env,
                       timeout=timeout, cwd=REPO)
    evaluated = []
    for line in r.stderr.splitlines():
        if ": evaluating rollouts " in line:
            a, b = line.split("evaluating rollouts ")[1].split(" ")[0].split("..")
            evaluated.append((int(a), int(b) + 1))
    return r, evaluated


def test_sigkill_at_several_points_then_resume_is_bit_identical(spec_file, reference, tmp_path):
    out, cache = tmp_path / "killed.h5", tmp_path / "xla-cache"
    runs = []
    # 1: killed right after chunk 1 is written and marked done
    r, ev = _cli(spec_file, out, cache, "KILL@written:1")
    assert r.returncode == -signal.SIGKILL, r.stderr
    runs.append(ev)
    _, done = metrics_of(out)
    assert done.sum() == BATCH
    # 2: killed inside the write of its first chunk: metrics flushed, not yet marked done
    r, ev = _cli(spec_file, out, cache, "KILL@torn:1")
    assert r.returncode == -signal.SIGKILL, r.stderr
    runs.append(ev)
    m, done = metrics_of(out)
    assert done.sum() == BATCH
    torn = np.isfinite(m["height"].reshape(-1))[BATCH:2 * BATCH]
    assert torn.all()  # the torn chunk's numbers are there, but not counted as done
    # 3: killed while its first chunk is being computed
    r, ev = _cli(spec_file, out, cache, "KILL@evaluating:1")
    assert r.returncode == -signal.SIGKILL, r.stderr
    runs.append(ev)
    assert metrics_of(out)[1].sum() == BATCH
    # 4: resumed to the end, with XLA's deterministic ops (they leave a CPU's numbers as they are)
    r, ev = _cli(spec_file, out, cache, deterministic=True)
    assert r.returncode == 0, r.stderr
    runs.append(ev)
    assert f"computed {N - BATCH} rollouts in 2 chunk(s) of {BATCH}" in r.stderr
    assert_same(out, reference)
    with h5py.File(out, "r") as f:
        assert int(f.attrs["deterministic"]) == 1 and "deterministic XLA ops" in f.attrs["history"]
    with h5py.File(reference, "r") as f:
        assert int(f.attrs["deterministic"]) == 0

    # What each run evaluated: everything missing once, plus only the chunk each kill hit.
    assert runs == [[(0, 8)], [(8, 16)], [(8, 16)], [(8, 16), (16, 24)]]
    counts = np.zeros(N, int)
    for run in runs:
        for a, b in run:
            counts[a:b] += 1
    lost = 2 * BATCH  # the chunks in flight at kills 2 and 3
    assert counts.sum() == N + lost and counts.max() == 3
    with h5py.File(out, "r") as f:
        hist = f.attrs["history"].splitlines()
    assert sum("resumed" in h for h in hist) == 3 and hist[-1].endswith("complete")


# ---- SIGTERM / SIGINT: stop after the chunk in flight, say how far, resume ------------------


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_after_the_chunk_in_flight_and_resumes(spec_file, reference, tmp_path,
                                                           capsys, sig):
    from gaitjax.runner import run_sweep

    out = str(tmp_path / "signalled.h5")

    def signal_during_first(done, total):
        if done == 1:
            os.kill(os.getpid(), sig)

    handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    rep = run_sweep(load(), out, chunk=BATCH, progress=False, on_chunk=signal_during_first)
    assert rep.interrupted and rep.computed == BATCH and rep.done == BATCH
    assert f"{signal.Signals(sig).name} received, stopping after the chunk in flight" in \
        capsys.readouterr().err
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers
    rep = run_sweep(load(), out, chunk=BATCH, progress=False)
    assert rep.done_before == BATCH and rep.computed == N - BATCH and rep.complete
    assert_same(out, reference)


def test_cli_reports_how_far_an_interrupted_sweep_got(spec_file, tmp_path, capsys, monkeypatch,
                                                     evaluator):
    from gaitjax.cli import EXIT_INTERRUPTED, main

    out = tmp_path / "term.h5"
    monkeypatch.setenv("GAITJAX_TEST_KILL", "TERM@evaluating:2")  # arrives mid-chunk 2
    rc = main(["sweep", str(spec_file), "-o", str(out), "--chunk", str(BATCH), "-q"])
    err = capsys.readouterr().err
    assert rc == EXIT_INTERRUPTED
    assert "SIGTERM received, stopping after the chunk in flight" in err
    assert (f"interrupted after {2 * BATCH}/{N} rollouts (67 %); run the same command again to "
            f"compute the remaining {BATCH}") in err
    assert metrics_of(out)[1].sum() == 2 * BATCH  # the chunk in flight was finished and kept


# ---- out of memory: split and retried, never a crash --------------------------------------


def _oom():
    import jax

    return jax.errors.JaxRuntimeError(
        "RESOURCE_EXHAUSTED: Out of memory while trying to allocate 12884901888 bytes.")


def test_out_of_memory_chunk_is_split_and_retried(spec_file, reference, tmp_path, monkeypatch,
                                                 capsys, evaluator):
    from gaitjax.batch import BatchEvaluator
    from gaitjax import runner as run_mod

    real = BatchEvaluator.evaluate_chunk
    calls = []

    def evaluate(self, rows, idx, per_device):
        calls.append(per_device)
        if per_device > BATCH:  # injected before anything is compiled at that size
            raise _oom()
        return real(self, rows, idx, per_device)

    monkeypatch.setattr(BatchEvaluator, "evaluate_chunk", evaluate)
    out = tmp_path / "oom.h5"
    rep = run_mod.run_sweep(load(), str(out), chunk=2 * BATCH, progress=False)
    assert rep.complete and rep.splits == 1 and rep.chunk == BATCH
    assert rep.evaluated == 2 * BATCH + N  # the failed attempt, then the grid once
    assert calls == [2 * BATCH, BATCH, BATCH, BATCH]
    assert "out of memory (RESOURCE_EXHAUSTED" in capsys.readouterr().err
    assert_same(out, reference)  # the halved chunks line up with the reference's
    with h5py.File(out, "r") as f:
        assert int(f.attrs["chunk_per_device"]) == BATCH and f.attrs["chunk_limit"] == "split"


def test_out_of_memory_at_one_rollout_per_device_is_a_clear_error(spec_file, tmp_path,
                                                                  monkeypatch, evaluator):
    from gaitjax.batch import BatchEvaluator
    from gaitjax.errors import UserError
    from gaitjax import runner as run_mod

    def evaluate(self, rows, idx, per_device):
        raise _oom()

    monkeypatch.setattr(BatchEvaluator, "evaluate_chunk", evaluate)
    out = tmp_path / "oom1.h5"
    with pytest.raises(UserError, match="out of memory even at one rollout per device"):
        run_mod.run_sweep(load(), str(out), chunk=2, progress=False)
    assert metrics_of(out)[1].sum() == 0  # the file stays, valid and resumable


def test_other_runtime_errors_are_not_taken_for_out_of_memory():
    import jax

    from gaitjax.sweep.memory import ChunkTooLarge, is_oom

    assert is_oom(_oom()) and is_oom(ChunkTooLarge("x")) and is_oom(MemoryError())
    assert is_oom(jax.errors.JaxRuntimeError("INTERNAL: Failed to allocate: out of memory"))
    assert not is_oom(jax.errors.JaxRuntimeError("INVALID_ARGUMENT: bad shape"))
    assert not is_oom(RuntimeError("RESOURCE_EXHAUSTED"))  # not from XLA
    assert not is_oom(ValueError("Out of memory"))


def test_chunk_choice_from_free_memory_and_footprint():
    from gaitjax.sweep.memory import ChunkTooLarge, Footprint, balanced, choose

    assert balanced(24, 1, 64) == 24 and balanced(8192, 1, 5000) == 4096
    assert balanced(100, 4, 64) == 25 and balanced(1000, 4, 64) == 63  # 4 chunks of 4 x 63
    measured = []

    def measure(b):  # 1 MiB fixed + 30 KiB per rollout
        measured.append(b)
        return Footprint(b, (1 << 20) + 30_720 * b)

    c = choose(8192, 1, 32768, None, measure)
    assert (c.per_device, c.limit, c.compiles) == (8192, "grid", 1)
    measured.clear()
    budget = 100 << 20  # 100 MiB: 3379 rollouts fit
    c = choose(8192, 1, 32768, budget, measure)
    assert c.limit == "memory" and c.footprint.total_bytes <= budget
    assert c.per_device == balanced(8192, 1, c.per_device)  # balanced: no wasteful last chunk
    assert 2048 <= c.per_device <= 3379 and c.compiles == len(measured) <= 3
    c = choose(10 ** 6, 2, 32768, None, measure)
    assert (c.per_device, c.limit) == (31250, "cap")  # 16 chunks of 2 x 31250
    with pytest.raises(ChunkTooLarge, match="one rollout per device needs"):
        choose(100, 1, 64, 1 << 19, measure)


def test_free_memory_from_device_memory_stats():
    from gaitjax.sweep.memory import SAFETY, free_bytes

    class Dev:
        platform = "gpu"

        def __init__(self, limit, used):
            self.stats = {"bytes_limit": limit, "bytes_in_use": used}

        def memory_stats(self):
            return self.stats

    assert free_bytes([Dev(1000, 100), Dev(1000, 400)]) == int(600 * SAFETY)
    d = Dev(0, 0)
    d.stats = None
    assert free_bytes([d]) is None


# ---- a NaN rollout: flagged, the sweep goes on ----------------------------------------------


def test_nan_rollout_is_flagged_and_the_sweep_goes_on(spec_file, reference, tmp_path, monkeypatch,
                                                     evaluator):
    from gaitjax.batch import BatchEvaluator
    from gaitjax import runner as run_mod

    real = BatchEvaluator.evaluate_chunk
    seen = []

    def evaluate(self, rows, idx, per_device):
        res = {k: np.array(v) for k, v in real(self, rows, idx, per_device).items()}
        seen.append(int(idx[0]))
        if idx[0] == BATCH:  # chunk 2: one rollout's physics blew up into NaN
            for m in ("cot", "distance", "energy_elec", "height"):
                res[m][3] = np.nan
        return res

    monkeypatch.setattr(BatchEvaluator, "evaluate_chunk", evaluate)
    out = tmp_path / "nan.h5"
    rep = run_mod.run_sweep(load(), str(out), chunk=BATCH, progress=False)
    assert rep.complete and rep.nan == 1 and seen == [0, BATCH, 2 * BATCH]
    m, done = metrics_of(out)
    ref, _ = metrics_of(reference)
    assert done.all()
    flat = {k: v.reshape(-1) for k, v in m.items()}
    i = BATCH + 3
    assert flat["failed"][i] == 1 and flat["diverged"][i] == 1
    assert flat["cot"][i] == np.inf and flat["distance"][i] == 0.0
    for k, v in flat.items():
        assert not np.isnan(v).any(), k
        others = np.arange(N) != i
        np.testing.assert_array_equal(v[others], ref[k].reshape(-1)[others], err_msg=k)
    assert rep.failed == int((ref["failed"] == 1).sum()) + (ref["failed"].reshape(-1)[i] == 0)


# ---- corrupt, truncated, damaged, edited: refused, naming the file, nothing overwritten -----


@pytest.fixture(scope="module")
def partial(spec_file, evaluator):
    """A sweep stopped after its first chunk."""
    from gaitjax.runner import run_sweep

    out = spec_file.parent / "partial.h5"

    def stop(done, total):
        raise KeyboardInterrupt

    rep = run_sweep(load(), str(out), chunk=BATCH, progress=False, on_chunk=stop)
    assert rep.interrupted and rep.done == BATCH
    return out


def _sweep_cli(capsys, *args):
    from gaitjax.cli import main

    rc = main(["sweep", *map(str, args), "-q"])
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    return rc, err


def _no_compute(monkeypatch):
    import gaitjax.registry

    def boom(*a, **k):
        raise AssertionError("an evaluator was requested: compute would have been spent")

    monkeypatch.setattr(gaitjax.registry, "get_evaluator", boom)


@pytest.mark.parametrize("damage", ["truncated", "garbage", "done-without-metrics"])
def test_corrupt_or_truncated_file_is_refused_and_left_untouched(spec_file, partial, tmp_path,
                                                                capsys, monkeypatch, damage):
    bad = tmp_path / f"{damage}.h5"
    data = partial.read_bytes()
    if damage == "truncated":
        bad.write_bytes(data[: len(data) // 2])
        needle = "not a readable HDF5 file (truncated file"
    elif damage == "garbage":
        rng = np.random.default_rng(0)
        bad.write_bytes(data[:512] + rng.bytes(len(data) - 512))  # superblock intact
        needle = "damaged HDF5 file ("
    else:
        bad.write_bytes(data)
        with h5py.File(bad, "r+") as f:
            f["done"][3, 5] = 1  # marked done, but its metrics were never written
        needle = "damaged results file (1 rollouts marked done have no 'fell' value)"
    before = bad.read_bytes()
    _no_compute(monkeypatch)
    rc, err = _sweep_cli(capsys, spec_file, "-o", bad, "--chunk", BATCH)
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith(f"gaitjax: error: {bad}: ") and needle in err[0], err[0]
    assert bad.read_bytes() == before


def test_spec_edited_between_runs_is_refused_naming_the_keys(spec_file, partial, tmp_path, capsys,
                                                            monkeypatch):
    edited = tmp_path / "edited.toml"
    edited.write_text(SPEC_TEXT.replace("seed = 11", "seed = 12")
                      .replace("ellipse.b = 0.2", "ellipse.b = 0.25"))
    before = partial.read_bytes()
    _no_compute(monkeypatch)
    rc, err = _sweep_cli(capsys, edited, "-o", partial, "--chunk", BATCH)
    assert rc == 2 and len(err) == 1, err
    assert f"{partial}: holds results of a different spec (differs in: fixed.ellipse.b, seed)" in err[0]
    assert partial.read_bytes() == before


def test_finished_file_is_left_alone(spec_file, reference, capsys, monkeypatch):
    before, mtime = reference.read_bytes(), reference.stat().st_mtime_ns
    _no_compute(monkeypatch)
    from gaitjax.cli import main

    assert main(["sweep", str(spec_file), "-o", str(reference), "-q"]) == 0
    assert "already complete (24 rollouts); nothing to do" in capsys.readouterr().err
    assert reference.read_bytes() == before and reference.stat().st_mtime_ns == mtime


# ---- a full disk or an unwritable path: a clear error before any compute --------------------


def test_disk_too_small_is_refused_before_any_compute(spec_file, tmp_path, capsys, monkeypatch):
    import shutil

    from gaitjax.store import sweep as store_mod

    real = shutil.disk_usage

    def nearly_full(path):
        u = real(path)
        return type(u)(u.total, u.total - 4096, 4096)

    monkeypatch.setattr(store_mod.shutil, "disk_usage", nearly_full)
    _no_compute(monkeypatch)
    out = tmp_path / "full.h5"
    rc, err = _sweep_cli(capsys, spec_file, "-o", out)
    assert rc == 2 and len(err) == 1
    assert err[0].startswith(f"gaitjax: error: {out}: not enough disk space in {tmp_path}: "
                             "the results file needs about 0.1 MiB, 0.0 MiB free"), err[0]
    assert list(tmp_path.iterdir()) == []


def test_write_failure_at_creation_is_refused_before_any_compute(spec_file, tmp_path):
    """A real failed write (the file-size limit: EFBIG, as a full disk gives ENOSPC), in a
    subprocess that never gets as far as compiling."""
    out = tmp_path / "capped.h5"
    code = textwrap.dedent(f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (16384, 16384))
        import gaitjax.registry
        def boom(*a, **k):
            raise SystemExit("compute was spent")
        gaitjax.registry.get_evaluator = boom
        from gaitjax.cli import main
        sys.exit(main(["sweep", {str(spec_file)!r}, "-o", {str(out)!r}, "-q"]))
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, GAITJAX_CACHE="off"))
    assert r.returncode == 2, r.stderr
    assert f"gaitjax: error: {out}: cannot create results file in {tmp_path} (file too large)" in r.stderr
    assert list(tmp_path.iterdir()) == []  # no half-made file, no temporary left behind


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_unwritable_output_path_is_refused_before_any_compute(spec_file, capsys, monkeypatch):
    _no_compute(monkeypatch)
    rc, err = _sweep_cli(capsys, spec_file, "-o", "/proc/self/x.h5")
    # refused by the output check (the directory is not writable), or else at creation
    assert rc == 2 and len(err) == 1, err
    assert err[0] in ("gaitjax: error: /proc/self/x.h5: directory /proc/self is not writable",
                      "gaitjax: error: /proc/self/x.h5: cannot create results file in "
                      "/proc/self (" + err[0].split("(", 1)[-1]), err[0]


def test_disk_full_mid_sweep_keeps_what_is_done_and_resumes(spec_file, reference, tmp_path,
                                                            capsys, monkeypatch, evaluator):
    from gaitjax.cli import main

    real = h5py.Dataset.__setitem__
    done_writes = []

    def setitem(self, key, value):  # the disk fills up once chunk 1 is written and marked done
        if self.name == "/done":
            done_writes.append(key)
        elif self.name == "/cot" and done_writes:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", setitem)
    out = tmp_path / "enospc.h5"
    rc = main(["sweep", str(spec_file), "-o", str(out), "--chunk", str(BATCH), "-q"])
    err = capsys.readouterr().err
    assert rc == 2
    assert (f"gaitjax: error: {out}: cannot write results (No space left on device); the {BATCH} "
            "rollouts marked done are kept, rerun the same command to compute the rest") in err
    monkeypatch.setattr(h5py.Dataset, "__setitem__", real)
    assert metrics_of(out)[1].sum() == BATCH
    assert main(["sweep", str(spec_file), "-o", str(out), "--chunk", str(BATCH), "-q"]) == 0
    assert_same(out, reference)


def test_deterministic_switch_adds_its_xla_flag_once(monkeypatch):
    from gaitjax import runtime

    monkeypatch.setenv("XLA_FLAGS", "--xla_force_host_platform_device_count=2 --xla_gpu_deterministic_ops=false")
    monkeypatch.setenv("GAITJAX_DETERMINISTIC", "")  # restored (absent) after the test
    monkeypatch.setattr(runtime, "_LATE", False)
    monkeypatch.setattr(runtime, "_backend_started", lambda: False)
    assert not runtime.deterministic_requested() and not runtime.is_deterministic()
    runtime.enable_deterministic()
    runtime.enable_deterministic()
    flags = os.environ["XLA_FLAGS"].split()
    # the other flags kept, the contrary setting replaced, the flag once, subprocesses told
    assert flags == ["--xla_force_host_platform_device_count=2", runtime.DETERMINISTIC_FLAG]
    assert runtime.is_deterministic() and runtime.deterministic_requested()


def test_deterministic_switch_after_jax_started_is_not_claimed(monkeypatch):
    from gaitjax import runtime

    monkeypatch.setenv("XLA_FLAGS", "")
    monkeypatch.setenv("GAITJAX_DETERMINISTIC", "")  # restored (absent) after the test
    monkeypatch.setattr(runtime, "_LATE", False)
    monkeypatch.setattr(runtime, "_backend_started", lambda: True)
    with pytest.warns(RuntimeWarning, match="new processes only"):
        runtime.enable_deterministic()
    # the flag is there for subprocesses, but this process's results are not called deterministic
    assert runtime.DETERMINISTIC_FLAG in os.environ["XLA_FLAGS"] and not runtime.is_deterministic()
