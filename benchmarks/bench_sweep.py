"""Throughput of gaitjax sweeps on whatever JAX backend is present, in one process.

Four measurements, each printed as one JSON line when it completes and collected in ``--out``:

  e2e      the CLI (``python3 -m gaitjax.cli sweep SPEC --plot ... --quiet``) as a subprocess, wall
           time from process start to exit (imports, compile, run, HDF5 and PNG written), with
           ``GAITJAX_CACHE=off``. It runs FIRST, before this process initialises its own JAX backend,
           so that it gets the accelerator's memory to itself (JAX preallocates 75 % of a GPU).
  cengine  MuJoCo's C engine, ``mujoco.rollout.rollout`` on ``--nthread`` threads, replaying
           open-loop the torques that gaitjax applied in a few recorded closed-loop rollouts
           (Evaluator.record), tiled to ``--cpu-batch`` rollouts, same initial states.
  gaitjax  the full Evaluator rollout (ellipse trot gait + PID servo + on-line metrics) of the
           Minitaur, jit(vmap(Evaluator.run)), at each batch of ``--batches``.
  bare     the same mjx.Model stepped by a bare jit(vmap(lax.scan(mjx.step))) with a fixed ctrl,
           nothing carried but mjx.Data, same standing pose and initial velocities, same batches.

For gaitjax and bare: trace+lower, compile, first run, median of ``--reps`` timed runs, physics
steps/s = B * n_steps / median, XLA memory_analysis() and the device's memory_stats(). A batch
that runs out of memory stops that kind from growing further; ``--deadline`` (unix time) or
``--budget`` (s) keep any measurement from starting when it would not finish in time.

    python3 benchmarks/bench_sweep.py --out /tmp/bench_out/bench.json
    python3 benchmarks/bench_sweep.py --table /tmp/bench_out/bench.json   # table of a saved run
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import math
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/model_variants.py
T_START = time.time()

# The benchmarked gait: a trot (antisymmetric, fore-leg lag pi), period 0.33 s, others default.
TROT = {"ellipse.period": 0.33, "ellipse.symmetry": 1.0, "ellipse.lag": math.pi}
PERIOD_SPREAD = 0.01  #: relative spread of the period across a batch (+-0.5 %)


# ---------------------------------------------------------------------------------------------
# output helpers
# ---------------------------------------------------------------------------------------------
class Recorder:
    """Collects measurement records, prints each as a JSON line and rewrites --out each time."""

    def __init__(self, path: str | None, header: dict):
        self.path = path
        self.doc = {"header": header, "results": []}
        self._write()

    def add(self, rec: dict) -> dict:
        rec = {k: v for k, v in rec.items() if v is not None}
        self.doc["results"].append(rec)
        print(json.dumps(rec, default=_json_default), flush=True)
        self._write()
        return rec

    def _write(self):
        if not self.path:
            return
        tmp = self.path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(self.doc, f, indent=1, default=_json_default)
        os.replace(tmp, self.path)


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return repr(o)


def log(msg: str):
    print(f"# [{time.time() - T_START:6.1f}s] {msg}", flush=True)


def is_oom(e: BaseException) -> bool:
    s = f"{type(e).__name__} {e}"
    return any(k in s for k in ("RESOURCE_EXHAUSTED", "Out of memory", "out of memory", "OOM",
                                "Failed to allocate", "MemoryError"))


def err_str(e: BaseException, n: int = 600) -> str:
    s = f"{type(e).__name__}: {e}"
    return s if len(s) <= n else s[:n] + " ..."


def _run_quiet(cmd, timeout=20) -> str | None:
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=REPO)
        return r.stdout.strip() if r.returncode == 0 else None
    except Exception:  # noqa: BLE001 - optional information only
        return None


def host_info() -> dict:
    """Versions, host, GPU (nvidia-smi) and git commit; initialises no JAX backend."""
    from importlib import metadata

    info = {"python": sys.version.split()[0], "platform": platform.platform(),
            "cpu_count": os.cpu_count(), "argv": sys.argv[1:]}
    for name in ("jax", "jaxlib", "jax-cuda13-plugin", "jax-cuda12-plugin", "mujoco", "mujoco-mjx",
                 "numpy", "scipy", "h5py", "h5netcdf", "etils", "trimesh"):
        try:
            info[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    smi = _run_quiet(["nvidia-smi", "--query-gpu=name,memory.total,driver_version,clocks.max.sm",
                      "--format=csv,noheader"])
    if smi:
        info["nvidia_smi"] = smi.splitlines()
    commit = _run_quiet(["git", "rev-parse", "HEAD"]) or os.environ.get("GIT_COMMIT")
    info["git_commit"] = commit or "unknown"
    dirty = _run_quiet(["git", "status", "--porcelain", "--untracked-files=no"])
    if dirty is not None:
        info["git_dirty_files"] = len([ln for ln in dirty.splitlines() if ln.strip()])
    for k in ("XLA_FLAGS", "XLA_PYTHON_CLIENT_PREALLOCATE", "XLA_PYTHON_CLIENT_MEM_FRACTION",
              "JAX_PLATFORMS", "CUDA_VISIBLE_DEVICES"):
        if os.environ.get(k):
            info[k] = os.environ[k]
    return info


def jax_info() -> dict:
    import jax

    d = jax.devices()[0]
    info = {"jax_backend": jax.default_backend(), "device_kind": d.device_kind,
            "n_devices": len(jax.devices()), "jax_version": jax.__version__}
    try:
        import jaxlib

        info["jaxlib_version"] = jaxlib.__version__
    except Exception:  # noqa: BLE001
        pass
    ms = mem_stats()
    if ms.get("bytes_limit"):
        info["device_bytes_limit"] = ms["bytes_limit"]
    return info


def mem_stats() -> dict:
    try:
        import jax

        s = jax.devices()[0].memory_stats() or {}
        return {k: int(s[k]) for k in ("bytes_in_use", "peak_bytes_in_use", "bytes_limit") if k in s}
    except Exception:  # noqa: BLE001 - not every backend has it
        return {}


class Budget:
    """Deadline bookkeeping: does a measurement that needs ``need`` seconds still fit?"""

    def __init__(self, deadline: float):
        self.deadline = deadline

    def left(self) -> float:
        return self.deadline - time.time()

    def fits(self, need: float) -> bool:
        return time.time() + need <= self.deadline


# ---------------------------------------------------------------------------------------------
# (d) end to end: the CLI as a subprocess
# ---------------------------------------------------------------------------------------------
def measure_e2e(args, rec: Recorder, budget: Budget, cache: str = "off", label: str = ""):
    """One CLI sweep as a subprocess; ``cache`` is its GAITJAX_CACHE (``off``: every compile from
    scratch; a folder: XLA's persistent cache there, cold when empty, warm when filled)."""
    spec_path = Path(args.e2e_spec)
    if not spec_path.is_absolute():
        spec_path = (REPO / spec_path) if (REPO / spec_path).exists() else spec_path.resolve()
    r = {"kind": "e2e", "method": "gaitjax CLI sweep (subprocess, end to end)" + (f", {label}" if label else ""),
         "spec": str(args.e2e_spec), "cache": cache}
    try:
        from gaitjax.registry import REGISTRY
        from gaitjax.robots import get_robot
        from gaitjax.sweep.spec import load_spec

        spec = load_spec(str(spec_path), REGISTRY)
        dt = float(get_robot(spec.robot).mj_model.opt.timestep)
        n_steps = max(1, int(round(spec.duration / dt)))
        r.update(batch=int(spec.size), grid=list(spec.shape), n_steps=n_steps, duration_s=spec.duration)
    except Exception as e:  # noqa: BLE001
        r["error"] = "cannot read spec: " + err_str(e)
        return rec.add(r)
    timeout = min(args.e2e_timeout, budget.left() - 5)
    if timeout < 20:
        r["skipped"] = f"deadline: {budget.left():.0f}s left"
        return rec.add(r)
    out_dir = Path(args.out_dir)
    h5 = out_dir / f"{spec_path.stem}.h5"
    png = out_dir / f"{spec_path.stem}.png"
    for p in (h5, png):  # the CLI resumes a file of the same spec: start from nothing
        if p.exists():
            p.unlink()
    env = dict(os.environ, GAITJAX_CACHE=cache, PYTHONUNBUFFERED="1")
    pp = env.get("PYTHONPATH", "")
    if str(REPO) not in pp.split(os.pathsep):
        env["PYTHONPATH"] = os.pathsep.join([p for p in (pp, str(REPO)) if p])
    cmd = [sys.executable, "-m", "gaitjax.cli", "sweep", str(spec_path), "-o", str(h5), "--plot", str(png),
           "--quiet"]
    r["cmd"] = " ".join(cmd)
    log(f"e2e: {r['cmd']} (timeout {timeout:.0f}s)")
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=timeout)
        wall = time.perf_counter() - t0
        r["returncode"] = p.returncode
        lines = [ln for ln in (p.stdout + p.stderr).splitlines() if "warp" not in ln.lower()]
        for ln in lines[-15:]:
            print("#   | " + ln, flush=True)
        m = re.search(r"computed (\d+) rollouts .* in ([0-9.]+) s \(compile", p.stderr)
        if m:
            r["cli_compile_and_run_s"] = float(m.group(2))
        m = re.search(r"\(compile ([0-9.]+) s,", p.stderr)
        if m:
            r["cli_compile_s"] = float(m.group(1))
        m = re.search(r"chunk\(s\) of (\d+) \((\d+)/device x (\d+) (\S+), ([^;,]+)(?:, ([0-9.]+ \S+)/rollout)?;",
                      p.stderr)
        if m:
            r["cli_chunk"], r["cli_chunk_limit"] = int(m.group(1)), m.group(5)
            r["cli_bytes_per_rollout"] = m.group(6)
        r["wall_s"] = wall
        if p.returncode == 0:
            r["steps_per_s"] = r["batch"] * r["n_steps"] / wall
            r["rollouts_per_s"] = r["batch"] / wall
        else:
            r["error"] = f"exit status {p.returncode}: " + " | ".join(lines[-3:])[:600]
    except subprocess.TimeoutExpired:
        r["wall_s"] = time.perf_counter() - t0
        r["error"] = f"timeout after {timeout:.0f}s"
    r["h5"] = str(h5) if h5.exists() else None
    r["png"] = str(png) if png.exists() else None
    if h5.exists():
        r["h5_bytes"] = h5.stat().st_size
    return rec.add(r)


