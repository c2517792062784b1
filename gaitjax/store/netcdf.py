"""netCDF-4-compatible HDF5 written with h5py: dimension scales and the variables attached to them,
so that ``xarray.open_dataset(path, group=...)`` (and ``xarray.open_datatree(path)``) opens each
group with named dimensions, coordinates and units (used by every layout, the study commands'
results files included), and the CF global attributes every results file's root carries
(:func:`describe`: ``Conventions``, ``title``, ``source``, ``history``).

Units are UDUNITS-2 strings (``"s"``, ``"N m/rad"``, ``"turn"``; ``"1"`` for a pure number,
multiples of a robot's length included, whose meaning the ``long_name`` / ``description`` says),
as the CF conventions ask."""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Mapping

import numpy as np

#: the version of the CF conventions the results files follow (root attribute ``Conventions``)
CONVENTIONS = "CF-1.10"


def dataset(g, name: str, values, compression=None):
    """A dataset of ``values``; strings as variable-length UTF-8."""
    import h5py

    v = np.asarray(values)
    if v.dtype.kind in "USO":
        text = np.array([x.decode() if isinstance(x, bytes) else str(x) for x in v.ravel().tolist()],
                        dtype=object).reshape(v.shape)
        return g.create_dataset(name, data=text, dtype=h5py.string_dtype("utf-8"), compression=compression)
    return g.create_dataset(name, data=v, compression=compression)


def strict_json(obj) -> str:
    """``obj`` as strict JSON: NaN and infinities (a metric of no finite trial) become null,
    which every JSON reader accepts (``json.dumps`` would write the non-standard ``NaN``)."""
    import json
    import math

    def clean(x):
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.ndarray):
            return clean(x.tolist())
        if isinstance(x, (np.floating, float)):
            return float(x) if math.isfinite(float(x)) else None
        if isinstance(x, np.integer):
            return int(x)
        if isinstance(x, np.bool_):
            return bool(x)
        return x

    return json.dumps(clean(obj), allow_nan=False)


def now() -> str:
    """The time now, ISO 8601 UTC to the second (the stamp of a ``history`` line)."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def source(versions: Mapping | None = None) -> str:
    """The CF ``source`` of a results file: the programs that computed it, with their versions
    (``versions``: as :func:`gaitjax.versions.versions` returns; None: looked up now)."""
    if versions is None:
        from gaitjax.versions import package_version

        versions = {k: package_version(k) for k in ("gaitjax", "jax", "mujoco-mjx")}
    v = {k: str(x) for k, x in dict(versions).items()}
    parts = [f"{label} {v[k]}" for k, label in (("jax", "JAX"), ("mujoco-mjx", "MuJoCo MJX"))
             if k in v]
    return f"gaitjax {v.get('gaitjax', 'unknown')}" + (f" ({', '.join(parts)})" if parts else "")


def describe(f, title: str, versions: Mapping | None = None, history: str | None = None) -> None:
    """The CF global attributes of the results file ``f`` (its root group): ``Conventions``,
    ``title``, ``source`` (from ``versions``) and, given ``history``, that event appended to the
    ``history`` attribute as a line stamped with the time now."""
    a = f.attrs
    a["Conventions"] = CONVENTIONS
    a["title"] = title
    a["source"] = source(versions)
    if history:
        old = a.get("history", "")
        old = old.decode() if isinstance(old, bytes) else str(old)
        a["history"] = (old + "\n" if old else "") + f"{now()} {history}"


def fresh_group(f, name: str, **attrs):
    """A new group ``name`` of ``f``, replacing one of that name (a study part written again into
    its file), with ``attrs``."""
    if name in f:
        del f[name]
    g = f.create_group(name)
    set_attrs(g, attrs)
    return g


def set_attrs(d, attrs) -> None:
    for k, a in attrs.items():
        if a is not None:
            d.attrs[k] = a


def scale(g, name: str, values, **attrs):
    """A 1-D coordinate ``name`` in group ``g``, made an HDF5 dimension scale: a netCDF dimension
    and its coordinate variable (xarray's index of that dimension)."""
    d = dataset(g, name, values)
    d.make_scale(name)
    set_attrs(d, attrs)
    return d


def variable(g, name: str, data, dims, compression=None, **attrs):
    """A dataset ``name`` in group ``g`` with its dimensions attached to the scales ``dims``
    (attributes whose value is None are left out)."""
    return _attached(g, name, dataset(g, name, data, compression), dims, attrs)


def empty(g, name: str, shape, dtype, fill, dims, **attrs):
    """A preallocated dataset ``name`` of ``shape`` filled with ``fill``, its dimensions attached
    to the scales ``dims`` (storage allocated now, so later writes change raw data only)."""
    return _attached(g, name, g.create_dataset(name, shape=tuple(shape), dtype=dtype, fillvalue=fill),
                     dims, attrs)


def _attached(g, name: str, d, dims, attrs):
    """``d`` with its dimensions attached to the scales ``dims`` (checked) and its attributes."""
    if d.shape != tuple(s.shape[0] for s in dims):
        raise ValueError(f"{g.name}/{name}: shape {d.shape} does not match its dimensions "
                         f"{[s.name for s in dims]}")
    for i, s in enumerate(dims):
        d.dims[i].attach_scale(s)
    set_attrs(d, attrs)
    return d


def string_dtype():
    """The HDF5 type of variable-length UTF-8 strings (a netCDF ``string``)."""
    import h5py

    return h5py.string_dtype("utf-8")


def open_file(path: str, mode: str = "r", **kw):
    """An HDF5 file of this package's layouts (``h5py.File``): every results file is opened
    through this module or the layout modules beside it."""
    import h5py

    return h5py.File(path, mode, **kw)
