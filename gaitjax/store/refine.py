"""The results file of ``gaitjax refine``: one group per outer point, netCDF-4.

Root attributes: ``gaitjax_kind = "refine"``, the spec, free parameter names, metric, optimizer,
lr, steps, seeds, start, versions, wall_s; the CF globals Conventions, title, source and history
(:func:`gaitjax.store.netcdf.describe`). The file opens with ``xarray.open_datatree(path)``; each
``point_<p>`` group (attribute ``label``) with ``xarray.open_dataset(path, group="point_000")``,
dimensions ``row`` (the start and every step's result, steps + 1), ``step`` (the steps) and
``free`` (the free parameters' dotted names):

- over (row, free): ``x`` (the parameters), ``grad_mean``, ``grad_std`` (per-seed gradients);
- over (row): ``cost``, ``cost_std`` (mean and spread over the seeds), ``n_finite``, ``lr``;
- over (step): ``taken``; over (free): ``fd_grad``, ``fd_h`` (central difference at the start).
"""

from __future__ import annotations

import json

import numpy as np

from gaitjax.errors import UserError
from gaitjax.store import netcdf

#: the ``gaitjax_kind`` root attribute of a refinement file
KIND = "refine"
_BY_ROW_FREE = ("x", "grad_mean", "grad_std")
_BY_ROW = ("cost", "cost_std", "n_finite", "lr")
_BY_FREE = ("fd_grad", "fd_h")


def write_refine(path: str, attrs: dict, free: list[str], results) -> None:
    """Write ``results`` (``gaitjax.refine.RefineResult`` each, in outer point order) to
    ``path``; ``attrs``: the root attributes besides the kind and ``free`` (JSON-able values,
    dicts as JSON).

    Raises:
      UserError: the file cannot be written.
    """
    try:
        with netcdf.open_file(path, "w") as f:
            f.attrs["gaitjax_kind"] = KIND
            f.attrs["free"] = json.dumps(list(free))
            for k, v in attrs.items():
                f.attrs[k] = json.dumps(v, sort_keys=True) if isinstance(v, dict) else v
            versions = attrs.get("versions")
            what = f" of {attrs['metric']}" if "metric" in attrs else ""
            netcdf.describe(f, f"gaitjax refine: gradient refinement{what} over {', '.join(free)}",
                            versions if isinstance(versions, dict) else None,
                            history=f"created: {len(results)} point(s)")
            for p, r in enumerate(results):
                g = f.create_group(f"point_{p:03d}")
                g.attrs["label"] = r.label
                n_row, n_step = len(r.cost), len(r.taken)
                row = netcdf.scale(g, "row", np.arange(n_row, dtype=np.int64),
                                   long_name="0: the start, k: after step k")
                step = netcdf.scale(g, "step", np.arange(1, n_step + 1, dtype=np.int64),
                                    long_name="gradient step")
                fr = netcdf.scale(g, "free", np.array(list(free), dtype=object),
                                  long_name="free parameter (dotted name)")
                for k in _BY_ROW_FREE:
                    netcdf.variable(g, k, getattr(r, k), (row, fr))
                for k in _BY_ROW:
                    netcdf.variable(g, k, getattr(r, k), (row,))
                for k in _BY_FREE:
                    netcdf.variable(g, k, getattr(r, k), (fr,))
                netcdf.variable(g, "taken", np.asarray(r.taken, np.int8), (step,),
                                long_name="1 where the step was taken")
    except OSError as e:
        raise UserError(f"{path}: cannot write ({' '.join(str(e).split())[:120]})") from None


__all__ = ["KIND", "write_refine"]
