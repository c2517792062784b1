"""Run a sweep: the whole grid as batched evaluations, written chunk by chunk to HDF5.

Chunks. The grid is evaluated in chunks of one fixed size (the last one padded with copies of its
last point), so one compiled function serves every chunk. The chunk is ``per_device x devices``:
its batch axis is split over all visible devices with a NamedSharding of a 1-D Mesh
(:mod:`gaitjax.sweep.shard`), one SPMD program on 1, 2 or 8 GPUs, or on several hosts under
``jax.distributed``. The per-device size is, in order of precedence: on a resume, the size
stored in the file by the run that started it (so a resumed sweep runs the very same compiled
shape; a ``--chunk`` or device count that differs is refused unless ``rechunk``, see
:func:`resume_chunk`); ``chunk`` (``--chunk``, rounded up to a multiple of the device count);
else chosen from the device's
free memory and the footprint XLA measures for the compiled chunk (:mod:`gaitjax.sweep.memory`),
at most a per-platform cap. A chunk that does not fit, by XLA's own memory analysis or by an
out-of-memory error when it runs, is halved (still padded to one shape) and retried; the smaller
size is stored for the rest of the sweep and for a resume. The chunks are evaluated by
:class:`gaitjax.batch.BatchEvaluator`, as optimisations and studies evaluate theirs.

Resume. Each finished chunk is written and flushed at once, with its "done" mask, so an
interrupted or killed sweep loses at most the chunk in flight; running the same command again
computes only what is missing. SIGINT and SIGTERM stop the sweep after the chunk in flight (a
second signal stops at once, still losing at most that chunk).

Replicates. With ``[replicates] n`` the rollouts are the grid cells times ``n``
(:func:`gaitjax.sweep.grid.run_params`): the replicates of a cell are consecutive rollouts,
batched in the same chunks as the grid, resumed and sharded the same way. The per-cell
reductions are written once the last rollout is (:meth:`SweepStore.finish`).

Determinism. Every rollout's PRNG key (and ``[randomize]`` draw) derives from the sweep seed
and its flat run index, never from the chunking, and a resumed sweep evaluates the same chunks
(same size, same boundaries) as an uninterrupted one, so on the same device kind and count (and
the same gaitjax, JAX and XLA versions) its metrics are bit-identical to a straight run's. XLA's
floating point does depend on the compiled batch shape: another chunk size or device count
gives results equal to round-off (amplified by the contact dynamics), not to the bit, which is
why a resume keeps the stored shape and refuses another one unless ``rechunk`` (``--rechunk``)
is given. After each run the measured rollout rate is stored (:mod:`gaitjax.rates`) for the
time estimates of later sweeps.

Test hook: ``GAITJAX_TEST_KILL="SIG@POINT:K[,...]"`` sends signal SIG (KILL, TERM or INT) to this
process at POINT of the K-th chunk of this run, where POINT is ``evaluating`` (the chunk's
computation is under way), ``torn`` (its metrics are flushed to the file but it is not yet marked
done) or ``written`` (it is written and marked done). The fault tests use it to kill a sweep at
precise points; it costs nothing when unset.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from gaitjax import rates
from gaitjax.batch import BatchEvaluator, OutOfMemory
from gaitjax.errors import UserError
from gaitjax.signals import StopFlag
from gaitjax.metrics import METRICS
from gaitjax.runtime import is_deterministic
from gaitjax.sweep import memory
from gaitjax.store import sweep as store_mod
from gaitjax.sweep.grid import run_keys, run_params
from gaitjax.sweep.shard import Placement, placement as make_placement
from gaitjax.sweep.spec import Spec, holds_results_of
from gaitjax.store.sweep import open_store

#: largest chunk per device, by backend (see gaitjax.sweep.memory.CAP_PER_DEVICE)
DEFAULT_CHUNK = memory.CAP_PER_DEVICE
#: environment variable of the test hook (module docstring)
TEST_KILL_ENV = "GAITJAX_TEST_KILL"


@dataclass
class SweepReport:
    """What a call of :func:`run_sweep` did.

    ``computed`` counts the rollouts written by this call; ``evaluated`` every rollout the device
    ran, padding and chunks lost to an out-of-memory retry included.
    """

    path: str
    total: int
    done_before: int
    computed: int
    chunk: int
    n_chunks: int
    interrupted: bool
    compile_and_run_s: float
    failed: int
    evaluated: int = 0
    chunk_per_device: int = 0
    n_devices: int = 1
    device: str = ""
    bytes_per_rollout: int = -1
    chunk_limit: str = ""
    splits: int = 0
    nan: int = 0
    compile_s: float = 0.0

    @property
    def complete(self) -> bool:
        return self.done_before + self.computed == self.total

    @property
    def done(self) -> int:
        return self.done_before + self.computed


def default_chunk(n: int) -> int:
    """The largest single-device chunk for ``n`` rollouts on the default backend."""
    import jax

    return max(1, min(n, memory.cap_per_device(jax.default_backend())))


class _TestHooks:
    """The ``GAITJAX_TEST_KILL`` hook (module docstring); inert when the variable is unset."""

    POINTS = ("evaluating", "torn", "written")

    def __init__(self, text: str | None):
        self.plan: dict[tuple[str, int], int] = {}
        self.chunk = 0
        for item in filter(None, (t.strip() for t in (text or "").split(","))):
            try:
                sig, rest = item.split("@")
                point, k = rest.split(":")
                signum = getattr(signal, "SIG" + sig.upper())
                assert point in self.POINTS
                self.plan[(point, int(k))] = signum
            except (ValueError, AttributeError, AssertionError):
                raise UserError(f"{TEST_KILL_ENV}: bad entry {item!r} (SIG@POINT:K, POINT one of "
                                f"{', '.join(self.POINTS)})") from None

    def at(self, point: str) -> None:
        signum = self.plan.get((point, self.chunk))
        if signum is not None:
            print(f"gaitjax: test hook: {signal.Signals(signum).name} at {point} of chunk "
                  f"{self.chunk}", file=sys.stderr, flush=True)
            os.kill(os.getpid(), signum)


def _say(msg: str) -> None:
    print(f"gaitjax: {msg}", file=sys.stderr, flush=True)


def _open(spec: Spec, out: str, place: Placement, versions: dict, overwrite: bool, metrics=METRICS):
    """Open the store on process 0 and tell every process what is missing.

    Returns (store or None on other processes, missing flat indices, stored run info).
    """
    if not place.multi_process:
        st = open_store(out, spec, metrics, versions, overwrite=overwrite)
        return st, np.asarray(st.missing(), dtype=np.int64), st.run_info
    st, err, done, b, nd = None, None, np.zeros(spec.n_runs, np.int8), 0, 0
    if place.lead:
        try:
            st = open_store(out, spec, metrics, versions, overwrite=overwrite)
            done = st.done_mask().reshape(-1).astype(np.int8)
            b = int(st.run_info.get("chunk_per_device", 0) or 0)
            nd = int(st.run_info.get("n_devices", 0) or 0)
        except UserError as e:
            err = e
    h = np.frombuffer(spec.content_hash().encode(), np.uint8)
    head = place.broadcast(np.concatenate([[0 if err else 1, b, nd], h]).astype(np.int64))
    if err is not None:
        raise err
    if not head[0]:
        raise UserError(f"{out}: process 0 could not open the results file (see its error)")
    if not np.array_equal(head[3:], h):
        raise UserError(f"process {place.process_index}: this spec differs from process 0's; "
                        "every process must run the same sweep")
    done = place.broadcast(done)
    info = {"chunk_per_device": int(head[1]), "n_devices": int(head[2])} if head[1] else {}
    return st, np.flatnonzero(done == 0).astype(np.int64), info


def resume_chunk(out: str, stored: dict, done_before: int, chunk: int | None, n_dev: int,
                 n_runs: int, rechunk: bool) -> tuple[int, str] | None:
    """The chunk per device of a resumed sweep, and what chose it; None when ``out`` holds no
    finished rollout (nothing to be consistent with).

    A resume evaluates the stored chunk per device on the stored device count, whatever
    ``--chunk`` says, so that it computes what a straight run would have, to the bit. A
    ``chunk`` or device count that would change the compiled batch shape is refused, unless
    ``rechunk`` (then the run goes on with the new shape, as asked).
    """
    stored_b = int(stored.get("chunk_per_device", 0) or 0)
    stored_n = int(stored.get("n_devices", 0) or 0) or n_dev
    if not done_before or not stored_b:
        return None
    want = math.ceil(min(chunk, n_runs) / n_dev) if chunk is not None else stored_b
    if (want, n_dev) == (stored_b, stored_n):
        return want, "--chunk" if chunk is not None else "stored"
    if not rechunk:
        what = []
        if chunk is not None and want != stored_b:
            what.append(f"--chunk {chunk} ({want} per device)")
        if n_dev != stored_n:
            what.append(f"{n_dev} device(s)")
        raise UserError(
            f"{out}: was started in chunks of {stored_b} per device on {stored_n} device(s); "
            f"resuming it with {' on '.join(what)} would compute its remaining rollouts in "
            "another batch shape, whose values differ from the stored ones' in the last bits "
            "(XLA's round-off depends on the compiled shape; contacts amplify it): resume "
            f"without --chunk{f' on {stored_n} device(s)' if n_dev != stored_n else ''}, or "
            "pass --rechunk to accept that")
    return want, "--chunk" if chunk is not None else "stored"


def check_resume(spec: Spec, out: str, *, chunk: int | None, n_devices: int,
                 rechunk: bool = False, overwrite: bool = False) -> None:
    """Refuse (UserError), reading ``out`` only, a resume of ``out`` in another batch shape
    than it was started in (:func:`resume_chunk`); nothing to check for a new file."""
    if overwrite:
        return
    seen = store_mod.peek(out)
    if (seen is not None and holds_results_of(seen["spec_hash"], seen.get("content"), spec)
            and seen["done"] < seen["total"]):  # a complete file computes nothing
        resume_chunk(out, seen["run"], seen["done"], chunk, n_devices, spec.n_runs, rechunk)


def run_sweep(spec: Spec, out: str, *, chunk: int | None = None, overwrite: bool = False,
              progress: bool = True, versions: dict | None = None,
              on_chunk: Callable[[int, int], None] | None = None, verbose: bool = False,
              devices=None, rechunk: bool = False) -> SweepReport:
    """Evaluate every missing point of ``spec``'s grid and store it in ``out`` (HDF5).

    Args:
      spec: a validated sweep spec.
      out: results file; an existing file of the same spec is resumed (a complete one is left
        alone), one of another spec is refused unless ``overwrite``.
      chunk: rollouts per batched evaluation, rounded up to a multiple of the device count
        (default: the size stored in the file, else chosen from free device memory). On a
        resume the stored chunk per device is used; another one (or another device count)
        is refused unless ``rechunk``.
      progress: show a progress bar over chunks (on stderr).
      on_chunk: called with (chunks done, chunks total) after each chunk is written.
      verbose: one line per chunk on stderr (rollouts evaluated, time, progress).
      devices: devices to spread the batch over (default: ``jax.devices()``).
      rechunk: resume a file in another chunk size or on another device count than it was
        started with (its remaining rollouts then differ from a straight run's in the last
        bits); without it such a resume is refused.

    Raises:
      UserError: a bad output path, file or spec (before anything is compiled), a resume in
        another batch shape without ``rechunk``, or a write that fails (the rollouts marked
        done are kept).
    """
    from gaitjax.registry import get_evaluator, metrics_for
    from gaitjax.versions import versions as _versions

    if chunk is not None and chunk < 1:
        raise UserError(f"--chunk must be a positive integer, got {chunk}")
    hooks = _TestHooks(os.environ.get(TEST_KILL_ENV))
    place = make_placement(devices)
    # the robot's own rollout may add metrics (the biped's walk metrics): they are stored too
    metrics = metrics_for(spec.robot)
    if not place.multi_process:
        # refuse a resume in another batch shape before the file is opened for writing
        check_resume(spec, out, chunk=chunk, n_devices=place.n, rechunk=rechunk,
                     overwrite=overwrite)
    st, missing, stored = _open(spec, out, place, versions or _versions(), overwrite, metrics)
    n_dev = place.n
    try:
        done_before = spec.n_runs - len(missing)
        if len(missing) == 0:
            if st is not None:
                st.finish()
            return SweepReport(out, spec.n_runs, done_before, 0, 0, 0, False, 0.0,
                               _count_failed(st), n_devices=n_dev, device=place.kind)
        t0 = time.perf_counter()
        ev = get_evaluator(spec.robot, spec.gait, spec.duration, spec.settle)
        keys = run_keys(spec)
        budget = memory.free_bytes(place.local_devices)
        if place.multi_process:
            budget = place.min_over_processes(-1 if budget is None else budget)
            budget = None if budget < 0 else budget
        runner = BatchEvaluator(ev, place, budget, on_dispatch=lambda: hooks.at("evaluating"))
        rows = runner.rows(run_params(spec), keys)

        # The chunk depends on the grid (or what the file says), not on what is left: a resumed
        # sweep runs the same compiled shape with the same chunk boundaries.
        stored_b = int(stored.get("chunk_per_device", 0) or 0)
        resumed = resume_chunk(out, stored, done_before, chunk, n_dev, spec.n_runs, rechunk)
        if resumed is not None:
            b, limit = resumed
        elif chunk is not None:
            b, limit = math.ceil(min(chunk, spec.n_runs) / n_dev), "--chunk"
        elif stored_b:
            b, limit = stored_b, "stored"
        elif place.lead:
            try:
                cap = memory.cap_per_device(place.platform, len(place.local_devices))
                choice = memory.choose(spec.n_runs, n_dev, cap, budget, runner.footprint)
            except memory.ChunkTooLarge as e:
                raise UserError(f"{out}: the sweep does not fit the device memory: {e}") from None
            b, limit = choice.per_device, choice.limit
        else:
            b, limit = 0, "memory"
        if place.multi_process:
            b = int(place.broadcast(np.array([b], np.int64))[0])
        if (done_before and stored and place.lead
                and (stored.get("chunk_per_device") != b or stored.get("n_devices") != n_dev)):
            _say(f"note: {out} was computed with chunks of {stored.get('chunk_per_device')} per "
                 f"device on {stored.get('n_devices', '?')} device(s), this run uses {b} on "
                 f"{n_dev}: its results may differ from the earlier ones in the last bits")

        bar = None
        if progress and not verbose and place.lead:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(missing), unit="rollout", desc=spec.name, file=sys.stderr,
                       dynamic_ncols=True)
        computed = evaluated = n_chunks = splits = nan = 0
        interrupted, noted = False, False
        pos = 0

        def start(k, total_k, idx, size):
            hooks.chunk = k
            if verbose and place.lead:
                _say(f"chunk {k}/{total_k}: evaluating rollouts {idx[0]}..{idx[-1]} "
                     f"({len(idx)} + {size - len(idx)} padding)")

        def split(size, new_b, reason):
            nonlocal b, limit, noted, splits
            b, limit, noted = new_b, "split", False
            splits += 1
            if place.lead:
                _say(f"chunk of {size} rollouts out of memory ({reason}); split: "
                     f"retrying in chunks of {new_b * n_dev}")

        store_mod.between_flushes = lambda: hooks.at("torn")
        try:
            with StopFlag() as flag:
                for c in runner.chunks(rows, b, missing, on_start=start, on_split=split):
                    idx, res, bad = c.idx, c.metrics, c.nan
                    evaluated += c.evaluated
                    n_chunks += 1
                    nan += int(bad.sum())
                    if st is not None:
                        if not noted:
                            fp = runner.footprint(b)
                            st.note_run(_run_info(b, n_dev, place, fp, limit),
                                        event=_run_event(b, n_dev, place, fp, limit))
                            noted = True
                        st.write(idx, res)
                    pos += len(idx)
                    computed += len(idx)
                    hooks.at("written")
                    if bar is not None:
                        bar.update(len(idx))
                    if verbose and place.lead:
                        _say(f"chunk {c.number}/{c.total}: wrote {len(idx)} rollouts in "
                             f"{c.seconds:.2f} s ({int(res['failed'].sum())} "
                             f"failed{f', {int(bad.sum())} NaN' if bad.any() else ''}); "
                             f"{done_before + computed}/{spec.n_runs} done")
                    if on_chunk is not None:
                        on_chunk(c.number, c.total)
                    if place.any_process(flag.stop) and pos < len(missing):
                        interrupted = True
                        break
        except OutOfMemory as e:
            if e.multi_process:
                raise UserError(f"{out}: out of memory at {e.per_device} rollouts per device "
                                f"({e.reason}); rerun with a smaller --chunk") from None
            raise UserError(f"{out}: out of memory even at one rollout per "
                            f"device ({e.reason})") from None
        except KeyboardInterrupt:
            interrupted = True
        finally:
            store_mod.between_flushes = None
            if bar is not None:
                bar.close()
        elapsed = time.perf_counter() - t0
        if st is not None and done_before + computed == spec.n_runs:
            st.finish()
        if place.lead and computed:
            rates.record(spec.robot, place.describe(), rollouts=computed,
                         seconds=elapsed - runner.compile_s, duration=spec.duration,
                         chunk=b * n_dev, compile_s=runner.compile_s)
        fp = runner.compiled_sizes.get(b, (None, None))[1]
        return SweepReport(out, spec.n_runs, done_before, computed, b * n_dev, n_chunks,
                           interrupted, elapsed, _count_failed(st), evaluated=evaluated,
                           chunk_per_device=b, n_devices=n_dev, device=place.kind,
                           bytes_per_rollout=fp.bytes_per_rollout if fp else -1,
                           chunk_limit=limit, splits=splits, nan=nan,
                           compile_s=runner.compile_s)
    finally:
        if st is not None:
            st.close()


def _run_info(b: int, n_dev: int, place: Placement, fp, limit: str) -> dict:
    return {"chunk": b * n_dev, "chunk_per_device": b, "n_devices": n_dev,
            "device_kind": place.kind, "bytes_per_rollout": fp.bytes_per_rollout if fp else -1,
            "chunk_limit": limit, "deterministic": int(is_deterministic())}


def _run_event(b: int, n_dev: int, place: Placement, fp, limit: str) -> str:
    mem = f", {memory.fmt_bytes(fp.bytes_per_rollout)}/rollout" if fp else ""
    det = ", deterministic XLA ops" if is_deterministic() else ""
    return (f"run: chunks of {b * n_dev} = {b}/device x {place.describe()} ({limit}){mem}{det}")


def _count_failed(st) -> int:
    """Rollouts flagged failed in the file (-1 where it cannot be read: other processes)."""
    if st is None:
        return -1
    try:
        return int(np.sum(st.read("failed") == 1))
    except Exception:  # noqa: BLE001 - a count for the summary line only
        return -1