# ---------------------------------------------------------------------------------------------
# the JAX side: gaitjax Evaluator and the bare MJX baseline
# ---------------------------------------------------------------------------------------------
class Setup:
    """The Evaluator, its model and the functions and inputs of both JAX measurements."""

    def __init__(self, args):
        import jax
        import jax.numpy as jnp

        from gaitjax import rollout as R

        self.jax, self.jnp, self.R = jax, jnp, R
        self.variant = None
        if args.variant:
            # one lever of the speed issue: the robot with a variant of its model
            # (benchmarks/model_variants.py), before any Evaluator or C-engine copy is made
            import model_variants as mv

            from gaitjax.gaits import get_gait
            from gaitjax.robots import get_robot

            self.variant = mv.parse(args.variant)
            robot = mv.apply(get_robot(args.robot), self.variant)
            self.ev = R.Evaluator(robot, get_gait("ellipse", robot), float(args.duration), float(args.settle))
        elif args.solver_iterations or args.ls_iterations:
            # where the time goes: the same model with fewer constraint-solver iterations (the
            # robot's MjModel is changed in place, before any Evaluator or C-engine copy is made)
            from gaitjax.gaits import get_gait
            from gaitjax.robots import get_robot

            robot = get_robot(args.robot)
            m = robot.mj_model
            if args.solver_iterations:
                m.opt.iterations = int(args.solver_iterations)
            if args.ls_iterations:
                m.opt.ls_iterations = int(args.ls_iterations)
            self.ev = R.Evaluator(robot, get_gait("ellipse", robot), float(args.duration), float(args.settle))
        else:
            from gaitjax.registry import get_evaluator

            self.ev = get_evaluator(args.robot, "ellipse", float(args.duration), float(args.settle))
        m = self.ev.robot.mj_model
        self.solver = {"iterations": int(m.opt.iterations), "ls_iterations": int(m.opt.ls_iterations),
                       "solver": int(m.opt.solver), "timestep": float(m.opt.timestep)}
        import model_variants as mv

        self.constraint_rows = mv.constraint_rows(m)
        self.bare_ctrl = args.bare_ctrl
        self.replay_ctrl = None  # (n_steps, nu) recorded torques of one gaitjax rollout
        self.n_steps = self.ev.n_steps
        self.dtype = self.ev.dtype
        self.seed = args.seed
        ev = self.ev
        self.gaitjax_fn = jax.jit(jax.vmap(functools.partial(ev.run, record=False)))
        self.hold_ctrl = np.zeros(ev.robot.nu, np.float32)  # replaced by the recorded mean torque
        self.hold_ctrl_source = "zero"
        self.record_s = None

    # ---- inputs -----------------------------------------------------------------------------
    def flat_params(self, B: int) -> dict:
        frac = np.arange(B, dtype=np.float64) / max(B - 1, 1) - 0.5
        flat = dict(TROT)
        flat["ellipse.period"] = (TROT["ellipse.period"] * (1.0 + PERIOD_SPREAD * frac)).astype(np.float32)
        return flat

    def keys(self, B: int):
        return self.R.rollout_keys(self.seed, np.arange(B))

    def gaitjax_inputs(self, B: int):
        return (self.ev.full_params(self.flat_params(B), B), self.keys(B))

    def init_qvel(self, keys):
        """The initial velocities of Evaluator.run, from the same keys (B, nv)."""
        jax, jnp, ev = self.jax, self.jnp, self.ev

        def one(key):
            k_init, _ = jax.random.split(key)
            return jnp.zeros_like(ev.d0.qvel).at[:6].set(
                self.R.INIT_NOISE * jax.random.normal(k_init, (6,), self.dtype))

        return jax.jit(jax.vmap(one))(keys)

    # ---- the bare baseline ------------------------------------------------------------------
    def bare_fn(self):
        from mujoco import mjx

        jax, ev = self.jax, self.ev
        mx, d0, qpos0 = ev.mx, ev.d0, ev.qpos0

        # every rollout steps through the same control sequence (bare_inputs): nothing but
        # mjx.Data is carried
        def bare(qvel0, ctrl_seq):
            d = d0.replace(qpos=qpos0, qvel=qvel0)

            def body(d, u):
                return mjx.step(mx, d.replace(ctrl=u)), None

            d, _ = jax.lax.scan(body, d, ctrl_seq)
            return d.qpos

        return jax.jit(jax.vmap(bare, in_axes=(0, None)))

    def bare_inputs(self, B: int):
        """Initial velocities (B, nv) and the control sequence (n_steps, nu): open loop, the
        torques one recorded gaitjax trot applied (``replay``: the bare scan meets much the same
        contacts as the gait for a while), or their mean held (``mean``)."""
        jnp = self.jnp
        qvel = self.init_qvel(self.keys(B))
        if self.bare_ctrl == "replay" and self.replay_ctrl is not None:
            seq = self.replay_ctrl
        else:
            seq = np.broadcast_to(self.hold_ctrl, (self.n_steps, self.ev.robot.nu))
        return (qvel, jnp.asarray(seq, self.dtype))


