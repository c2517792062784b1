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
    from gaitjax.rollout import get_evaluator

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
