"""gaitjax: batched parameter sweeps and optimisation of legged-robot gaits on MuJoCo MJX.

``gaitjax.run("minitaur_cpu")`` runs a sweep spec (a path, or a shipped example's name) and
returns its results as an xarray Dataset (:func:`gaitjax.api.run`).
``gaitjax.rollout(robot, gait, params, key, n_steps=..., n_settle=...)`` is one pure rollout
(:func:`gaitjax.rollout.rollout`; the module is imported on first use, and calling it calls the
function); ``gaitjax.get_evaluator`` the batched, jitted evaluator of a robot and gait by name.
"""

import os as _os
import sys as _sys

# Offscreen rendering (gaitjax render) needs an OpenGL platform chosen before mujoco is first
# imported. Without a display: EGL (a GPU driver, or Mesa on a CPU) where libEGL loads, else
# OSMesa where libOSMesa loads, else rendering is switched off so that mujoco still imports (its
# EGL bindings fail at import on a machine without libEGL). MUJOCO_GL set by the user is respected.
def _choose_gl() -> str | None:
    if "MUJOCO_GL" in _os.environ or not _sys.platform.startswith("linux") or _os.environ.get("DISPLAY"):
        return _os.environ.get("MUJOCO_GL")
    import ctypes
    import ctypes.util

    choice = "disable"
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        path = ctypes.util.find_library(lib)
        try:
            if path:
                ctypes.CDLL(path)
                choice = backend
                break
        except OSError:
            continue
    _os.environ["MUJOCO_GL"] = choice
    return choice


_choose_gl()

# MJX prints "Failed to import warp: ..." on import where its optional Warp backend is missing
from gaitjax.runtime import quiet_mjx_import as _quiet_mjx_import  # noqa: E402

_quiet_mjx_import()


def _version() -> str:
    """The installed distribution's version (pyproject.toml is its one source), else that of
    the source tree's pyproject.toml, else "unknown"."""
    from importlib import metadata

    try:
        return metadata.version("gaitjax")
    except metadata.PackageNotFoundError:
        pass
    try:
        import tomllib
        from pathlib import Path

        doc = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
        if doc["project"]["name"] == "gaitjax":
            return str(doc["project"]["version"])
    except (OSError, KeyError, ValueError):
        pass
    return "unknown"


def __getattr__(name):  # PEP 562: the heavy JAX modules load on first use, not on import gaitjax
    import importlib

    if name == "__version__":
        return _version()
    if name == "run":
        return importlib.import_module("gaitjax.api").run
    if name in ("rollout", "robots", "gaits", "metrics", "registry", "viz", "optim"):
        return importlib.import_module(f"gaitjax.{name}")
    if name in ("Evaluator", "rollout_keys"):
        return getattr(importlib.import_module("gaitjax.rollout"), name)
    if name == "get_evaluator":
        return importlib.import_module("gaitjax.registry").get_evaluator
    raise AttributeError(f"module 'gaitjax' has no attribute {name!r}")
