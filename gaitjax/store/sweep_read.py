"""Reading a sweep's results file (layout: :mod:`gaitjax.store.sweep`): validating what identifies
its sweep, and reading it whole, also while a sweep writes it (a snapshot as of the writer's
last flush: HDF5's file lock keeps other writers out, a reader falls back to no lock).
"""

from __future__ import annotations

import errno
import json
import os
import re
from dataclasses import dataclass

import h5py
import numpy as np

from gaitjax.errors import UserError

#: Layout version written to the ``gaitjax_format`` root attribute.
FORMAT = 1
#: Name of the dataset marking finished rollouts.
DONE = "done"
#: Name of the replicate dimension (and its coordinate) of a replicated file.
REPLICATE = "replicate"
#: root attributes every sweep file has
REQUIRED_ATTRS = ("gaitjax_format", "spec_hash", "spec_content", "axis_names", "metric_names",
                  "complete")


#: what each other gaitjax file is (root attribute ``gaitjax_kind``), for messages
OTHER_KINDS = {"optimize": "an optimisation file (written by gaitjax optimize)",
               "refine": "a refinement file (written by gaitjax refine)"}


class InUse(UserError):
    """The file is locked by another process (a sweep writing it)."""


def in_use(path: str) -> InUse:
    return InUse(f"{path}: in use by another process (a sweep writing it?)")


def is_lock_error(e: OSError) -> bool:
    """Whether h5py failed to open a file because another process holds its HDF5 lock."""
    return e.errno in (errno.EAGAIN, errno.EWOULDBLOCK) or "unable to lock file" in str(e)


def reason(e: BaseException) -> str:
    """A short one-line reason from an h5py/OS error.

    ``"Unable to synchronously open file (file signature not found)"`` -> ``"file signature not
    found"``; an error carrying the OS message (``error message = '...'``) -> that message.
    """
    if isinstance(e, OSError) and e.filename is not None and e.strerror:
        return e.strerror  # a plain OS error, e.g. from os.replace
    text = e.args[0] if isinstance(e, KeyError) and e.args else e  # KeyError's str() quotes it
    msg = " ".join(str(text).split())
    m = re.search(r"error message = '([^']*)'", msg)
    if m:
        return m.group(1)
    m = re.fullmatch(r"(?:\[Errno \d+\] )?Unable to synchronously \w+ \w+ \((.*)\)", msg)
    if m:
        msg = m.group(1)
    elif isinstance(e, OSError) and e.strerror and msg.startswith("[Errno"):
        msg = " ".join(str(e.strerror).split())  # a plain OS error: "No space left on device"
    return msg[:200] if msg else type(e).__name__


# ----------------------------------------------------------------------------------------------
# Reading and validating an existing file


@dataclass(frozen=True)
class Header:
    """What identifies a sweep file's sweep, read from its root attributes."""

    spec_hash: str
    content: dict
    axis_names: list[str]
    metric_names: list[str]
    shape: tuple[int, ...]
    complete: bool = False
    replicates: int = 0  #: replicates per cell, 0 for a single-draw file

    @property
    def run_shape(self) -> tuple[int, ...]:
        """Shape of the stored rollouts: the grid, plus the replicate dimension."""
        return self.shape + ((self.replicates,) if self.replicates else ())


def str_attr(v) -> str:
    return v.decode("utf-8") if isinstance(v, bytes) else str(v)


def header(f: h5py.File, path: str) -> Header:
    """Check that ``f`` is a gaitjax results file and read what identifies its sweep.

    Any failure of HDF5 to read its metadata (bad checksums, garbage in place of object headers:
    HDF5 raises OSError, RuntimeError, KeyError or ValueError) is a damaged file.
    """
    try:
        return _checked_header(f, path)
    except UserError:
        raise
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as e:
        raise UserError(f"{path}: damaged HDF5 file ({reason(e)}); it was left untouched") from None


def _checked_header(f: h5py.File, path: str) -> Header:
    def bad(what: str):
        raise UserError(f"{path}: not a gaitjax results file ({what})") from None

    kind = f.attrs.get("gaitjax_kind")
    if kind is not None and "gaitjax_format" not in f.attrs:
        kind = str_attr(kind)
        what = OTHER_KINDS.get(kind, f"a gaitjax {kind!r} file")
        raise UserError(f"{path}: is {what}, not a sweep's results file") from None
    if "gaitjax_format" not in f.attrs and str_attr(f.attrs.get("title", "")).startswith(
            "gaitjax study"):
        raise UserError(f"{path}: is a study's results file (gaitjax study), not a sweep's "
                        "results file; open it with xarray.open_datatree") from None
    for key in REQUIRED_ATTRS:
        if key not in f.attrs:
            bad(f"missing attribute {key!r}")
    try:
        fmt = int(f.attrs["gaitjax_format"])
        content = json.loads(str_attr(f.attrs["spec_content"]))
        axis_names = json.loads(str_attr(f.attrs["axis_names"]))
        metric_names = json.loads(str_attr(f.attrs["metric_names"]))
    except (TypeError, ValueError) as e:
        bad(f"unreadable attributes: {reason(e)}")
    if fmt != FORMAT:
        raise UserError(f"{path}: results file format {fmt}, this gaitjax reads format {FORMAT}")
    try:
        n_rep = int(f.attrs.get("replicates", 0))
    except (TypeError, ValueError):
        bad("unreadable attribute 'replicates'")
    try:
        shape = tuple(int(f[a].shape[0]) for a in axis_names)
        if n_rep and (REPLICATE not in f or f[REPLICATE].shape != (n_rep,)):
            bad(f"replicated file without a {REPLICATE!r} coordinate of {n_rep} entries")
        run_shape = shape + ((n_rep,) if n_rep else ())
        for name in [*metric_names, DONE]:
            if name not in f or f[name].shape != run_shape:
                bad(f"dataset {name!r} missing or not of shape {run_shape}")
        f[DONE][()]  # reading it proves the data region is intact
    except (KeyError, TypeError, IndexError) as e:
        bad(f"bad or missing axis dataset: {reason(e)}")
    except OSError as e:
        raise UserError(f"{path}: damaged HDF5 file ({reason(e)})") from None
    try:
        complete = bool(int(f.attrs["complete"]))
    except (TypeError, ValueError):
        bad("unreadable attribute 'complete'")
    return Header(spec_hash=str_attr(f.attrs["spec_hash"]), content=content,
                   axis_names=list(axis_names), metric_names=list(metric_names), shape=shape,
                   complete=complete, replicates=n_rep)


