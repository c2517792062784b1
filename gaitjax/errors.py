"""User-facing errors.

A :class:`UserError` is a mistake of the person running gaitjax (an unknown parameter, a bad
range, an invalid PLH, a missing file). The CLI prints its message on one line and exits with
status 2, without a traceback. Library callers catch it like any exception.
"""

import argparse


class UserError(Exception):
    """A mistake in the user's input; ``str(err)`` is a complete one-line explanation."""


#: the exit status of a user mistake
EXIT_USER_ERROR = 2


class OneLineParser(argparse.ArgumentParser):
    """An ``argparse`` parser whose usage mistakes are one line on stderr with exit status 2,
    as every user mistake in gaitjax is (argparse's own prints the whole usage first)."""

    def error(self, message):
        self.exit(EXIT_USER_ERROR, f"gaitjax: error: {message} (see {self.prog} --help)\n")
