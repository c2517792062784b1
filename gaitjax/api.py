"""The Python API as short as the command: ``gaitjax.run(SPEC)`` is ``gaitjax sweep SPEC``.

    import gaitjax
    ds = gaitjax.run("minitaur_cpu")          # a shipped example by name, or a spec file's path
    ds["cot"].sel({"ellipse.symmetry": "antisymmetric"}).plot()
"""

from __future__ import annotations

import os
from pathlib import Path

from gaitjax.errors import UserError


def run(spec, out: str | os.PathLike | None = None, *, chunk: int | None = None,
        overwrite: bool = False, progress: bool = True, seed: int | None = None,
        rechunk: bool = False):
    """Run a sweep spec and return its results as an ``xarray.Dataset`` (loaded into memory,
    the file closed).

    Args:
      spec: a spec file's path, a shipped example's name (``"minitaur_cpu"``; ``gaitjax
        examples`` lists them; a file of that name in the working directory wins), or a
        :class:`gaitjax.sweep.spec.Spec`.
      out: the results file (HDF5/netCDF-4); default ``<spec name>.h5`` in the working
        directory, as ``gaitjax sweep`` writes. An existing file of the same spec is resumed
        (a complete one is only read), one of another spec is refused unless ``overwrite``.
      chunk: rollouts per batched evaluation (default: chosen from free device memory; a
        resumed file keeps the chunk it was started with: another is refused unless
        ``rechunk``, as ``gaitjax sweep --rechunk``).
      overwrite: replace a results file of another spec.
      progress: a progress bar over the chunks (on stderr).
      seed: another seed than the spec's (an independent repeat).
      rechunk: resume in another chunk size or on another device count than the file was
        started with (its remaining rollouts then differ from a straight run's in the last
        bits).

    Returns:
      The Dataset ``xarray.open_dataset(out, engine="h5netcdf")`` gives: one variable per
      metric over the spec's axes (choice axes labelled), units in ``attrs``.

    Raises:
      UserError: a mistake in the spec, an unknown example name, a spec with ``[[free]]``
        parameters (``gaitjax optimize`` runs those), a bad output path.
      KeyboardInterrupt: the sweep was interrupted (Ctrl-C); the finished chunks are kept in
        ``out`` and calling ``run`` again computes only the rest.
    """
    from gaitjax.runtime import setup
    from gaitjax.sweep.spec import Spec

    if not isinstance(spec, Spec):
        from gaitjax.registry import REGISTRY
        from gaitjax.shipped import resolve_spec
        from gaitjax.sweep.spec import load_spec

        spec = load_spec(resolve_spec(spec), REGISTRY)
    if spec.is_optimization:
        raise UserError(f"{spec.name}: has [[free]] parameters: run it with 'gaitjax optimize'")
    if seed is not None:
        spec = spec.with_seed(seed)
    out = os.fspath(out) if out is not None else f"{spec.name}.h5"
    setup()  # quiet JAX logs, persistent compilation cache: as the command does
    from gaitjax.runner import run_sweep

    rep = run_sweep(spec, out, chunk=chunk, overwrite=overwrite, progress=progress,
                    rechunk=rechunk)
    if rep.interrupted:
        raise KeyboardInterrupt(f"{out}: interrupted after {rep.done}/{rep.total} rollouts; "
                                "run it again to compute the rest")
    return open_results(out)


def open_results(path: str | os.PathLike):
    """A results file as an ``xarray.Dataset``, loaded into memory and the file closed."""
    import xarray as xr

    if not Path(path).is_file():
        raise UserError(f"{path}: no such file")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


__all__ = ["open_results", "run"]
