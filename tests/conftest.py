"""Shared fixtures. MJX compiles are slow on a CPU, so every test that runs physics uses the
same compiled evaluator: one robot, one gait, one horizon, one batch size (BATCH)."""

import os

os.environ.setdefault("GAITJAX_CACHE", "off")
# before any test module imports mujoco: gaitjax chooses the offscreen OpenGL platform (EGL,
# OSMesa or none) at import, and mujoco reads it at its first import
import gaitjax  # noqa: E402,F401

import numpy as np
import pytest

#: the one horizon and batch size every physics test uses (one compile for the whole suite)
DURATION, SETTLE, BATCH = 2.0, 0.5, 8

TROT = {"ellipse.period": 0.33, "ellipse.symmetry": 1.0, "ellipse.lag": np.pi,
        "ellipse.a": 0.3, "ellipse.b": 0.2}


@pytest.fixture(scope="session")
def evaluator():
    from gaitjax.registry import get_evaluator

    return get_evaluator("minitaur", "ellipse", DURATION, SETTLE)


def batch_params(rows):
    """A list of BATCH dicts {name: value} -> flat arrays (B,), defaults filled by the evaluator."""
    assert len(rows) == BATCH
    names = sorted({k for r in rows for k in r})
    from gaitjax.robots import get_robot
    from gaitjax.gaits import get_gait
    from gaitjax.rollout import param_set

    r = get_robot("minitaur")
    defaults = param_set(r, get_gait("ellipse", r)).defaults()
    return {n: np.array([row.get(n, defaults[n]) for row in rows], dtype=np.float32) for n in names}


def assert_every_group_opens(path):
    """Every group of the file ``path`` (the root included) opens with plain
    ``xarray.open_dataset(path, group=..., engine="h5netcdf")``: every variable on named netCDF
    dimensions (dimension scales), none on the phony dimensions h5netcdf makes up otherwise.
    Returns the groups' names."""
    import h5py
    import xarray as xr

    groups = ["/"]
    with h5py.File(path, "r") as f:
        f.visit(lambda n: groups.append(n) if isinstance(f[n], h5py.Group) else None)
    for g in groups:
        with xr.open_dataset(path, group=None if g == "/" else g, engine="h5netcdf") as ds:
            phony = [d for d in ds.dims if str(d).startswith("phony_dim")]
            assert not phony, f"{path}: group {g} has variables without dimension scales"
    return groups
