"""Gait timing and pace: when each foot lands and leaves the ground within a gait cycle, and the
steady walk's speed, step length and cadence.

A foot's contact is a sequence of transitions: a heel strike (air -> ground, the world's
``contact`` event) and a foot-off (ground -> air, ``liftoff``). For each cycle of a foot, from one
of its heel strikes to the next, the landmarks of motor-science.md §4.4 are measured as fractions
of the cycle: the opposite foot's foot-off and contact, this foot's foot-off (the end of its
stance) and the time both feet are on the ground (double support: the initial period, from this
foot's strike to the opposite foot-off, and the terminal one, from the opposite contact to this
foot's foot-off).

Pace is measured on the same cycles, so the start from standing and the stop are left out: the
stride is how far the foot's heel moved from one strike to the next, the step how far ahead of it
the opposite heel landed, the speed the stride over the cycle's duration. motor-science.md gives
no reference for speed, step length or cadence, so they are reported without a band.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

BANDS: dict[str, tuple[float, float]] = {
    "double_support": (0.20, 0.25),
    "opposite_foot_off": (0.10, 0.16),
    "opposite_foot_contact": (0.45, 0.55),
    "foot_off": (0.60, 0.65),
}
"""Fractions of the cycle, from motor-science.md §4.4: double support about 25 % in total, in two
periods of about 10-12 % (20-25 %); opposite foot-off 10-16 %; opposite foot contact about 50 %
(the +-5 % tolerance is ours: §4.4 gives no range); foot-off (end of stance) about 60-65 %."""

SOURCES = {
    "double_support": "motor-science.md §4.4: about 25 % in total, two periods of about 10-12 %",
    "opposite_foot_off": "motor-science.md §4.4: about 10-16 %",
    "opposite_foot_contact": "motor-science.md §4.4: about 50 % (the +-5 % tolerance is smhw's)",
    "foot_off": "motor-science.md §4.4: stance 0-60 %, foot-off about 60-65 %",
}
"""Where each band comes from, for the reports."""


class FootTrack:
    """One foot's contact transitions, taken sample by sample (:meth:`add`): the one place a heel
    strike (contact 0 -> 1) and a foot-off (1 -> 0) are told from the contact stream, for the gait
    timing here and the joint curves' cycles (:class:`smhw.motor.gait.GaitCycles` takes its strikes
    from its track). Only the transitions are kept, so a walk of any length costs a few numbers per
    step."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.initially_on: bool | None = None
        """Contact at the first sample (None before it)."""
        self.strikes: list[float] = []
        """Heel strikes: times where the contact goes from 0 to 1."""
        self.strike_x: list[float] = []
        """The heel's forward position (m) at each strike."""
        self.offs: list[float] = []
        """Foot-offs: times where the contact goes from 1 to 0."""
        self._on: bool | None = None

    def add(self, t: float, contact: float, x: float = math.nan) -> bool:
        """One sample: the foot's contact (1 on the ground, 0 in the air) and heel position (m).
        True when it is a heel strike (the first sample never is: nothing came before it)."""
        on = contact > 0.5
        struck = False
        if self._on is None:
            self.initially_on = on
        elif on and not self._on:
            self.strikes.append(t)
            self.strike_x.append(x)
            struck = True
        elif self._on and not on:
            self.offs.append(t)
        self._on = on
        return struck

    def on_at(self, t: float) -> bool:
        """On the ground at ``t`` (a transition at ``t`` counts as done; a strike and a foot-off
        at one instant leave it on). ``strikes`` and ``offs`` are in time order: a bisection each,
        not a pass over the whole walk (this is asked several times a cycle)."""
        s = bisect.bisect_right(self.strikes, t)
        o = bisect.bisect_right(self.offs, t)
        if not s and not o:
            return bool(self.initially_on)
        if not o:
            return True
        if not s:
            return False
        return self.strikes[s - 1] >= self.offs[o - 1]

    def on_intervals(self, start: float, end: float) -> list[tuple[float, float]]:
        """The parts of [start, end) the foot is on the ground."""
        inside = slice(bisect.bisect_right(self.strikes, start), bisect.bisect_left(self.strikes, end))
        offs = slice(bisect.bisect_right(self.offs, start), bisect.bisect_left(self.offs, end))
        changes = sorted([(s, True) for s in self.strikes[inside]] + [(o, False) for o in self.offs[offs]])
        out = []
        on = self.on_at(start)
        since = start
        for when, state in changes:  # start < when < end, in time order
            if state == on:
                continue
            if on:
                out.append((since, when))
            on, since = state, when
        if on:
            out.append((since, end))
        return out


def _first_index(times: list[float], start: float, end: float) -> int | None:
    """The index of the first of ``times`` (in time order) in [start, end), or None."""
    i = bisect.bisect_left(times, start)
    return i if i < len(times) and times[i] < end else None


def _first(times: list[float], start: float, end: float) -> float:
    i = _first_index(times, start, end)
    return math.nan if i is None else times[i]


def _overlap(a: list[tuple[float, float]], b: list[tuple[float, float]]) -> float:
    return sum(max(0.0, min(a1, b1) - max(a0, b0)) for a0, a1 in a for b0, b1 in b)


