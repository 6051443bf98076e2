"""Clocks for the simulated bus: virtual (in-process, deterministic) or monotonic (real time).

The bus never reads the time itself: every event carries its time, and the clock only says what
"now" is for whoever waits. In process, time moves only when a reader waits (``advance_to``), so
minutes of bus traffic take as long as the Python that processes them.
"""

from __future__ import annotations

import math
import numbers
import time
from typing import Protocol

from smhw.errors import SmhwError


class ClockError(SmhwError, ValueError):
    """A step of virtual time that cannot be: backwards, or not a finite number of seconds."""


class Clock(Protocol):
    def now(self) -> float: ...


class VirtualClock:
    """Seconds that advance only when told to; never goes backwards."""

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def advance_to(self, t: float) -> None:
        if t > self._t:
            self._t = float(t)

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds pass: a finite number >= 0 (checked first, so a bad one changes nothing)."""
        if isinstance(dt, bool) or not isinstance(dt, numbers.Real) or not math.isfinite(dt) or dt < 0:
            raise ClockError(f"dt must be a finite number of seconds >= 0, not {dt!r}")
        self._t += float(dt)


class MonotonicClock:
    """Real seconds since the clock was made (``time.monotonic``)."""

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._t0
