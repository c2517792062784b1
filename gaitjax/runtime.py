"""Process set-up shared by the ``gaitjax`` command and the study drivers: quiet JAX logs and
XLA's persistent compilation cache. (The offscreen OpenGL platform is chosen at ``import
gaitjax``, before mujoco is first imported, and so is :func:`quiet_mjx_import`.)"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: the module whose import prints "Failed to import warp: ..." where the optional NVIDIA Warp
#: backend of MJX is not installed (a print to stdout, not a warning or a log record)
_WARP_MODULE = "mujoco.mjx.warp"
#: the lines of that module's import that are dropped: the failed optional imports
_WARP_LINES = ("Failed to import warp", "Failed to import mujoco_warp")


class _QuietWarpImport:
    """A meta path finder for :data:`_WARP_MODULE` alone: its module runs as usual, with stdout
    caught while it does; the "Failed to import warp" lines go to the ``gaitjax`` logger (debug
    level), anything else it prints is printed as it would have been."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != _WARP_MODULE:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(fullname, path, target)
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module):
            import contextlib
            import io
            import logging

            out = io.StringIO()
            try:
                with contextlib.redirect_stdout(out):
                    run(module)
            finally:
                kept = []
                for line in out.getvalue().splitlines(keepends=True):
                    if line.startswith(_WARP_LINES):
                        logging.getLogger("gaitjax").debug("mujoco.mjx: %s", line.rstrip())
                    else:
                        kept.append(line)
                if kept:
                    sys.stdout.write("".join(kept))

        loader.exec_module = exec_module
        return spec


def quiet_mjx_import() -> None:
    """Drop the "Failed to import warp" / "mujoco_warp" lines that ``from mujoco import mjx``
    prints to stdout where the optional Warp backend is not installed (harmless: MJX's JAX
    implementation, which gaitjax uses, needs no Warp). Costs nothing until mjx is imported;
    done at ``import gaitjax``; a no-op once the module is imported."""
    if _WARP_MODULE in sys.modules or any(isinstance(f, _QuietWarpImport) for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _QuietWarpImport())


def quiet_jax_logs() -> None:
    """Silence JAX's backend-discovery warnings (and TensorFlow-style C++ logs below errors)."""
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    import logging

    logging.getLogger("jax._src.xla_bridge").setLevel(logging.ERROR)


#: values of ``GAITJAX_CACHE`` that turn the compile cache (and the stored rollout rates) off
CACHE_OFF = ("", "0", "off", "none")


def compile_cache_dir() -> Path | None:
    """XLA's persistent compilation cache: ``GAITJAX_CACHE``, default ~/.cache/gaitjax/xla;
    None where ``GAITJAX_CACHE`` turns it off (``off``, ``0``, ``none`` or empty)."""
    cache = os.environ.get("GAITJAX_CACHE", str(Path.home() / ".cache" / "gaitjax" / "xla"))
    if cache.strip().lower() in CACHE_OFF:
        return None
    return Path(cache).expanduser()


def user_cache_dir() -> Path | None:
    """gaitjax's own cache folder, next to the compile cache (its parent: ~/.cache/gaitjax by
    default): the measured rollout rates live there. None where the cache is turned off."""
    xla = compile_cache_dir()
    return None if xla is None else xla.parent


def enable_compile_cache() -> None:
    """Persist XLA compilations across processes (``GAITJAX_CACHE``, default ~/.cache/gaitjax)."""
    cache = compile_cache_dir()
    if cache is None:
        return
    try:
        import jax

        os.makedirs(cache, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", str(cache))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    except Exception:  # noqa: BLE001 - the cache is an optimisation only
        pass


#: The XLA flag that makes GPU programs bit-reproducible run to run (deterministic scatter and
#: reductions, no non-deterministic algorithm chosen by autotuning). Measured on one H100
#: (benchmarks/RESULTS.md, "GPU runs are not bit-reproducible without it"): without it two
#: straight runs of the same sweep differ (7 % of the failed flags flipped at 4096 rollouts).
DETERMINISTIC_FLAG = "--xla_gpu_deterministic_ops=true"
#: values of ``GAITJAX_DETERMINISTIC`` that ask for it
_ON = ("1", "true", "yes", "on")


def deterministic_requested() -> bool:
    """Whether ``GAITJAX_DETERMINISTIC`` asks for bit-reproducible GPU programs."""
    return os.environ.get("GAITJAX_DETERMINISTIC", "").strip().lower() in _ON


#: set where the flag was added after JAX had started its backend (then it does not apply)
_LATE = False


def _backend_started() -> bool:
    """Whether JAX has started its backends in this process (XLA_FLAGS are read then)."""
    if "jax" not in sys.modules:
        return False
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except Exception:  # noqa: BLE001 - a JAX without it: assume not started
        return False


def is_deterministic() -> bool:
    """Whether this process's XLA programs are built with :data:`DETERMINISTIC_FLAG` (not if
    it was added after JAX had started its backend)."""
    return DETERMINISTIC_FLAG in os.environ.get("XLA_FLAGS", "").split() and not _LATE


def enable_deterministic() -> None:
    """Build XLA programs with :data:`DETERMINISTIC_FLAG` (added to ``XLA_FLAGS`` once, and
    ``GAITJAX_DETERMINISTIC=1`` set so that subprocesses do the same). It must run before JAX
    starts its backend (the command and the study drivers do it first); on a CPU it changes
    nothing, CPU programs are reproducible already."""
    global _LATE
    flags = os.environ.get("XLA_FLAGS", "").split()
    if DETERMINISTIC_FLAG not in flags:
        if _backend_started():
            # too late for this process (a notebook that ran JAX first): say so, and do not
            # record its results as deterministic; subprocesses still get the flag
            import warnings

            warnings.warn("gaitjax: deterministic XLA ops asked for after JAX started its backend; "
                          "they apply to new processes only (set GAITJAX_DETERMINISTIC=1 before "
                          "starting Python)", RuntimeWarning, stacklevel=2)
            _LATE = True
        name = DETERMINISTIC_FLAG.split("=")[0]  # its other settings replaced
        flags = [f for f in flags if not f.startswith(name)]
        os.environ["XLA_FLAGS"] = " ".join(flags + [DETERMINISTIC_FLAG])
    os.environ["GAITJAX_DETERMINISTIC"] = "1"


def setup(*, compile_cache: bool = True) -> None:
    """What a process that runs rollouts does first: quiet logs, bit-reproducible GPU programs
    where ``GAITJAX_DETERMINISTIC`` asks, and (by default) the cache."""
    quiet_jax_logs()
    if deterministic_requested():
        enable_deterministic()
    if compile_cache:
        enable_compile_cache()


__all__ = ["CACHE_OFF", "DETERMINISTIC_FLAG", "compile_cache_dir", "deterministic_requested",
           "enable_compile_cache", "enable_deterministic", "is_deterministic", "user_cache_dir", "quiet_jax_logs", "quiet_mjx_import", "setup"]
