"""User-facing errors.

A :class:`UserError` is a mistake of the person running gaitjax (an unknown parameter, a bad
range, an invalid PLH, a missing file). The CLI prints its message on one line and exits with
status 2, without a traceback. Library callers catch it like any exception. Anything else that
escapes a command is a bug: the CLI prints one line saying what failed and where the full
traceback was written, and exits with status 1 (``gaitjax --debug`` shows the traceback).

The ``argparse`` types below (:func:`positive_int`, :func:`positive_float`, :func:`fraction`,
...) refuse a bad option value while the command line is parsed, before anything is loaded.
"""

import argparse
import math


class UserError(Exception):
    """A mistake in the user's input; ``str(err)`` is a complete one-line explanation."""


#: the exit status of a user mistake
EXIT_USER_ERROR = 2
#: the exit status of an unexpected error (a bug)
EXIT_INTERNAL_ERROR = 1


def one_line(text) -> str:
    """``text`` on one line: its line breaks (and runs of blanks around them) made one space."""
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())


class OneLineParser(argparse.ArgumentParser):
    """An ``argparse`` parser whose usage mistakes are one line on stderr with exit status 2,
    as every user mistake in gaitjax is (argparse's own prints the whole usage first)."""

    def error(self, message):
        self.exit(EXIT_USER_ERROR, f"gaitjax: error: {one_line(message)} (see {self.prog} --help)\n")


def _number(text: str, kind, what: str):
    try:
        v = kind(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if isinstance(v, float) and not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return v


def positive_int(text: str) -> int:
    """An ``argparse`` type: an integer >= 1."""
    v = _number(text, int, "a positive integer")
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return v


def nonnegative_int(text: str) -> int:
    """An ``argparse`` type: an integer >= 0."""
    v = _number(text, int, "an integer >= 0")
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}")
    return v


def positive_float(text: str) -> float:
    """An ``argparse`` type: a finite number > 0."""
    v = _number(text, float, "a number > 0")
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}")
    return v


def nonnegative_float(text: str) -> float:
    """An ``argparse`` type: a finite number >= 0."""
    v = _number(text, float, "a number >= 0")
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}")
    return v


def finite_float(text: str) -> float:
    """An ``argparse`` type: a finite number."""
    return _number(text, float, "a number")


def fraction(text: str) -> float:
    """An ``argparse`` type: a number in [0, 1]."""
    v = _number(text, float, "a number in [0, 1]")
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must lie in [0, 1], got {text!r}")
    return v


def open_fraction(text: str) -> float:
    """An ``argparse`` type: a number in (0, 1) (a confidence level)."""
    v = _number(text, float, "a number in (0, 1)")
    if not 0.0 < v < 1.0:
        raise argparse.ArgumentTypeError(f"must lie in (0, 1), got {text!r}")
    return v
