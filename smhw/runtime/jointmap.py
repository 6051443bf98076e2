"""The joint map: model joint angles <-> servo goals, with the limits enforced in servo space.

Each servo drives one model joint, or several through a coupling (a tendon finger: the servo angle
is ``s = sum_i c_i q_i``); joints no servo drives stay virtual. A servo angle becomes ticks through
its calibration (:class:`smhw.calibration.data.ServoCalibration`, the one definition of
angle <-> ticks; the map only caches that affine function as two numbers per servo).

:class:`GoalLimiter` is the last step before the wire: a goal outside the servo's safe range
(its calibrated range, the image of its joints' limits, and the servo's own EEPROM position
limits) or one that would move faster than the servo's velocity limit is never written; it is
clamped, and the clamp is counted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from smhw.model.chains import Body
from smhw.model.layout import pack_body
from smhw.runtime.config import Servo, joint_limit_image

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
BOOL = NDArray[np.bool_]


def joint_index(body: Body) -> dict[tuple[str, str], int]:
    """Global position of each (chain, joint) in the controller's joint vectors."""
    offsets = pack_body(body).offsets
    return {
        (c.name, j.name): o + k
        for c, o in zip(body.chains, offsets, strict=True)
        for k, j in enumerate(c.joints)
    }


class JointMap:
    """Coupling matrix, calibration and safe ranges of a puppet's servos (in the order given)."""

    def __init__(self, body: Body, servos: Sequence[Servo]) -> None:
        self.body = body
        self.servos = tuple(servos)
        index = joint_index(body)
        self.n_joints = len(index)
        n = len(self.servos)
        self.coupling = np.zeros((n, self.n_joints))
        """C: servo angles = C @ joint angles (rows have disjoint supports: a joint has one servo)."""
        for i, s in enumerate(self.servos):
            for chain, joint, c in s.joints:
                self.coupling[i, index[(chain, joint)]] = c
        self._norm2 = np.sum(self.coupling**2, axis=1)
        self.driven = np.any(self.coupling != 0.0, axis=0)
        """Joints some servo drives (the others are virtual)."""
        cal = [s.calibration for s in self.servos]
        self.tick0 = np.array([c.ticks(0.0) for c in cal])
        self.ticks_per_rad = np.array([c.ticks(1.0) - c.ticks(0.0) for c in cal])
        lo = np.empty(n)
        hi = np.empty(n)
        for i, s in enumerate(self.servos):
            a, b = joint_limit_image(body, s)
            t1, t2 = sorted(
                (self.tick0[i] + self.ticks_per_rad[i] * a, self.tick0[i] + self.ticks_per_rad[i] * b)
            )
            lo[i] = max(float(cal[i].range_min), t1)
            hi[i] = min(float(cal[i].range_max), t2)
        self.lo = np.ceil(lo - 1e-9).astype(np.int64)
        """Lowest tick a goal may be (inclusive)."""
        self.hi = np.floor(hi + 1e-9).astype(np.int64)
        """Highest tick a goal may be (inclusive)."""
        self.max_ticks_per_s = np.array(
            [abs(self.ticks_per_rad[i]) * s.max_velocity for i, s in enumerate(self.servos)]
        )

    def __len__(self) -> int:
        return len(self.servos)

    def narrow(self, i: int, lo: int, hi: int) -> None:
        """Narrow servo ``i``'s safe range to what its EEPROM position limits accept."""
        self.lo[i] = max(self.lo[i], lo)
        self.hi[i] = min(self.hi[i], hi)

    # ---- conversions ------------------------------------------------------------------------

    def servo_angles(self, q: F64) -> F64:
        """Servo angles (rad) for joint angles ``q`` (global joint order)."""
        out: F64 = self.coupling @ q
        return out

    def ticks(self, s: F64) -> F64:
        """Servo angles -> ticks (unrounded, unclamped)."""
        out: F64 = self.tick0 + self.ticks_per_rad * s
        return out

    def angles(self, ticks: F64 | I64) -> F64:
        """Ticks -> servo angles (rad)."""
        out: F64 = (ticks - self.tick0) / self.ticks_per_rad
        return out

    def joints_from_servos(self, q: F64, s: F64, valid: BOOL) -> F64:
        """Joint angles that agree with measured servo angles ``s`` where ``valid``, staying as close
        to ``q`` as possible (a coupled servo's difference is spread in proportion to its coefficients;
        virtual joints and unread servos keep ``q``)."""
        gap = np.where(valid, s - self.coupling @ q, 0.0) / self._norm2
        out: F64 = q + self.coupling.T @ gap
        return out

    def in_range(self, ticks: F64, tolerance: float = 0.0) -> BOOL:
        """Which ticks are inside the safe range, widened by ``tolerance`` rad."""
        slack = tolerance * np.abs(self.ticks_per_rad)
        out: BOOL = (ticks >= self.lo - slack) & (ticks <= self.hi + slack)
        return out


@dataclass
class ClampCounts:
    """How many goals were clamped, per servo."""

    range: I64
    velocity: I64

    @classmethod
    def zeros(cls, n: int) -> ClampCounts:
        return cls(np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64))

    @property
    def total(self) -> int:
        return int(self.range.sum() + self.velocity.sum())


STEP_CACHE = 16
"""How many cycle lengths' velocity limits the limiter keeps."""


