"""XLA's persistent compilation cache, shared by the gaitjax command and the study scripts."""

from __future__ import annotations

import os
from pathlib import Path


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


__all__ = ["enable_compile_cache"]
