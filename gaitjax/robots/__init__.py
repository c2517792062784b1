"""Robot descriptions, by registry name, description file or package entry point.

``get_robot(name)`` finds, in this order:

1. a robot shipped with gaitjax (:data:`ROBOTS`);
2. a robot description file: a name ending in ``.toml`` is a path (relative to the working
   directory) to a TOML beside an MJCF, see :mod:`gaitjax.robots.description`; a path into a
   ``models/`` folder that is not there is the shipped file (``models/examples/quad3.toml``);
3. a robot another package registers under the entry point group ``gaitjax.robots``
   (:data:`ENTRY_POINT_GROUP`): the entry point names a :class:`Robot` or a zero-argument
   function that returns one, for robots that need hooks of their own::

       [project.entry-points."gaitjax.robots"]
       myquad = "myquad.robot:make_robot"

Each description file and each entry point is loaded once per process.
"""

import functools
from importlib import metadata
from pathlib import Path

from gaitjax.errors import UserError
from gaitjax.robots.base import ModelParam, MotorModel, Robot, model_path
from gaitjax.robots.biped import BIPED
from gaitjax.robots.minitaur import MINITAUR, MINITAUR_LEAN, MINITAUR_POLAR
from gaitjax.robots.rhex import RHEX, RHEX_V15
from gaitjax.robots.rise import RISE

ROBOTS: dict[str, Robot] = {r.name: r for r in (MINITAUR, MINITAUR_LEAN, MINITAUR_POLAR, RHEX, RHEX_V15, RISE, BIPED)}
#: the entry point group through which other packages register robots
ENTRY_POINT_GROUP = "gaitjax.robots"


def get_robot(name: str) -> Robot:
    """The robot registered as ``name``, described by the file ``name`` (``*.toml``), or
    registered by a package under :data:`ENTRY_POINT_GROUP`; a :class:`UserError` otherwise."""
    if name in ROBOTS:
        return ROBOTS[name]
    if name.endswith(".toml"):
        if not Path(name).is_file():  # models/examples/quad3.toml outside a source tree
            from gaitjax.shipped import shipped_model

            name = str(shipped_model(name) or name)
        return _described(str(Path(name).resolve()))
    eps = _entry_points()
    if name in eps:
        return _from_entry_point(name, eps[name].value)
    raise UserError(f"unknown robot {name!r} (valid: {', '.join(robot_names())}, or a robot "
                    "description file ending in .toml)") from None


def robot_names() -> list[str]:
    """The shipped robots' names, then those registered through entry points, each sorted."""
    return sorted(ROBOTS) + sorted(set(_entry_points()) - set(ROBOTS))


def _entry_points() -> dict:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


@functools.lru_cache(maxsize=None)
def _described(path: str) -> Robot:
    from gaitjax.robots.description import load_description

    return load_description(path)


@functools.lru_cache(maxsize=None)
def _from_entry_point(name: str, value: str) -> Robot:
    """Load entry point ``name`` (``value`` keys the cache): a Robot, or a factory of one."""
    ep = _entry_points()[name]
    where = f"robot {name!r} (entry point {ENTRY_POINT_GROUP}: {value})"
    try:
        obj = ep.load()
        robot = obj if isinstance(obj, Robot) else obj() if callable(obj) else obj
    except UserError:
        raise
    except Exception as e:  # noqa: BLE001 - a broken plugin is the user's to fix: say why
        msg = (str(e).strip().splitlines() or [""])[0]
        raise UserError(f"{where}: cannot load it ({type(e).__name__}: {msg})") from None
    if not isinstance(robot, Robot):
        raise UserError(f"{where}: gives {type(robot).__name__}, not a gaitjax Robot (or a "
                        "function without arguments returning one)")
    return robot


__all__ = ["ENTRY_POINT_GROUP", "ROBOTS", "ModelParam", "MotorModel", "Robot", "get_robot",
           "model_path", "robot_names"]