def summarize_gaitjax(out) -> dict:
    o = {k: np.asarray(v) for k, v in out.items()}
    s = {}
    if "failed" in o:
        s["frac_failed"] = float(np.mean(o["failed"] == 1))
    if "diverged" in o:
        s["frac_diverged"] = float(np.mean(o["diverged"] == 1))
    if "speed" in o:
        s["speed_mean"] = float(np.nanmean(o["speed"]))
    if "cot" in o:
        c = o["cot"][np.isfinite(o["cot"])]
        s["cot_median_finite"] = float(np.median(c)) if c.size else None
    return s


def summarize_qpos(qpos, fall_height) -> dict:
    q = np.asarray(qpos)
    up = 1 - 2 * (q[:, 4] ** 2 + q[:, 5] ** 2)
    return {"final_z_mean": float(np.nanmean(q[:, 2])),
            "frac_upright": float(np.mean((up > 0.5) & (q[:, 2] > fall_height))),
            "nan_rollouts": int(np.sum(~np.isfinite(q).all(axis=1)))}


class KindState:
    """Per-kind deadline estimates and the stop flag set by an out-of-memory error."""

    def __init__(self, name: str, compile_guess: float):
        self.name = name
        self.est_compile = compile_guess
        self.est_run_per_rollout = None  # seconds per rollout at the last measured batch
        self.stopped = None  # reason no larger batch is tried

    def run_est(self, B):
        return 0.5 if self.est_run_per_rollout is None else self.est_run_per_rollout * B

    def min_need(self, B):
        """Seconds for compile, first run and one timed run at batch B (estimate)."""
        return self.est_compile + 2 * self.run_est(B) + 5.0


