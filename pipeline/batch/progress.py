"""A campaign's progress: a tqdm bar on a terminal, one plain line per flight otherwise.

On a terminal (stderr is a TTY) a bar shows the flights done / to do, the
flights running, elapsed and remaining time, and each flight's row is printed
above it; under cron or CI (no TTY) each finished flight prints one plain line,
``[k/n] <the flight's row>``, on stdout.  ``--quiet`` prints neither: failures
still reach the log as errors.
"""
from __future__ import annotations

import io
import logging
import sys

log = logging.getLogger(__name__)


class Progress:
    """Progress over ``todo`` flights; call :meth:`done` with each finished record."""

    def __init__(self, todo: list[int], *, workers: int, quiet: bool = False, stream=None):
        self.todo = list(todo)
        self.quiet = quiet
        self.workers = max(1, workers)
        self.n_done = 0
        self._running = list(self.todo)
        stream = stream or sys.stderr
        self.bar = None
        if not quiet and self.todo and _isatty(stream):
            from tqdm import tqdm

            # a terminal that reports no width (a pty of `script`, an IDE's console, some CI runners) has 0 columns,
            # (and 0 rows), in which tqdm draws nothing at all: then a fixed 80 x 24
            cols = _columns(stream)
            self.bar = tqdm(total=len(self.todo), unit="flight", file=stream, desc="campaign", leave=True,
                            dynamic_ncols=cols > 0, ncols=None if cols > 0 else 80, nrows=None if cols > 0 else 24)
            self._postfix()

    def _postfix(self) -> None:
        if self.bar is not None and self._running:
            now = ", ".join(str(n) for n in self._running[: self.workers])
            self.bar.set_postfix_str(f"flight {now}", refresh=True)

    def done(self, rec) -> None:
        """One flight finished (``rec``: its :class:`pipeline.run.FlightRecord`)."""
        self.n_done += 1
        if rec.flight in self._running:
            self._running.remove(rec.flight)
        line = f"[{self.n_done}/{len(self.todo)}] {rec.message}"
        if self.quiet:
            if rec.status == "failed":
                log.error("%s", rec.message)
        elif self.bar is not None:
            self.bar.write(line, file=sys.stdout)
            self.bar.update(1)
            self._postfix()
        else:
            print(line, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _columns(stream) -> int:
    """The width of the terminal ``stream`` is, 0 when it does not say."""
    import os

    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError, io.UnsupportedOperation):
        return 0


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


__all__ = ["Progress"]
