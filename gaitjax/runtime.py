"""Process set-up shared by the ``gaitjax`` command and the study drivers: quiet JAX logs and
XLA's persistent compilation cache. (The offscreen OpenGL platform is chosen at ``import
gaitjax``, before mujoco is first imported.)"""

from __future__ import annotations

import os
from pathlib import Path


def quiet_jax_logs() -> None:
    """Silence JAX's backend-discovery warnings (and TensorFlow-style C++ logs below errors)."""
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    import logging

    logging.getLogger("jax._src.xla_bridge").setLevel(logging.ERROR)


def enable_compile_cache() -> None:
    """Persist XLA compilations across processes (``GAITJAX_CACHE``, default ~/.cache/gaitjax)."""
    cache = os.environ.get("GAITJAX_CACHE", str(Path.home() / ".cache" / "gaitjax" / "xla"))
    if cache.lower() in ("", "0", "off", "none"):
        return
    try:
        import jax

        os.makedirs(cache, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    except Exception:  # noqa: BLE001 - the cache is an optimisation only
        pass


def setup(*, compile_cache: bool = True) -> None:
    """What a process that runs rollouts does first: quiet logs and (by default) the cache."""
    quiet_jax_logs()
    if compile_cache:
        enable_compile_cache()


__all__ = ["enable_compile_cache", "quiet_jax_logs", "setup"]
