"""The one place names become objects: robots, gaits, their parameters and their evaluators.

A spec, the command line and the studies name a robot (``"minitaur"``, a description file
``*.toml``, or a robot another package registers) and a gait (``"ellipse"``); this module looks
them up (:func:`gaitjax.robots.get_robot`, :func:`gaitjax.gaits.get_gait`) and builds what runs
them: the parameter set the spec parser validates against (:data:`REGISTRY`), the metrics a
rollout returns (:func:`metrics_for`) and the shared, compiled :func:`get_evaluator`.
"""

from __future__ import annotations

import functools

from gaitjax.gaits import GAITS, get_gait
from gaitjax.params import ParamSet
from gaitjax.robots import get_robot, robot_names
from gaitjax.rollout import Evaluator, metric_specs, param_set


class Registry:
    """The registry the spec parser validates against (robots, gaits, their parameters)."""

    def robots(self) -> list[str]:
        """Registered robot names (shipped, then entry points); a spec may also name a
        robot description file (``*.toml``) instead."""
        return robot_names()

    def gaits(self) -> list[str]:
        return sorted(GAITS)

    def param_set(self, robot: str, gait: str) -> ParamSet:
        r = get_robot(robot)
        return param_set(r, get_gait(gait, r))


REGISTRY = Registry()


def metrics_for(robot: str) -> tuple:
    """The metrics (``MetricSpec``) the rollout of the robot named ``robot`` returns."""
    return metric_specs(get_robot(robot))


@functools.lru_cache(maxsize=16)
def get_evaluator(robot: str, gait: str, duration: float, settle: float) -> Evaluator:
    """A shared :class:`~gaitjax.rollout.Evaluator` of the robot and gait named, so that one
    process compiles each configuration once."""
    r = get_robot(robot)
    return Evaluator(r, get_gait(gait, r), duration, settle)


__all__ = ["REGISTRY", "Registry", "get_evaluator", "metrics_for"]