def measure_jax(kind: str, method: str, B: int, fn, make_inputs, args, rec: Recorder, budget: Budget,
                st: KindState, n_steps: int, summarize, extra_info=None):
    """trace+lower, compile, first run and timed runs of ``fn`` at batch B."""
    import jax

    r = {"kind": kind, "method": method, "batch": B, "n_steps": n_steps}
    if st.stopped:
        r["skipped"] = st.stopped
        return rec.add(r)
    run = st.run_est(B)
    base = st.est_compile + run + 5.0  # compile + first run + slack
    reps = args.reps

    def timed(k):  # expected time of k timed runs, given the --max-timed-s cap
        return min(k * run, args.max_timed_s + run)

    while reps > 1 and not budget.fits(base + timed(reps)):
        reps -= 1
    if not budget.fits(base + timed(reps)):
        r["skipped"] = f"deadline: need ~{base + run:.0f}s, {budget.left():.0f}s left"
        st.stopped = "deadline (a smaller batch did not fit)"
        return rec.add(r)
    if reps < args.reps:
        r["reps_reduced_for_deadline"] = True
    inputs = out = compiled = None
    try:
        inputs = make_inputs(B)
        jax.block_until_ready(inputs)
        t0 = time.perf_counter()
        lowered = fn.lower(*inputs)
        t1 = time.perf_counter()
        compiled = lowered.compile()
        t2 = time.perf_counter()
        r["trace_lower_s"], r["compile_s"] = t1 - t0, t2 - t1
        st.est_compile = (t2 - t0) * 1.2
        try:
            ma = compiled.memory_analysis()
            r["xla_temp_bytes"] = int(ma.temp_size_in_bytes)
            r["xla_arg_bytes"] = int(ma.argument_size_in_bytes)
            r["xla_out_bytes"] = int(ma.output_size_in_bytes)
            r["xla_bytes_per_rollout"] = (r["xla_temp_bytes"] + r["xla_arg_bytes"] + r["xla_out_bytes"]) / B
        except Exception as e:  # noqa: BLE001
            r["memory_analysis_error"] = err_str(e, 200)
        t3 = time.perf_counter()
        out = jax.block_until_ready(compiled(*inputs))
        r["first_run_s"] = time.perf_counter() - t3
        st.est_run_per_rollout = r["first_run_s"] / B
        times = []
        for _ in range(reps):
            t = time.perf_counter()
            out = jax.block_until_ready(compiled(*inputs))
            times.append(time.perf_counter() - t)
            if sum(times) >= args.max_timed_s:  # long runs: fewer repetitions suffice
                break
            if not budget.fits(times[-1] + 2):  # the next repetition would pass the deadline
                break
        r["times_s"] = times
        r["median_s"] = float(np.median(times))
        st.est_run_per_rollout = max(times) / B
        r["steps_per_s"] = B * n_steps / r["median_s"]
        r["rollouts_per_s"] = B / r["median_s"]
        try:
            r.update(summarize(out))
        except Exception as e:  # noqa: BLE001
            r["summary_error"] = err_str(e, 200)
    except Exception as e:  # noqa: BLE001
        r["error"] = err_str(e)
        if is_oom(e):
            r["oom"] = True
            st.stopped = f"out of memory at batch {B}"
            log(f"{kind}: out of memory at batch {B}; no larger batch of this kind")
        else:
            import traceback

            traceback.print_exc()
    if kind == "bare":
        r["bare_ctrl"] = extra_info() if callable(extra_info) else extra_info
    mem = mem_stats()
    if mem:
        r["device_mem"] = mem  # peak_bytes_in_use is the process-wide peak so far
    del inputs, out, compiled
    gc.collect()
    return rec.add(r)


