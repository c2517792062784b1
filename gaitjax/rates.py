"""Measured rollout rates: what a sweep's time estimate is made of before it runs.

After each sweep that computed rollouts, its steady rate (rollouts finished per second of
running, the compile excluded) is stored per robot and devices (``"minitaur"`` on ``"1 x
cpu"``, ``"8 x NVIDIA H100 80GB HBM3"``) in ``rates.json`` in gaitjax's cache folder, next to
XLA's compile cache (:func:`gaitjax.runtime.user_cache_dir`: ~/.cache/gaitjax by default; with
``GAITJAX_CACHE=off`` nothing is stored or read). The rate is kept as simulated seconds per
second, so a sweep of rollouts of another duration is estimated too: a rollout's cost is
proportional to its number of physics steps. A new measurement of a (robot, devices) pair
replaces the stored one unless it ran in smaller chunks: a batched rollout's throughput grows
with the chunk (far below its steady rate for small chunks on a GPU, and on a CPU too), so a
rate measured on a handful of rollouts would make every later estimate wrong by the same factor.
The estimate names the chunk its rate was measured at.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

from gaitjax.runtime import user_cache_dir

#: the file's name in gaitjax's cache folder
FILE_NAME = "rates.json"
FORMAT = 1


@dataclass(frozen=True)
class Rate:
    """One measurement: ``sim_s_per_s`` simulated seconds per second of running."""

    robot: str
    devices: str
    sim_s_per_s: float
    duration: float  #: s per rollout of the sweep that measured it
    chunk: int
    rollouts: int
    compile_s: float
    measured: str

    @property
    def rollouts_per_s(self) -> float:
        return self.sim_s_per_s / self.duration

    def seconds(self, n_rollouts: int, duration: float) -> float:
        """Estimated running time of ``n_rollouts`` rollouts of ``duration`` s (no compile)."""
        return n_rollouts * duration / self.sim_s_per_s


def path() -> Path | None:
    d = user_cache_dir()
    return None if d is None else d / FILE_NAME


def _read() -> dict:
    p = path()
    if p is None:
        return {}
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
        return doc.get("rates", {}) if isinstance(doc, dict) and doc.get("format") == FORMAT else {}
    except (OSError, ValueError):
        return {}


def _key(robot: str, devices: str) -> str:
    return f"{robot} | {devices}"


def _rate(entry) -> Rate | None:
    try:
        r = Rate(**{k: entry[k] for k in Rate.__dataclass_fields__})
    except (KeyError, TypeError):
        return None
    return r if r.sim_s_per_s > 0 and r.duration > 0 else None


def lookup(robot: str, devices: str) -> Rate | None:
    """The stored rate of ``robot`` on ``devices`` (as :meth:`Placement.describe` says), or None."""
    return _rate(_read().get(_key(robot, devices)))


def for_robot(robot: str) -> list[Rate]:
    """Every stored rate of ``robot`` (on any devices), the most recent first."""
    rates = [r for r in map(_rate, _read().values()) if r is not None and r.robot == robot]
    return sorted(rates, key=lambda r: r.measured, reverse=True)


def record(robot: str, devices: str, *, rollouts: int, seconds: float, duration: float,
           chunk: int, compile_s: float) -> Rate | None:
    """Store a measurement (``rollouts`` finished in ``seconds`` of running, compile
    excluded), unless the stored one ran in larger chunks. Never raises: the estimate is a
    convenience; returns the rate now stored."""
    if rollouts < 1 or not seconds > 0 or not duration > 0:
        return None
    p = path()
    if p is None:
        return None
    r = Rate(robot=robot, devices=devices, sim_s_per_s=rollouts * duration / seconds,
             duration=float(duration), chunk=int(chunk), rollouts=int(rollouts),
             compile_s=float(compile_s), measured=time.strftime("%Y-%m-%dT%H:%M:%S"))
    try:
        rates = _read()
        old = _rate(rates.get(_key(robot, devices)))
        if old is not None and old.chunk > r.chunk:  # a smaller batch says less of the rate
            return old
        rates[_key(robot, devices)] = r.__dict__
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(f".{p.name}.{os.getpid()}")
        tmp.write_text(json.dumps({"format": FORMAT, "rates": rates}, indent=1, sort_keys=True),
                       encoding="utf-8")
        os.replace(tmp, p)  # a reader never sees half a file
    except OSError:
        return None
    return r


def fmt_duration(s: float) -> str:
    """``"42 s"``, ``"3.5 min"``, ``"2.1 h"``, ``"3.2 days"``."""
    if s < 90:
        return f"{s:.0f} s"
    if s < 90 * 60:
        return f"{s / 60:.1f} min"
    if s < 48 * 3600:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


__all__ = ["FILE_NAME", "Rate", "fmt_duration", "for_robot", "lookup", "path", "record"]
