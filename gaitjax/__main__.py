"""``python -m gaitjax``: the ``gaitjax`` command."""

import sys

from gaitjax.cli import main

if __name__ == "__main__":
    sys.exit(main())
