"""The gait protocol's types, where the gait families import them from (:mod:`gaitjax.protocol`)."""

from gaitjax.protocol import Gait, Obs, Targets

__all__ = ["Gait", "Obs", "Targets"]
