"""Shared fixtures. MJX compiles are slow on a CPU, so every test that runs physics uses the
same compiled evaluator: one robot, one gait, one horizon, one batch size (BATCH)."""

import os
import tempfile

# One XLA compilation cache for the whole test run, shared by both xdist workers, the CLI
# subprocesses and the notebook kernels (they inherit the environment): a program compiled by
# one test (the same robot, gait, horizon and batch) is loaded by the others instead of being
# compiled again. It lives in a folder of this run only, so no test reads a user's cache or an
# earlier run's, and the measured rollout rates the CLI stores next to it start empty. A
# GAITJAX_CACHE set by the caller (``off`` included) is kept.
#: the run's cache folder where this process made it (removed when the run ends), else None
_RUN_CACHE = None
if "GAITJAX_CACHE" not in os.environ:
    _RUN_CACHE = tempfile.mkdtemp(prefix="gaitjax-tests-")
    os.environ["GAITJAX_CACHE"] = os.path.join(_RUN_CACHE, "xla")
# before any test module imports mujoco: gaitjax chooses the offscreen OpenGL platform (EGL,
# OSMesa or none) at import, and mujoco reads it at its first import
import gaitjax  # noqa: E402,F401

import contextlib
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitjax.runtime import enable_compile_cache  # noqa: E402

enable_compile_cache()  # the in-process compiles too (the CLI turns it on for itself)

@contextlib.contextmanager
def benchmark_module(name: str):
    """``benchmarks/NAME.py`` imported as the module ``name`` (the scripts are no package),
    registered in ``sys.modules`` while in use (a dataclass resolves its annotations there)."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.modules.pop(name, None)


#: test files that take minutes (compiles of their own), run first: the xdist scheduler then
#: hands the many short files out last, and the two workers finish together (without this the
#: scheduler orders files by their number of tests, and a few long files of few tests end the run
#: on one worker). Measured on the 2-core CPU; a stale order only costs balance.
LONG_FILES = ("test_every_robot.py", "test_notebooks.py", "test_optimize.py", "test_sweep_faults.py",
              "test_replicates.py", "test_biped_rollout.py", "test_study_intervals.py",
              "test_first_contact.py", "test_byo_robot.py", "test_bad_inputs.py", "test_rise.py",
              "test_mjx_vs_c.py", "test_rhex_table1.py", "test_sharding.py")


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False  # keep the order below (pytest-xdist's --dist loadfile)


def pytest_unconfigure(config):
    # the process that made the run's cache folder removes it (the xdist workers inherit the
    # variable, so theirs is None); nothing of it outlives the run
    if _RUN_CACHE is not None:
        import shutil

        shutil.rmtree(_RUN_CACHE, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    def rank(item):
        name = item.path.name
        return LONG_FILES.index(name) if name in LONG_FILES else len(LONG_FILES)
    items.sort(key=rank)  # stable: the tests of a file keep their order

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
    ``xarray.open_dataset(path, group=...)`` and the whole file with ``xarray.open_datatree(path)``,
    no engine or other option given: every variable on named netCDF dimensions (dimension
    scales), none on the phony dimensions h5netcdf makes up otherwise, and every ``units``
    attribute a UDUNITS-2 unit. Returns the groups' names."""
    import h5py
    import xarray as xr

    groups = ["/"]
    with h5py.File(path, "r") as f:
        f.visit(lambda n: groups.append(n) if isinstance(f[n], h5py.Group) else None)
    for g in groups:
        with xr.open_dataset(path, group=None if g == "/" else g) as ds:
            phony = [d for d in ds.dims if str(d).startswith("phony_dim")]
            assert not phony, f"{path}: group {g} has variables without dimension scales"
            for name, v in ds.variables.items():
                if "units" in v.attrs:
                    assert_udunits(v.attrs["units"], f"{path}: {g}/{name}")
    with xr.open_datatree(path) as tree:
        assert {n.path.lstrip("/") or "/" for n in tree.subtree} == {g.lstrip("/") or "/" for g in groups}
    return groups


def assert_udunits(unit, what=""):
    """``unit`` is a unit string UDUNITS-2 knows (cf_units parses it and it is not "unknown")."""
    from cf_units import Unit

    try:
        u = Unit(str(unit))
    except ValueError as e:
        raise AssertionError(f"{what}: unit {unit!r} is not a UDUNITS-2 unit ({e})") from None
    assert not u.is_unknown() and not u.is_no_unit(), f"{what}: unit {unit!r} is unknown"
