"""What a sweep spec may name: robots, gaits, and the parameters of each combination."""

from __future__ import annotations

from gaitjax.gaits import GAITS, get_gait
from gaitjax.params import ParamSet
from gaitjax.robots import get_robot, robot_names


class Registry:
    """The registry the spec parser validates against (robots, gaits, their parameters)."""

    def robots(self) -> list[str]:
        """Registered robot names (shipped, then entry points); a spec may also name a
        robot description file (``*.toml``) instead."""
        return robot_names()

    def gaits(self) -> list[str]:
        return sorted(GAITS)

    def param_set(self, robot: str, gait: str) -> ParamSet:
        from gaitjax.rollout import param_set

        r = get_robot(robot)
        return param_set(r, get_gait(gait, r))


REGISTRY = Registry()