# ---------------------------------------------------------------------------------------------
# (c) the C engine: open-loop replay of recorded gaitjax torques
# ---------------------------------------------------------------------------------------------
def record_torques(S: Setup, args, rec: Recorder, budget: Budget):
    """Evaluator.record of a few rollouts: (n_rec, n_steps, nu) torques, final qpos, qvel0."""
    n = args.n_record
    r = {"kind": "record", "method": "Evaluator.record (torques for the C engine and the bare ctrl)",
         "batch": n, "n_steps": S.n_steps}
    if not budget.fits(90):
        r["skipped"] = f"deadline: {budget.left():.0f}s left"
        rec.add(r)
        return None
    try:
        keys = S.keys(n)
        t0 = time.perf_counter()
        metrics, traj = S.ev.record(S.flat_params(n), keys)
        r["compile_and_run_s"] = S.record_s = time.perf_counter() - t0
        # what the actuators got (the polar Minitaur's generalized forces; the five-bar's torques)
        torque = np.asarray(traj.get("ctrl", traj["torque"]), np.float64)
        r["torque_abs_mean"] = float(np.mean(np.abs(torque)))
        r.update(summarize_gaitjax(metrics))
        S.hold_ctrl = torque.mean(axis=(0, 1)).astype(np.float32)
        S.hold_ctrl_source = "mean torque of the recorded gaitjax rollouts"
        if S.bare_ctrl == "replay":
            S.replay_ctrl = torque[0].astype(np.float32)
            S.hold_ctrl_source = "open-loop replay of one recorded gaitjax trot's torques"
        r["bare_hold_ctrl"] = [round(float(v), 5) for v in S.hold_ctrl]
        qvel0 = np.asarray(S.init_qvel(keys), np.float64)
        rec.add(r)
        return {"torque": torque, "qpos_final": np.asarray(traj["qpos"][:, -1], np.float64), "qvel0": qvel0}
    except Exception as e:  # noqa: BLE001
        import traceback

        traceback.print_exc()
        r["error"] = err_str(e)
        rec.add(r)
        return None


def measure_cengine(S: Setup, recd, args, rec: Recorder, budget: Budget):
    import mujoco
    from mujoco import rollout

    nb, nth = args.cpu_batch, args.nthread
    r = {"kind": "cengine", "method": f"mujoco.rollout, {nth} threads (open-loop replay)",
         "batch": nb, "n_steps": S.n_steps, "nthread": nth}
    if recd is None:
        r["skipped"] = "no recorded torques"
        return rec.add(r)
    if not budget.fits(30):
        r["skipped"] = f"deadline: {budget.left():.0f}s left"
        return rec.add(r)
    try:
        m = S.ev.robot.mj_model
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        nstate = mujoco.mj_stateSize(m, spec)
        n_rec = recd["torque"].shape[0]
        d = mujoco.MjData(m)
        qpos0 = np.asarray(S.ev.robot.stand_qpos(), np.float64)
        base_states = np.zeros((n_rec, nstate))
        for i in range(n_rec):
            mujoco.mj_resetData(m, d)
            d.qpos[:] = qpos0
            d.qvel[:] = recd["qvel0"][i]
            mujoco.mj_getState(m, d, base_states[i], spec)
        idx = np.arange(nb) % n_rec
        state0 = np.ascontiguousarray(base_states[idx])
        control = np.ascontiguousarray(recd["torque"][idx])  # (nb, n_steps, nu)
        n = S.n_steps
        r.update(nstate=int(nstate), n_recorded=int(n_rec))
        datas = [mujoco.MjData(m) for _ in range(nth)]
        state_out = np.empty((nb, n, nstate))
        t0 = time.perf_counter()
        w = min(nb, max(nth, 2 * nth))
        rollout.rollout(m, datas, state0[:w], control[:w], nstep=n)  # warm-up
        warm = time.perf_counter() - t0
        est = warm * nb / w
        reps = args.reps
        while reps > 1 and not budget.fits(est * reps + 5):
            reps -= 1
        if not budget.fits(est * reps + 5):
            r["skipped"] = f"deadline: need ~{est:.0f}s, {budget.left():.0f}s left"
            return rec.add(r)
        times = []
        for _ in range(reps):
            t = time.perf_counter()
            rollout.rollout(m, datas, state0, control, nstep=n, state=state_out)
            times.append(time.perf_counter() - t)
        r["times_s"] = times
        r["median_s"] = float(np.median(times))
        r["steps_per_s"] = nb * n / r["median_s"]
        r["rollouts_per_s"] = nb / r["median_s"]
        # final qpos of the replays, read through mj_setState (layout-independent)
        fin = np.zeros((nb, m.nq))
        for i in range(nb):
            mujoco.mj_setState(m, d, state_out[i, -1], spec)
            fin[i] = d.qpos
        r.update(summarize_qpos(fin, S.ev.robot.fall_height))
        # open-loop C (float64) against the closed-loop MJX (float32) rollout it replays
        dpos = np.abs(fin[:n_rec, :3] - recd["qpos_final"][:, :3])
        r["base_pos_absdiff_vs_mjx_max_m"] = float(np.nanmax(dpos))
        r["base_pos_absdiff_vs_mjx_median_m"] = float(np.nanmedian(dpos))
        r["reps_used"] = reps
    except Exception as e:  # noqa: BLE001
        import traceback

        traceback.print_exc()
        r["error"] = err_str(e)
    return rec.add(r)