class GoalLimiter:
    """Turns wanted goals (ticks) into goals safe to write, remembering what was written last."""

    def __init__(self, jmap: JointMap) -> None:
        self.jmap = jmap
        self.last = np.zeros(len(jmap), dtype=np.int64)
        """The goal last written to each servo (ticks)."""
        self.counts = ClampCounts.zeros(len(jmap))
        self._steps: dict[float, I64] = {}
        """Velocity limit (ticks per cycle) by cycle length: the measured cycle length takes a few
        values a last bit apart, over and over."""
        self._all_active = np.ones(len(jmap), dtype=bool)
        """The ``active`` mask of a cycle in which no servo has failed."""

    def warm_up(self) -> None:
        """Compile the per-cycle kernel now, on scratch arrays: numba compiles (or loads its cache)
        on first use, which can take a second, and that must not happen inside the fixed-rate loop."""
        n = len(self.last)
        i64 = np.zeros(n, dtype=np.int64)
        _limit(np.zeros(n), i64, i64, i64, i64, np.ones(n, dtype=bool), i64.copy(), i64.copy(), i64.copy())

    def reset(self, ticks: I64 | F64) -> I64:
        """Start from the present positions; returns the first goals (pulled into the safe range)."""
        first = np.clip(np.rint(ticks).astype(np.int64), self.jmap.lo, self.jmap.hi)
        self.counts.range += first != np.rint(ticks).astype(np.int64)
        self.last = first.copy()
        return first

    def __call__(self, want: F64, dt: float, active: BOOL | None = None) -> I64:
        """Safe goals for one cycle ``dt`` s after the last; servos not ``active`` keep their last goal.

        A goal that is not a number (NaN, inf: a model gone wrong) keeps the last goal too, and
        counts as a range clamp; cast to ticks it would be INT64_MIN and walk the joint to its low
        limit. For the same reason a finite goal is brought within one tick of the range before
        the cast (beyond 9.2e18 ticks the cast overflows too); it still counts as clamped."""
        jm = self.jmap
        steps = self._steps.get(dt)
        if steps is None:
            if len(self._steps) >= STEP_CACHE:
                self._steps.clear()
            steps = self._steps[dt] = np.maximum(1, np.floor(jm.max_ticks_per_s * dt)).astype(np.int64)
        goal = np.empty(len(self.last), dtype=np.int64)
        _limit(
            np.asarray(want, dtype=np.float64),
            self.last,
            jm.lo,
            jm.hi,
            steps,
            self._all_active if active is None else active,
            self.counts.range,
            self.counts.velocity,
            goal,
        )
        self.last = goal
        return goal


@numba.njit(cache=True, nogil=True)
def _limit(
    want: F64, last: I64, lo: I64, hi: I64, step: I64, active: BOOL, ranged: I64, sped: I64, goal: I64
) -> None:  # pragma: no cover  (compiled: coverage cannot see inside)
    """:meth:`GoalLimiter.__call__`'s work, servo by servo, into ``goal`` and the two clamp counts.

    Compiled because it runs every cycle on a few to a few dozen servos, where a dozen numpy calls
    cost ten times the arithmetic; each step is the same float and integer operation as numpy's
    (no fast-math), so the goals are bit for bit those of the array version."""
    for i in range(want.shape[0]):
        if not active[i]:
            goal[i] = last[i]
            continue
        w = want[i]
        if not np.isfinite(w):
            w = float(last[i])
            ranged[i] += 1
        wanted = np.int64(np.rint(min(max(w, lo[i] - 1), hi[i] + 1)))
        in_range = min(max(wanted, lo[i]), hi[i])
        move = in_range - last[i]
        limited = min(max(move, -step[i]), step[i])
        goal[i] = min(max(last[i] + limited, lo[i]), hi[i])
        if in_range != wanted:
            ranged[i] += 1
        if limited != move:
            sped[i] += 1


def minimum_jerk(u: float) -> float:
    """The minimum-jerk blend 10u³ - 15u⁴ + 6u⁵ of u in [0, 1]: no velocity or acceleration at the ends."""
    u = min(1.0, max(0.0, u))
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


PEAK_SPEED_FACTOR = 1.875
"""Peak speed of a minimum-jerk move is 1.875 x distance / duration."""


def ramp_duration(distance: float, speed: float, shortest: float) -> float:
    """Duration of a minimum-jerk ramp over ``distance`` rad at peak ``speed`` rad/s (>= ``shortest``)."""
    return max(shortest, PEAK_SPEED_FACTOR * abs(distance) / speed if math.isfinite(distance) else shortest)


@dataclass(frozen=True)
class Ramp:
    """A minimum-jerk move from servo angles ``s0`` to ``s1`` over ``length`` s starting at ``t0``;
    ``q0``, ``q1`` are the joint poses it stands for (what the recording shows)."""

    t0: float
    length: float
    s0: F64
    s1: F64
    q0: F64
    q1: F64

    def blend(self, t: float) -> float:
        return minimum_jerk((t - self.t0) / self.length) if self.length > 0 else 1.0

    def servo_angles(self, t: float) -> F64:
        out: F64 = self.s0 + (self.s1 - self.s0) * self.blend(t)
        return out

    def pose(self, t: float) -> F64:
        out: F64 = self.q0 + (self.q1 - self.q0) * self.blend(t)
        return out

    def done(self, t: float) -> bool:
        return t >= self.t0 + self.length - 1e-9