def open_read(path: str, snapshot: bool) -> h5py.File:
    """Open for reading; with ``snapshot``, fall back to no file lock if a writer holds it."""
    if os.path.isdir(path):
        raise UserError(f"{path}: is a directory, not a results file")
    if not os.path.exists(path):
        raise UserError(f"{path}: results file not found")
    try:
        return h5py.File(path, "r")
    except OSError as e:
        if is_lock_error(e):
            if snapshot:
                try:
                    return h5py.File(path, "r", locking=False)
                except OSError as e2:
                    raise UserError(f"{path}: cannot read results file ({reason(e2)})") from None
            raise in_use(path) from None
        note = "" if snapshot else "; it was left untouched"
        raise UserError(f"{path}: not a readable HDF5 file ({reason(e)}){note}") from None


def read_header(path: str) -> Header:
    with open_read(path, snapshot=False) as f:
        return header(f, path)


# ----------------------------------------------------------------------------------------------
# Reading results


def attr_value(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray):
        return v.tolist() if v.dtype.kind in "OSU" else v.copy()
    if isinstance(v, np.generic):
        return v.item()
    return v


def read_results(path) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict]:
    """Read a whole results file (also one still being written: a snapshot).

    Returns:
      axes: axis name -> coordinate array, in grid order: float64 values, or for a choice axis
        its labels (str array).
      data: metric name -> array of the grid shape (float32; int8 for flags, -1 = not
        computed), plus ``"done"`` -> bool array of the grid shape. In a replicated file
        (``attrs["replicates"] > 0``) these carry the trailing replicate dimension, and each
        ``[randomize]`` parameter's draws are there too (``attrs["randomized_names"]``); the
        per-cell reductions are read by :func:`gaitjax.store.panels.load_results` or
        ``xarray``.
      attrs: the root attributes decoded (``spec_content`` and ``versions`` as dicts,
        ``axis_names`` / ``metric_names`` as lists, ``complete`` as bool, numbers as Python
        numbers), plus ``"variables"``: name -> attribute dict of every axis, metric and done.

    Raises:
      UserError: file missing, not HDF5 or not a gaitjax results file.
    """
    path = os.fspath(path)
    with open_read(path, snapshot=True) as f:
        head = header(f, path)
        try:
            axes = {}
            for a in head.axis_names:
                d = f[a]
                axes[a] = (d.asstr()[()].astype(str) if h5py.check_string_dtype(d.dtype)
                           else np.asarray(d[()], dtype=np.float64))
            data = {m: np.asarray(f[m][()]) for m in head.metric_names}
            data[DONE] = np.asarray(f[DONE][()]).astype(bool)
            rand = json.loads(str_attr(f.attrs.get("randomized_names", "[]")))
            for r in rand:
                if r in f:
                    data[r] = np.asarray(f[r][()])
            attrs = {k: attr_value(v) for k, v in f.attrs.items()}
            variables = {n: {k: attr_value(v) for k, v in f[n].attrs.items()
                             if k not in ("CLASS", "NAME", "REFERENCE_LIST", "DIMENSION_LIST")}
                         for n in [*head.axis_names, *head.metric_names, DONE]}
        except OSError as e:
            raise UserError(f"{path}: damaged HDF5 file ({reason(e)})") from None
    attrs["replicates"] = head.replicates
    for k in ("spec_content", "versions", "axis_names", "metric_names", "randomized_names"):
        if isinstance(attrs.get(k), str):
            attrs[k] = json.loads(attrs[k])
    attrs["complete"] = bool(attrs.get("complete", 0))
    attrs["variables"] = variables
    return axes, data, attrs


def read_cell_stats(path, metric: str) -> dict[str, np.ndarray] | None:
    """The stored per-cell reductions of ``metric`` in a replicated, reduced file:
    ``{"survival", "n", "mean", "median", "std", "mean_lo", ...}`` (float64, grid-shaped), or
    None where the file has none (single-draw, not finished, or a flag metric)."""
    path = os.fspath(path)
    with open_read(path, snapshot=True) as f:
        if not int(f.attrs.get("replicates", 0)) or not int(f.attrs.get("reduced", 0)):
            return None
        names = [k for k in f if k.startswith(metric + ".")]
        if not names or "survival" not in f:
            return None
        try:
            out = {k[len(metric) + 1:]: np.asarray(f[k][()], np.float64) for k in names}
            out["survival"] = np.asarray(f["survival"][()], np.float64)
        except OSError as e:
            raise UserError(f"{path}: damaged HDF5 file ({reason(e)})") from None
    return out


__all__ = ["DONE", "FORMAT", "REPLICATE", "read_cell_stats", "Header", "InUse", "attr_value", "header", "in_use", "is_lock_error",
           "open_read", "read_header", "read_results", "reason", "str_attr"]
