"""The fixed-rate schedule: absolute deadlines, overruns counted and skipped, timing statistics.

Cycle ``k`` is due at ``start + k * period``; waiting always targets an absolute deadline, so a late
wake-up never shifts the ones after it. When a cycle's work runs past the next deadline, that is an
overrun: it is counted, and the schedule skips ahead to the next deadline still in the future
(the missed ones are not run late). Each cycle's actual period (time since the previous cycle
started) and lateness (start minus deadline) are kept for the summary and the recording.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smhw.runtime.clock import Clock


@dataclass(frozen=True)
class TimingSummary:
    """Period statistics of a run (s)."""

    cycles: int
    overruns: int
    """Cycles whose work ran past the next deadline."""
    skipped: int
    """Deadlines skipped because of overruns."""
    period: float
    """The nominal period."""
    p50_error: float
    """Median |actual period - nominal period|."""
    p99_error: float
    max_error: float
    max_late: float
    """Largest lateness of a cycle's start behind its deadline."""
    mean_work: float
    """Mean time from a cycle's start to the end of its work."""
    max_work: float

    @property
    def overrun_fraction(self) -> float:
        return self.overruns / self.cycles if self.cycles else 0.0


class Ticker:
    """Deadlines on ``clock`` every ``period`` s from the first :meth:`wait`."""

    def __init__(self, clock: Clock, period: float) -> None:
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, not {period}")
        self.clock = clock
        self.period = period
        self.start: float | None = None
        self.k = -1
        """Index of the current cycle (its deadline is start + k * period)."""
        self.overruns = 0
        self.skipped = 0
        self._periods = _Series()
        self._late = _Series()
        self._work = _Series()
        self._last_start: float | None = None
        self.last_period = math.nan
        """Actual period of the current cycle (NaN for the first)."""

    def deadline(self, k: int) -> float:
        assert self.start is not None
        return self.start + k * self.period

    def wait(self) -> int:
        """Wait for the next cycle's deadline; returns its index (cycles skipped by overruns are not run)."""
        clock = self.clock
        if self.start is None:
            self.start = clock.now()
            self.k = 0
        else:
            now = clock.now()
            if self._last_start is not None:
                self._work.add(now - self._last_start)
            nxt = self.k + 1
            if now > self.deadline(nxt):
                self.overruns += 1
                ahead = math.ceil((now - self.start) / self.period - 1e-9)
                self.skipped += max(0, ahead - nxt)
                nxt = max(nxt, ahead)
            clock.sleep_until(self.deadline(nxt))
            self.k = nxt
        began = clock.now()
        self._late.add(began - self.deadline(self.k))
        if self._last_start is not None:
            self.last_period = began - self._last_start
            self._periods.add(self.last_period)
        self._last_start = began
        return self.k

    def finish(self) -> None:
        """Account for the last cycle's work (call after it)."""
        if self._last_start is not None:
            self._work.add(self.clock.now() - self._last_start)
            self._last_start = None

    def summary(self) -> TimingSummary:
        err = np.abs(self._periods.values() - self.period)
        work = self._work.values()
        late = self._late.values()
        return TimingSummary(
            cycles=len(self._late),
            overruns=self.overruns,
            skipped=self.skipped,
            period=self.period,
            p50_error=float(np.percentile(err, 50)) if err.size else 0.0,
            p99_error=float(np.percentile(err, 99)) if err.size else 0.0,
            max_error=float(err.max()) if err.size else 0.0,
            max_late=float(late.max()) if late.size else 0.0,
            mean_work=float(work.mean()) if work.size else 0.0,
            max_work=float(work.max()) if work.size else 0.0,
        )


class _Series:
    """A growing float array in fixed blocks: adding a sample never copies the earlier ones, so a
    long show has no pause when its history outgrows a block (doubling one array would copy it
    all, tens of milliseconds after hours at 500 Hz)."""

    BLOCK = 1 << 16

    def __init__(self) -> None:
        self._blocks: list[NDArray[np.float64]] = [np.empty(self.BLOCK)]
        self._i = 0  # next free slot in the last block
        self._n = 0

    def add(self, x: float) -> None:
        if self._i == self.BLOCK:
            self._blocks.append(np.empty(self.BLOCK))
            self._i = 0
        self._blocks[-1][self._i] = x
        self._i += 1
        self._n += 1

    def __len__(self) -> int:
        return self._n

    def values(self) -> NDArray[np.float64]:
        out: NDArray[np.float64] = np.concatenate([*self._blocks[:-1], self._blocks[-1][: self._i]])
        return out
