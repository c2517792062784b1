"""Every results file, written and read through one package; all netCDF-4 (HDF5 dimension
scales, written with h5py) following the CF conventions (root attribute ``Conventions``, UDUNITS-2
``units``), that ``xarray.open_dataset(path)`` and ``xarray.open_datatree(path)`` open without
options (a file's groups with ``group=NAME``; xarray reads them through h5netcdf):

- :mod:`~gaitjax.store.sweep`: a sweep's grid, chunk by chunk, resumable;
- :mod:`~gaitjax.store.optimization`: an optimisation's archive, history and bests;
- :mod:`~gaitjax.store.refine`: a gradient refinement's steps;
- :mod:`~gaitjax.store.netcdf`: the dimension scales and variables every layout, the study
  files included, is built of;
- :mod:`~gaitjax.store.panels`: a sweep file's metric as panels, for plots and analysis.

:func:`kind_of` tells the layout of a file.
"""

from __future__ import annotations

#: what a cell of a replicated file shows (``--stat``): a statistic of the metric over the
#: surviving replicates, the survival fraction, or the width of the interval of the mean
#: (:mod:`gaitjax.store.panels`; here, so that the command line needs no numpy to list them)
STATS = ("mean", "median", "std", "survival", "ci")


def kind_of(path: str) -> str | None:
    """``"sweep"``, ``"optimize"`` or ``"study"`` (a study's netCDF file), from the file's root
    attributes; None for a file that is not a readable HDF5 file."""
    from gaitjax.store import netcdf

    try:
        with netcdf.open_file(path, "r") as f:
            kind = f.attrs.get("gaitjax_kind")
            if kind is not None:
                return kind.decode() if isinstance(kind, bytes) else str(kind)
            return "sweep" if "gaitjax_format" in f.attrs else "study"
    except (OSError, RuntimeError, KeyError, ValueError, TypeError):
        return None  # not HDF5, or damaged: the reader that opens it says why


__all__ = ["STATS", "kind_of"]
