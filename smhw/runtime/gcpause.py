"""Garbage collection moved out of the control cycle's critical path.

Why: CPython's cyclic collector runs whenever enough container objects have been allocated, in
the middle of whatever the loop is doing, and a pass over a process with numpy, numba and the
SDKs loaded is not short: measured over `smhw play`'s start-up, middle-generation passes took
0.5-1 ms and full ones 20-40 ms, longer than a 500 Hz cycle's slack. During a real-time show the
collector is switched off and everything alive at the start is frozen (``gc.freeze``: the
long-lived objects are never traversed again); the loop collects in the time left after a
cycle's work instead, the youngest generation when at least ``min_slack`` remains, the middle one
on every ``middle_every``-th of those (3-4 µs each on the 500 Hz benchmark). Nothing is leaked:
at the end the collector is switched back on and everything unfrozen.
"""

from __future__ import annotations

import gc


class GcPacer:
    """Collects garbage between cycles rather than during them (only if ``enabled``)."""

    def __init__(self, enabled: bool, *, min_slack: float = 0.4e-3, middle_every: int = 50) -> None:
        self.enabled = enabled
        self.min_slack = min_slack
        self.middle_every = middle_every
        self.collections = 0
        self._was_enabled = True
        self._active = False

    def begin(self) -> None:
        if not self.enabled or self._active:
            return
        self._was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        self._active = True

    def idle(self, slack: float) -> None:
        """The cycle's work is done and ``slack`` seconds remain before the next deadline."""
        if not self._active or slack < self.min_slack:
            return
        self.collections += 1
        gc.collect(1 if self.collections % self.middle_every == 0 else 0)

    def end(self) -> None:
        if not self._active:
            return
        self._active = False
        gc.unfreeze()
        if self._was_enabled:
            gc.enable()