@dataclass(frozen=True)
class CycleTiming:
    """One cycle of a foot, heel strike to heel strike; landmarks as fractions of the cycle
    (NaN when the cycle has no such event)."""

    start: float
    end: float
    opposite_foot_off: float
    opposite_foot_contact: float
    foot_off: float
    double_support: float
    """Both feet on the ground, in total."""
    initial_double_support: float
    """From this foot's strike until the opposite foot leaves (0 if it was already in the air)."""
    terminal_double_support: float
    """From the opposite foot's contact until this foot leaves (0 if it left first)."""
    stride_m: float
    """This foot's heel, strike to strike."""
    step_m: float
    """The opposite heel's strike ahead of this foot's strike (NaN without one)."""

    @property
    def duration(self) -> float:
        return self.end - self.start


MEASURES = ("opposite_foot_off", "opposite_foot_contact", "foot_off", "double_support")


@dataclass
class GaitTiming:
    """The timing and pace of one foot's cycles, against :data:`BANDS`."""

    foot: str
    opposite: str
    cycles: list[CycleTiming] = field(default_factory=list)

    def mean(self, measure: str) -> float:
        values = [getattr(c, measure) for c in self.cycles]
        return float(np.mean(values)) if values else math.nan

    def spread(self, measure: str) -> tuple[float, float]:
        values = [getattr(c, measure) for c in self.cycles]
        return (float(np.min(values)), float(np.max(values))) if values else (math.nan, math.nan)

    def within(self, measure: str) -> bool:
        """The mean over the cycles is inside the band (NaN, a missing event, is not)."""
        lo, hi = BANDS[measure]
        return lo <= self.mean(measure) <= hi

    @property
    def passed(self) -> bool:
        return bool(self.cycles) and all(self.within(m) for m in BANDS)

    @property
    def cadence(self) -> float:
        """Steps per minute (two per cycle)."""
        return 120.0 / self.mean("duration") if self.cycles else math.nan

    @property
    def speed(self) -> float:
        """m/s over the steady cycles: their strides over their durations."""
        if not self.cycles:
            return math.nan
        return float(sum(c.stride_m for c in self.cycles) / sum(c.duration for c in self.cycles))

    def as_json(self) -> dict[str, Any]:
        """Each measure's mean over the cycles (what the band is checked on) at the top level; the
        range over single cycles, the two double-support periods and the pace beside them."""

        def r(v: float, n: int = 4) -> float | None:
            return None if math.isnan(v) else round(v, n)

        return {
            "foot": self.foot,
            "cycles": len(self.cycles),
            **{m: r(self.mean(m)) for m in MEASURES},
            "outside_band": [m for m in MEASURES if not self.within(m)],
            "single_cycles": {f"{m}_range": [r(v) for v in self.spread(m)] for m in MEASURES},
            "initial_double_support": r(self.mean("initial_double_support")),
            "terminal_double_support": r(self.mean("terminal_double_support")),
            "pace": {
                "speed_m_s": r(self.speed, 3),
                "stride_m": r(self.mean("stride_m"), 3),
                "step_m": r(self.mean("step_m"), 3),
                "cadence_steps_min": r(self.cadence, 1),
                "cycle_s": r(self.mean("duration"), 3),
            },
            "passed": self.passed,
        }


def measure(foot: FootTrack, opposite: FootTrack, skip: int = 1) -> GaitTiming:
    """The cycles of ``foot`` (its heel strikes, the first ``skip`` cycles left out, as
    :func:`smhw.motor.gait.analyse` does) timed against ``opposite``."""
    out = GaitTiming(foot.name, opposite.name)
    pairs = list(itertools.pairwise(range(len(foot.strikes))))[skip:]
    for i, k in pairs:
        a, b = foot.strikes[i], foot.strikes[k]
        span = b - a
        opp_off = _first(opposite.offs, a, b)
        opp_on = _first(opposite.strikes, a, b)
        off = _first(foot.offs, a, b)
        both = _overlap(foot.on_intervals(a, b), opposite.on_intervals(a, b))
        initial = (opp_off - a) if opposite.on_at(a) and not math.isnan(opp_off) else 0.0
        terminal = max(0.0, off - opp_on) if not (math.isnan(off) or math.isnan(opp_on)) else 0.0
        j = _first_index(opposite.strikes, a, b)
        step = opposite.strike_x[j] - foot.strike_x[i] if j is not None else math.nan
        out.cycles.append(
            CycleTiming(
                a,
                b,
                (opp_off - a) / span,
                (opp_on - a) / span,
                (off - a) / span,
                both / span,
                initial / span,
                terminal / span,
                foot.strike_x[k] - foot.strike_x[i],
                step,
            )
        )
    return out


def measure_feet(tracks: Mapping[str, FootTrack], skip: int = 1) -> list[GaitTiming]:
    """Each foot of a two-footed walk timed against the other (nothing for any other number of feet)."""
    if len(tracks) != 2:
        return []
    ta, tb = tracks.values()
    return [measure(ta, tb, skip), measure(tb, ta, skip)]


def steady_pace(timings: Sequence[GaitTiming]) -> dict[str, float | None]:
    """The steady walk over every foot's cycles: speed (m/s: strides over their durations), mean
    stride and step (m) and cadence (steps/min); None where there is no cycle or no step."""
    cycles = [c for t in timings for c in t.cycles]
    if not cycles:
        return {"speed_m_s": None, "stride_m": None, "step_m": None, "cadence_steps_min": None}
    duration = sum(c.duration for c in cycles)
    steps = [c.step_m for c in cycles if not math.isnan(c.step_m)]
    return {
        "speed_m_s": round(sum(c.stride_m for c in cycles) / duration, 3),
        "stride_m": round(sum(c.stride_m for c in cycles) / len(cycles), 3),
        "step_m": round(sum(steps) / len(steps), 3) if steps else None,
        "cadence_steps_min": round(120.0 * len(cycles) / duration, 1),
    }
