"""Following a servo's Present Position while a hand moves it: unwrapping, extremes, direction.

Pure bookkeeping on readings (ticks), no bus: the calibration flow feeds each sample in and asks
for the result. A Feetech STS servo reports its position modulo one turn (4095 -> 0 when the
shaft passes the wrap point), so consecutive readings are unwrapped by taking the shorter way
round; other servos count on (Dynamixel X, 4-byte positions) or stop at their ends (AX, SCS), and
their readings are taken as they are. Sampling at tens of Hz, a hand cannot turn a shaft half a
turn between two samples, so the shorter way is always the way it went.
"""

from __future__ import annotations

from dataclasses import dataclass


class Track:
    """One servo's readings as one continuous value, starting from its first reading.

    ``wrap``: the reading wraps modulo this many ticks (None: it never wraps). ``value`` is in the
    same tick space as the first reading, extended beyond the wrap instead of jumping.
    """

    def __init__(self, first: int, wrap: int | None = None) -> None:
        self.wrap = wrap
        self.raw = int(first)
        self.value = int(first)
        self.lo = self.hi = self.value
        self.samples = 1
        self.recording = True
        """The extremes follow the readings (the range step); False: they are kept as they are."""

    def feed(self, raw: int) -> int:
        """Take the next reading; returns the unwrapped value."""
        raw = int(raw)
        step = raw - self.raw
        if self.wrap:
            half = self.wrap // 2
            step = (step + half) % self.wrap - half
        self.raw = raw
        self.value += step
        self.samples += 1
        if not self.recording:
            return self.value
        if self.value < self.lo:
            self.lo = self.value
        elif self.value > self.hi:
            self.hi = self.value
        return self.value

    def restart_extremes(self) -> None:
        """Forget the extremes so far: the range is recorded from here (the reference pose) on."""
        self.lo = self.hi = self.value
        self.recording = True

    def stop_extremes(self) -> None:
        """Keep the extremes as they are: the range is what the range step swept, and later motion
        (the direction step's small move) is not range."""
        self.recording = False

    @property
    def span(self) -> int:
        return self.hi - self.lo


@dataclass
class DirectionCheck:
    """Which way the ticks went when the user moved a joint in its positive direction.

    ``start`` is the unwrapped reading when the check began; ``ahead``/``back`` are the furthest
    the reading went above and below it.
    """

    start: int
    ahead: int = 0
    back: int = 0

    def feed(self, value: int) -> None:
        d = value - self.start
        if d > self.ahead:
            self.ahead = d
        elif -d > self.back:
            self.back = -d

    def verdict(self, min_ticks: int) -> tuple[int | None, str]:
        """(+1 or -1, "") when the move was clearly one way; (None, why) when it was not.

        Clear means at least ``min_ticks`` one way and less than a third of that the other way,
        so a wobble or a move there and back is reported, not guessed.
        """
        big, small = max(self.ahead, self.back), min(self.ahead, self.back)
        if big < min_ticks:
            return None, f"it moved only {big} ticks (at least {min_ticks} needed)"
        if small * 3 > big:
            return None, f"it moved both ways ({self.ahead} ticks up, {self.back} down)"
        return (1 if self.ahead > self.back else -1), ""