# ---------------------------------------------------------------------------------------------
# table
# ---------------------------------------------------------------------------------------------
def _fmt_rate(x):
    if x is None:
        return "-"
    return f"{x / 1e6:.3f} M" if x >= 1e5 else f"{x / 1e3:.2f} k"


def _fmt_bytes(x):
    if x is None:
        return "-"
    for unit, div in (("MiB", 2**20), ("KiB", 2**10)):
        if x >= div:
            return f"{x / div:.1f} {unit}"
    return f"{x:.0f} B"


def table(doc: dict) -> str:
    res = doc.get("results", [])
    bare = {r["batch"]: r for r in res if r.get("kind") == "bare" and "median_s" in r}
    rows = ["| method | batch | steps/s | median s | compile s | mem/rollout (XLA) | peak dev mem | overhead vs bare | note |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in res:
        kind = r.get("kind")
        if kind == "record":
            continue
        note = r.get("skipped") or (("OOM: " if r.get("oom") else "") + r["error"][:80] if "error" in r else "")
        comp = "-"
        if "compile_s" in r:
            comp = f"{r['trace_lower_s']:.1f}+{r['compile_s']:.1f}"
        elif kind == "e2e" and "cli_compile_and_run_s" in r:
            note = (note + " " if note else "") + f"wall {r.get('wall_s', 0):.1f} s, CLI compile+run {r['cli_compile_and_run_s']:.1f} s" + (
                f" (compile {r['cli_compile_s']:.1f} s)" if "cli_compile_s" in r else "")
        elif kind == "e2e" and "wall_s" in r:
            note = (note + " " if note else "") + f"wall {r['wall_s']:.1f} s"
        over = "-"
        if kind == "gaitjax" and "median_s" in r and r.get("batch") in bare:
            over = f"{(r['median_s'] / bare[r['batch']]['median_s'] - 1) * 100:+.1f} %"
        if kind == "cengine" and "base_pos_absdiff_vs_mjx_max_m" in r:
            note = (note + " " if note else "") + f"C vs MJX final base pos: max diff {r['base_pos_absdiff_vs_mjx_max_m']:.2g} m"
        if kind == "gaitjax" and "frac_failed" in r:
            note = (note + " " if note else "") + f"failed {r['frac_failed']:.2f}"
        note = note.replace("|", "/").replace("\n", " ")
        peak = (r.get("device_mem") or {}).get("peak_bytes_in_use")
        med = f"{r['median_s']:.3f}" if "median_s" in r else (f"{r['wall_s']:.1f}" if "wall_s" in r else "-")
        rows.append(f"| {r.get('method', kind)} | {r.get('batch', '-')} | {_fmt_rate(r.get('steps_per_s'))} | {med} | "
                    f"{comp} | {_fmt_bytes(r.get('xla_bytes_per_rollout'))} | {_fmt_bytes(peak)} | {over} | {note} |")
    h = doc.get("header", {})
    head = [f"device: {h.get('device_kind', '?')} ({h.get('jax_backend', '?')}); "
            + "; ".join(h.get("nvidia_smi", []) or []),
            f"jax {h.get('jax', '?')}, jaxlib {h.get('jaxlib', '?')}, mujoco {h.get('mujoco', '?')}, "
            f"mujoco-mjx {h.get('mujoco-mjx', '?')}, numpy {h.get('numpy', '?')}, python {h.get('python', '?')}; "
            f"commit {h.get('git_commit', '?')}",
            f"horizon {h.get('duration_s', '?')} s = {h.get('n_steps', '?')} steps; trot period 0.33 s; "
            f"solver {h.get('solver', '?')}; variant {h.get('variant', 'base')}; "
            f"constraint rows {h.get('constraint_rows', '?')}; XLA_FLAGS {h.get('xla_flags', '') or '-'}; "
            f"bare ctrl: {h.get('bare_ctrl', 'mean')}; "
            "steps/s = batch * steps / median; compile = trace+lower + XLA compile; "
            "peak dev mem is the process-wide peak so far"]
    foot = []
    for kind in ("gaitjax", "bare"):
        done = [r["batch"] for r in res if r.get("kind") == kind and "median_s" in r]
        oom = [r["batch"] for r in res if r.get("kind") == kind and r.get("oom")]
        if done or oom:
            foot.append(f"{kind}: largest batch measured {max(done) if done else 'none'}; "
                        + (f"out of memory at {min(oom)}" if oom else "no out-of-memory error"))
    return "\n".join(head) + "\n\n" + "\n".join(rows) + ("\n\n" + "\n".join(foot) if foot else "")


def levers_table(docs: list[dict]) -> str:
    """One row per (variant, batch) of several runs' gaitjax measurements, against the first
    run's at the same batch (the baseline of a lever table: run it in the same call)."""
    rows = ["| variant | constraint rows | solver (iterations / ls) | batch | gaitjax steps/s | against the first "
            "| compile s | trot: failed, mean speed, median CoT |",
            "|---|---:|---|---:|---:|---:|---:|---|"]
    base = {}
    for i, doc in enumerate(docs):
        h = doc.get("header", {})
        sol = h.get("solver", {})
        rws = h.get("constraint_rows", {})
        var = h.get("variant", "base") + (f" [XLA_FLAGS {h['xla_flags']}]" if h.get("xla_flags") else "")
        for r in doc.get("results", []):
            if r.get("kind") != "gaitjax" or "steps_per_s" not in r:
                continue
            b = r["batch"]
            if i == 0:
                base.setdefault(b, r["steps_per_s"])
            ratio = f"{r['steps_per_s'] / base[b]:.3f}x" if b in base else "-"
            med = r.get("cot_median_finite")
            trot = (f"{100 * r.get('frac_failed', float('nan')):.1f} %, {r.get('speed_mean', float('nan')):.3f} m/s, "
                    + (f"{med:.2f}" if med is not None else "-"))
            sname = {0: "PGS", 1: "CG", 2: "Newton"}.get(sol.get("solver"), sol.get("solver", "?"))
            rows.append(f"| {var} | {rws.get('total', '?')} | {sname} "
                        f"({sol.get('iterations', '?')} / {sol.get('ls_iterations', '?')}) | {b} | "
                        f"{_fmt_rate(r['steps_per_s'])} | {ratio} | {r.get('trace_lower_s', 0):.1f}+"
                        f"{r.get('compile_s', 0):.1f} | {trot} |")
    return "\n".join(rows)


# ---------------------------------------------------------------------------------------------
def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="minitaur", help="minitaur (five-bar) or minitaur_polar")
    p.add_argument("--batches", default="1024,4096,16384,32768,65536")
    p.add_argument("--duration", type=float, default=2.0, help="simulated seconds per rollout")
    p.add_argument("--settle", type=float, default=0.5, help="start of the metrics window (s)")
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--max-timed-s", type=float, default=40.0,
                   help="stop repeating a JAX measurement once its timed runs add up to this (s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--solver-iterations", type=int, default=0,
                   help="override the model's constraint-solver iterations (0: the model's own)")
    p.add_argument("--ls-iterations", type=int, default=0,
                   help="override the model's line-search iterations (0: the model's own)")
    p.add_argument("--variant", default=None,
                   help="NAME:EDIT[;EDIT...], a variant of the robot's model (benchmarks/model_variants.py)")
    p.add_argument("--bare-ctrl", choices=("replay", "mean"), default="replay",
                   help="bare baseline's controls: open-loop replay of a recorded trot, or its mean torque held")
    p.add_argument("--nthread", type=int, default=16)
    p.add_argument("--cpu-batch", type=int, default=1024)
    p.add_argument("--n-record", type=int, default=8, help="recorded rollouts replayed by the C engine")
    p.add_argument("--e2e-spec", default="sweeps/minitaur_refined.toml")
    p.add_argument("--e2e-timeout", type=float, default=240.0)
    p.add_argument("--kinds", default="e2e,cengine,gaitjax,bare",
                   help="comma list of e2e, e2e-cache (the CLI with an empty, then a filled compile cache), "
                        "cengine, gaitjax, bare")
    p.add_argument("--deadline", type=float, default=None, help="unix time after which nothing new starts")
    p.add_argument("--budget", type=float, default=None, help="seconds from start (alternative to --deadline)")
    p.add_argument("--out", default="bench_sweep.json")
    p.add_argument("--out-dir", default=None, help="folder for the e2e .h5/.png (default: that of --out)")
    p.add_argument("--table", metavar="JSON", help="only print the table of a saved --out file")
    p.add_argument("--levers", metavar="JSON", nargs="+",
                   help="only print one table of several saved runs (variants), against the first")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.variant:  # its XLA flags must be set before JAX starts
        import model_variants as mv

        try:
            v = mv.parse(args.variant)
        except mv.VariantError as e:
            print(f"bench_sweep: error: {e}", file=sys.stderr)
            return 2
        flags = mv.xla_flags(v)
        if flags:
            os.environ["XLA_FLAGS"] = " ".join([os.environ.get("XLA_FLAGS", "")] + flags).strip()
    if args.table:
        print(table(json.load(open(args.table))))
        return 0
    if args.levers:
        print(levers_table([json.load(open(f)) for f in args.levers]))
        return 0
    deadline = float("inf")
    if args.deadline is not None:
        deadline = args.deadline
    if args.budget is not None:
        deadline = min(deadline, T_START + args.budget)
    budget = Budget(deadline)
    kinds = {k.strip() for k in args.kinds.split(",") if k.strip()}
    batches = [int(b) for b in args.batches.split(",") if b.strip()]
    out = os.path.abspath(args.out)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    args.out_dir = os.path.abspath(args.out_dir or os.path.dirname(out))
    os.makedirs(args.out_dir, exist_ok=True)

    header = host_info()
    header.update(robot=args.robot, batches=batches, reps=args.reps, duration_s=args.duration, settle_s=args.settle,
                  trot=TROT, period_spread=PERIOD_SPREAD, deadline=None if math.isinf(deadline) else deadline)
    rec = Recorder(out, header)
    print("# " + json.dumps({"header": header}), flush=True)

    # (d) first, before this process takes the accelerator
    if "e2e" in kinds:
        measure_e2e(args, rec, budget)
    if "e2e-cache" in kinds:  # the persistent compile cache: an empty folder, then the same again
        import tempfile

        cache = tempfile.mkdtemp(prefix="gaitjax-xla-")
        measure_e2e(args, rec, budget, cache, "compile cache empty (cold)")
        measure_e2e(args, rec, budget, cache, "compile cache filled by the run before (warm)")

    if not kinds & {"cengine", "gaitjax", "bare"}:
        header["total_wall_s"] = time.time() - T_START
        rec._write()
        print("\n" + table(rec.doc), flush=True)
        return 0
    import jax

    try:  # no persistent compilation cache: every compile is timed from scratch
        jax.config.update("jax_enable_compilation_cache", False)
    except Exception:  # noqa: BLE001
        pass
    header.update(jax_info())
    log(f"JAX {header.get('jax_version')} on {header.get('device_kind')} ({header.get('jax_backend')})")
    S = Setup(args)
    header.update(n_steps=S.n_steps, dt=S.ev.dt, solver=S.solver, bare_ctrl=args.bare_ctrl,
                  variant=S.variant.label if S.variant else "base", constraint_rows=S.constraint_rows,
                  xla_flags=os.environ.get("XLA_FLAGS", ""))
    rec._write()
    log(f"Evaluator ready: {S.n_steps} steps of {S.ev.dt:g} s; "
        + ("no deadline" if math.isinf(deadline) else f"{budget.left():.0f}s left"))

    # (c) recorded torques -> the C engine; their mean is also the bare baseline's fixed ctrl
    recd = None
    if kinds & {"cengine", "bare"}:
        recd = record_torques(S, args, rec, budget)
    if "cengine" in kinds:
        measure_cengine(S, recd, args, rec, budget)

    # (a), (b): interleaved per batch, so that each batch gets its overhead pair
    st_g, st_b = KindState("gaitjax", 60.0), KindState("bare", 45.0)
    t_rec = S.record_s  # compile+run of Evaluator.record: a better first guess of the compile times
    if t_rec:
        st_g.est_compile, st_b.est_compile = max(10.0, 1.3 * t_rec), max(8.0, 1.0 * t_rec)
    bare_fn = S.bare_fn() if "bare" in kinds else None
    fall_h = S.ev.robot.fall_height
    for B in batches:
        if {"gaitjax", "bare"} <= kinds and not (st_g.stopped or st_b.stopped):
            need = st_g.min_need(B) + st_b.min_need(B)
            if not budget.fits(need):  # keep the pairs: no gaitjax batch without its bare baseline
                why = f"deadline: the pair needs ~{need:.0f}s, {budget.left():.0f}s left"
                st_g.stopped = st_b.stopped = why
        if "gaitjax" in kinds:
            measure_jax("gaitjax", "gaitjax Evaluator (gait+servo+metrics)", B, S.gaitjax_fn, S.gaitjax_inputs,
                        args, rec, budget, st_g, S.n_steps, summarize_gaitjax)
        if "bare" in kinds:
            bare_name = ("bare MJX scan(mjx.step), open-loop replay" if S.replay_ctrl is not None
                         else "bare MJX scan(mjx.step), fixed ctrl")
            measure_jax("bare", bare_name, B, bare_fn, S.bare_inputs,
                        args, rec, budget, st_b, S.n_steps, lambda q: summarize_qpos(q, fall_h),
                        extra_info=lambda: S.hold_ctrl_source)

    header["total_wall_s"] = time.time() - T_START
    rec._write()
    print("\n" + table(rec.doc), flush=True)
    log(f"done; results in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
