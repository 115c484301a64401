"""Progress over the runs of a study, on stderr (the style of :mod:`rins_tools.progress`).

On a terminal one line is rewritten in place about four times a second::

    montecarlo navgrade  [##########----------]   50/100 runs  1 failed  2.1 runs/s  ETA 24s

Elsewhere (a log file, a test's captured output) a plain line is printed at every 10 %
of the runs. The rate and the ETA count only the runs finished in this session (a
resumed study starts with the finished ones already counted as done).
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

from ..progress import LOG_FRACTION, REFRESH_S, format_duration

#: Characters of the bar.
BAR_WIDTH = 20


class RunProgress:
    """Progress display of a study.

    Parameters
    ----------
    label : str
        What runs (e.g. ``montecarlo navgrade``).
    total : int
        Runs of the study.
    done : int
        Runs already finished (resumed).
    stream : text stream, optional
        Default stderr.
    tty : bool, optional
        Rewrite one line in place; default: whether ``stream`` is a terminal.
    clock : callable
        Monotonic wall clock [s]; for tests.
    """

    def __init__(self, label: str, total: int, done: int = 0, stream: TextIO | None = None,
                 tty: bool | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        self.label = label
        self.total = int(total)
        self.done = int(done)
        self.failed = 0
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.clock = clock
        self._t0 = clock()
        self._done0 = self.done
        self._next_refresh = 0.0
        self._next_log = LOG_FRACTION
        self._width = 0

    def start(self) -> None:
        """Start the rate and ETA clock now (when the runs start, after the cluster)."""
        self._t0 = self.clock()
        self._done0 = self.done

    def line(self) -> str:
        """The progress text."""
        frac = self.done / self.total if self.total else 1.0
        wall = self.clock() - self._t0
        new = self.done - self._done0
        rate = new / wall if wall > 0 and new > 0 else None
        eta = (self.total - self.done) / rate if rate else None
        bar = "#" * int(BAR_WIDTH * frac)
        width = len(str(self.total))
        parts = [self.label, f"[{bar:-<{BAR_WIDTH}}]", f"{self.done:>{width}}/{self.total} runs"]
        if self.failed:
            parts.append(f"{self.failed} failed")
        parts += [f"{rate:.2f} runs/s" if rate else "- runs/s", f"ETA {format_duration(eta)}"]
        return "  ".join(parts)

    def update(self, done: int = 1, failed: int = 0, force: bool = False) -> None:
        """Count ``done`` more finished runs (``failed`` of them failed); redraw when due."""
        self.done += done
        self.failed += failed
        now = self.clock()
        if self.tty:
            if force or now >= self._next_refresh or self.done == self.total:
                self._next_refresh = now + REFRESH_S
                text = self.line()
                self.stream.write("\r" + text + " " * max(0, self._width - len(text)))
                self._width = len(text)
                self.stream.flush()
            return
        frac = self.done / self.total if self.total else 1.0
        if force or frac + 1e-12 >= self._next_log:
            while self._next_log <= frac + 1e-12:
                self._next_log += LOG_FRACTION
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def message(self, text: str) -> None:
        """Print a line without breaking the progress line."""
        if self.tty and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self._width = 0
        self.stream.write(text + "\n")
        self.stream.flush()
        if self.tty:
            self.update(0, force=True)

    def finish(self) -> None:
        """End the in-place line so what follows starts on a new line."""
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


__all__ = ["RunProgress"]
