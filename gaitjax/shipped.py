"""The files that ship with gaitjax: the example sweep specs, the notebooks and the models.

In a source tree they are ``sweeps/``, ``notebooks/`` and ``models/`` at the top; an installed
package carries them as ``gaitjax/examples``, ``gaitjax/examples/notebooks`` and
``gaitjax/models`` (see ``package-dir`` in pyproject.toml). This module finds them in either
place, with the standard library only (``import gaitjax.shipped`` loads no JAX).

Where a command takes a spec path, :func:`resolve_spec` lets an example's name stand for it:
``gaitjax sweep minitaur_cpu`` runs the shipped ``minitaur_cpu.toml`` when there is no file
``minitaur_cpu`` in the working directory (a real file always wins).
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path

from gaitjax.errors import UserError

_PACKAGE = Path(__file__).resolve().parent
_TREE = _PACKAGE.parent  # the source tree's root, when gaitjax runs from a checkout


def _first_dir(*candidates: Path) -> Path | None:
    return next((d for d in candidates if d.is_dir()), None)


def _in_tree(name: str) -> Path:
    """``name`` at the top of the source tree (only where pyproject.toml says it is one)."""
    return _TREE / name if (_TREE / "pyproject.toml").is_file() else _PACKAGE / "__none__"


def examples_dir() -> Path | None:
    """The folder of the example sweep specs (``*.toml``), or None where none ships."""
    return _first_dir(_PACKAGE / "examples", _in_tree("sweeps"))


def notebooks_dir() -> Path | None:
    """The folder of the example notebooks (``*.ipynb``), or None where none ships."""
    return _first_dir(_PACKAGE / "examples" / "notebooks", _in_tree("notebooks"))


def models_dir() -> Path | None:
    """The folder of the shipped MJCF models and robot description files."""
    return _first_dir(_PACKAGE / "models", _in_tree("models"))


def example_specs() -> dict[str, Path]:
    """Every shipped example spec: ``{name: path}``, the name its file's stem, sorted."""
    d = examples_dir()
    return {p.stem: p for p in sorted(d.glob("*.toml"))} if d else {}


def example_notebooks() -> list[Path]:
    """Every shipped notebook, sorted by name."""
    d = notebooks_dir()
    return sorted(d.glob("*.ipynb")) if d else []


def description(path: Path) -> str:
    """The ``description`` line of a spec file ('' where it has none or does not parse)."""
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return ""
    d = doc.get("description", "")
    return d if isinstance(d, str) else ""


def close_names(name: str, names) -> list[str]:
    """Up to three of ``names`` close to ``name`` (difflib), best first."""
    return difflib.get_close_matches(name, list(names), n=3, cutoff=0.5)


def example_spec(name: str) -> Path:
    """The shipped example spec called ``name`` (its stem; ``-`` for ``_`` and a ``.toml``
    suffix are accepted).

    Raises:
      UserError: no example of that name, one line with the close names.
    """
    specs = example_specs()
    key = name.removesuffix(".toml")
    for k in (key, key.replace("-", "_")):
        if k in specs:
            return specs[k]
    near = close_names(key, specs) or close_names(key.replace("-", "_"), specs)
    hint = f"did you mean {' or '.join(near)}? " if near else ""
    raise UserError(f"{name}: no such spec file, nor an example of that name ({hint}"
                    "'gaitjax examples' lists them)")


def resolve_spec(arg: str | Path) -> str:
    """The spec file a command's SPEC argument names.

    A path that exists is itself, and a bare name with a file ``NAME.toml`` in the working
    directory is that file (a real file always wins: an example copied with ``gaitjax examples
    NAME --copy`` and edited is the one run). Otherwise a bare name (no folder: ``minitaur_cpu``
    or ``minitaur_cpu.toml``), or a path into ``sweeps/`` as the README writes them
    (``sweeps/minitaur_cpu.toml``, outside a source tree), is the shipped example of that name.
    Any other path is returned unchanged, for the spec loader to report as not found.

    Raises:
      UserError: a bare name that is neither a file nor an example, naming the close ones.
    """
    p = Path(arg)
    if p.exists():
        return str(arg)
    folder = p.parent.as_posix()
    if folder == "." and p.suffix != ".toml" and p.with_name(p.name + ".toml").is_file():
        return str(p.with_name(p.name + ".toml"))
    if folder == ".":
        return str(example_spec(p.name))
    if folder in ("sweeps", "./sweeps") and p.suffix == ".toml" and p.stem in example_specs():
        return str(example_specs()[p.stem])
    return str(arg)


def shipped_model(relative: str) -> Path | None:
    """A shipped model file standing for a relative path that is not found where it points:
    the part after its last ``models/`` folder (``../models/examples/quad3.toml`` ->
    ``examples/quad3.toml``) in the shipped models. None where there is no such file.

    This is what lets an example spec that refers to a shipped robot description by a path
    relative to ``sweeps/`` still load once copied elsewhere (``gaitjax examples NAME --copy``).
    """
    p = Path(relative)
    d = models_dir()
    if p.is_absolute() or d is None or "models" not in p.parts:
        return None
    parts = p.parts
    rest = parts[len(parts) - 1 - parts[::-1].index("models") + 1:]
    if not rest or ".." in rest:
        return None
    cand = d.joinpath(*rest)
    return cand if cand.is_file() else None


__all__ = ["close_names", "description", "example_notebooks", "example_spec", "example_specs",
           "examples_dir", "models_dir", "notebooks_dir", "resolve_spec", "shipped_model"]
