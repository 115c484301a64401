"""Live progress of a run on the terminal (ROS-free).

On a terminal one line is rewritten in place about four times a second::

    sim  1234.5/5400.0 s  22.9%  35.2x  ETA 1m58s  cycle 3 step 7/16 turn  radial 0.0123 nmi

Elsewhere (a log file, a test's captured output) a plain line is printed at every
10 % of the simulated duration, so logs stay short.
"""
from __future__ import annotations

import math
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import TextIO

#: Terminal refresh period [s] and the wall span of the speed average [s].
REFRESH_S = 0.25
SPEED_SPAN_S = 3.0
#: Non-terminal output: one line per this fraction of the duration.
LOG_FRACTION = 0.1


def format_duration(seconds: float | None) -> str:
    """``95`` -> ``1m35s``; ``3725`` -> ``1h02m``; None/inf -> ``--``."""
    if seconds is None or not math.isfinite(seconds) or seconds < 0:
        return "--"
    s = int(round(seconds))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    if s < 86400:
        return f"{s // 3600}h{(s % 3600) // 60:02d}m"
    return f"{s // 86400}d{(s % 86400) // 3600:02d}h"


class Progress:
    """Progress display of one run.

    Parameters
    ----------
    total_s : float
        Simulated duration of the run [s].
    stream : text stream
        Where to write (default stderr, so stdout keeps only the summary).
    tty : bool, optional
        Rewrite one line in place; default: whether ``stream`` is a terminal.
    clock : callable
        Wall clock in seconds (monotonic); for tests.
    """

    def __init__(self, total_s: float, stream: TextIO | None = None, tty: bool | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.total_s = float(total_s)
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.clock = clock
        self._hist: deque[tuple[float, float]] = deque()
        self._next_refresh = 0.0
        self._next_log_fraction = LOG_FRACTION
        self._last_logged: float | None = None
        self._width = 0

    def speed(self) -> float | None:
        """Simulated seconds per wall second over the last few wall seconds."""
        if len(self._hist) < 2:
            return None
        (w0, s0), (w1, s1) = self._hist[0], self._hist[-1]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else None

    def line(self, sim_s: float, where: str = "", radial_nmi: float | None = None) -> str:
        """The progress text for simulated time ``sim_s``."""
        frac = sim_s / self.total_s if self.total_s > 0 else 1.0
        v = self.speed()
        eta = (self.total_s - sim_s) / v if v and v > 0 else None
        parts = [f"sim {sim_s:9.1f}/{self.total_s:.1f} s", f"{100 * frac:5.1f}%",
                 f"{v:6.1f}x" if v is not None else "     -x", f"ETA {format_duration(eta):>6}"]
        if where:
            parts.append(where)
        parts.append("radial " + (f"{radial_nmi:.4f} nmi" if radial_nmi is not None
                                  and math.isfinite(radial_nmi) else "-"))
        return "  ".join(parts)

    def update(self, sim_s: float, where: str | Callable[[], str] = "",
               radial_nmi: float | None = None, force: bool = False) -> None:
        """Record progress; redraw when due. ``where`` (text or a callable giving it, e.g.
        the gimbal step) is only evaluated when a line is written."""
        now = self.clock()
        self._hist.append((now, sim_s))
        while len(self._hist) > 2 and now - self._hist[0][0] > SPEED_SPAN_S:
            self._hist.popleft()
        if self.tty:
            if not force and now < self._next_refresh:
                return
            self._next_refresh = now + REFRESH_S
            text = self.line(sim_s, where() if callable(where) else where, radial_nmi)
            pad = max(0, self._width - len(text))
            self.stream.write("\r" + text + " " * pad)
            self._width = len(text)
            self.stream.flush()
            return
        frac = sim_s / self.total_s if self.total_s > 0 else 1.0
        if force and sim_s == self._last_logged:
            return  # that line is out already
        if force or frac + 1e-12 >= self._next_log_fraction:
            self._last_logged = sim_s
            while self._next_log_fraction <= frac + 1e-12:
                self._next_log_fraction += LOG_FRACTION
            self.stream.write(self.line(sim_s, where() if callable(where) else where,
                                        radial_nmi) + "\n")
            self.stream.flush()

    def message(self, text: str) -> None:
        """Print a line without breaking the progress line."""
        if self.tty and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self._width = 0
        self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        """End the in-place line (terminal) so what follows starts on a new line."""
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


def gimbal_where(schedule: object, n_steps: int | None = None) -> Callable[[int], str]:
    """``t_ns -> 'cycle 3 step 7/16 turn'`` from a turntable schedule (its ``state``)."""
    steps = n_steps if n_steps is not None else len(getattr(schedule, "steps", ()) or ())

    def where(t_ns: int) -> str:
        s = schedule.state([int(t_ns)])  # type: ignore[attr-defined]
        step = int(s.step[0])
        if step == 0:
            return "no rotation"
        phase = "turn" if int(s.phase[0]) == 1 else "stop"
        return f"cycle {int(s.cycle[0])} step {step}/{steps} {phase}"
    return where


__all__ = ["Progress", "format_duration", "gimbal_where"]
