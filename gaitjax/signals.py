"""Stopping a long batched loop cleanly: SIGINT/SIGTERM finish the unit of work in flight.

Used by sweeps (after the chunk in flight) and optimisations (after the generation in flight);
a second signal stops at once (``KeyboardInterrupt``).
"""

from __future__ import annotations

import signal
import sys


class StopFlag:
    """SIGINT/SIGTERM handler that asks the loop to stop after the chunk in flight."""

    def __init__(self, what: str = "the chunk in flight"):
        self.stop = False
        self.what = what
        self._old = {}

    def _handle(self, signum, frame):
        if self.stop:  # a second signal: stop now
            raise KeyboardInterrupt
        self.stop = True
        print(f"\ngaitjax: {signal.Signals(signum).name} received, stopping after {self.what}",
              file=sys.stderr, flush=True)

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[s] = signal.signal(s, self._handle)
            except ValueError:  # not the main thread
                pass
        return self

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
        return False


__all__ = ["StopFlag"]
