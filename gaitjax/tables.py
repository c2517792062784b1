"""The tables the commands print (``gaitjax params``, ``gaitjax regions``, the studies' summaries),
laid out by ``tabulate``: every column as wide as its widest cell, cells left as written (no
number is reparsed or reformatted), no trailing blanks.

The functions take the objects they show by their attributes (a ``ParamSpec``, a
``gaitjax.analysis.Region``) and import nothing of gaitjax, so any layer may use them.
"""

from __future__ import annotations

import json
import math
from typing import Iterable, Mapping, Sequence

from tabulate import tabulate

INDENT = "  "


def table(rows: Iterable[Sequence], headers: Sequence[str] = (), indent: str = INDENT) -> str:
    """``rows`` (sequences of cells, shown as ``str`` shows them) as aligned columns, each line
    led by ``indent``; with ``headers``, a header line and a rule under it."""
    text = tabulate([[("" if c is None else str(c)) for c in r] for r in rows],
                    headers=list(headers), tablefmt="simple" if headers else "plain",
                    disable_numparse=True)
    return "\n".join((indent + line).rstrip() for line in text.splitlines())


def param_range(s) -> str:
    """What values a ParamSpec ``s`` accepts: ``one of a, b``, ``[lo, hi]`` or empty."""
    if s.choices:
        return "one of " + ", ".join(s.choices)
    if s.lo is not None or s.hi is not None:
        lo = f"{s.lo:g}" if s.lo is not None else "-inf"
        hi = f"{s.hi:g}" if s.hi is not None else "inf"
        return f"[{lo}, {hi}]"
    return ""


def params_table(specs: Iterable) -> str:
    """One line per ParamSpec: dotted name, ``default VALUE``, unit, range and doc."""
    return table([s.name, f"default {s.default!s}", s.unit, param_range(s), s.doc] for s in specs)


def regions_table(regions: Sequence, metric: str) -> str:
    """The low-cost regions (``gaitjax.analysis.Region``): one line each with its panel, the
    region's least ``metric``, where it lies, its size in cells and its gait."""
    rows = []
    # replicated files: the minimum's interval, its survival, and the cells the replicates
    # cannot tell from it
    ci = any(getattr(r, "lo", None) is not None for r in regions)
    for r in regions:
        panel = ", ".join(f"{k}={v}" for k, v in r.panel.items()) or "all"
        at = ", ".join(f"{k}={v:.4g}" for k, v in r.point.items() if k not in r.panel)
        row = [panel, f"{r.value:.4g}", at, r.size, r.gait]
        if ci:
            finite = r.lo is not None and math.isfinite(r.lo) and math.isfinite(r.hi)
            row[2:2] = [f"[{r.lo:.4g}, {r.hi:.4g}]" if finite else "-",
                        f"{r.survival:.0%}" if r.survival is not None else "-"]
            row.append(r.plausible)
        rows.append(row)
    headers = ["panel", metric, "at", "cells", "gait"]
    if ci:
        headers[2:2] = ["interval", "survival"]
        headers.append("not distinguishable")
    return table(rows, headers=headers, indent="")


def _cell(v) -> str:
    """A summary value as the JSON summary writes it, floats to 4 decimals."""
    if isinstance(v, float):
        return json.dumps(round(v, 4)) if math.isfinite(v) else json.dumps(v)
    return json.dumps(v) if not isinstance(v, str) else v


def summary_table(summary: Mapping[str, Mapping], first: str = "condition") -> str:
    """A study's summary, ``{row label: {column: value}}``, as a table: a row per label, a
    column per key (in the order the rows first name them)."""
    cols: dict[str, None] = {}
    for row in summary.values():
        cols.update(dict.fromkeys(row))
    return table([[label, *(_cell(row[c]) if c in row else "" for c in cols)]
                  for label, row in summary.items()], headers=[first, *cols])


__all__ = ["INDENT", "param_range", "params_table", "regions_table", "summary_table", "table"]
