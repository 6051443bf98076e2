"""The goal limiter's compiled pass against the numpy steps it replaced (58d38f1's
GoalLimiter.__call__, kept here as the oracle): the same goals and the same clamp counts, bit for
bit, for goals inside and outside the range, too fast, not a number, huge, and inactive servos."""

from __future__ import annotations

import numpy as np
import pytest

from smhw.runtime import load_puppet
from smhw.runtime.jointmap import GoalLimiter, JointMap

from .conftest import ARM, SIGNER


class NumpyLimiter:
    """The array version: each step a numpy call over every servo."""

    def __init__(self, jm: JointMap, last: np.ndarray) -> None:
        self.jm = jm
        self.last = last.copy()
        self.range = np.zeros(len(jm), dtype=np.int64)
        self.velocity = np.zeros(len(jm), dtype=np.int64)

    def __call__(self, want: np.ndarray, dt: float, active: np.ndarray | None) -> np.ndarray:
        jm = self.jm
        finite = np.isfinite(want)
        if not finite.all():
            want = np.where(finite, want, self.last)
            self.range += ~finite if active is None else ~finite & active
        wanted = np.rint(np.clip(want, jm.lo - 1, jm.hi + 1)).astype(np.int64)
        in_range = np.clip(wanted, jm.lo, jm.hi)
        step = np.maximum(1, np.floor(jm.max_ticks_per_s * dt)).astype(np.int64)
        move = in_range - self.last
        limited = np.clip(move, -step, step)
        goal = np.clip(self.last + limited, jm.lo, jm.hi)
        if active is not None:
            goal = np.where(active, goal, self.last)
            self.range += (in_range != wanted) & active
            self.velocity += (limited != move) & active
        else:
            self.range += in_range != wanted
            self.velocity += limited != move
        self.last = goal
        return goal


@pytest.mark.parametrize("config", [ARM, SIGNER], ids=["arm", "signer"])
def test_the_compiled_limiter_is_the_numpy_limiter(config: object) -> None:
    puppet = load_puppet(config)  # type: ignore[arg-type]
    jm = JointMap(puppet.body, puppet.servos)
    n = len(jm)
    rng = np.random.default_rng(7)
    fast = GoalLimiter(jm)
    start = fast.reset((jm.lo + jm.hi) / 2.0)
    slow = NumpyLimiter(jm, start)
    mid, span = (jm.lo + jm.hi) / 2.0, (jm.hi - jm.lo).astype(float)
    specials = np.array([np.nan, np.inf, -np.inf, 1e30, -1e30, 9.3e18, -9.3e18])
    for k in range(600):
        want = mid + span * rng.uniform(-0.8, 0.8, n)  # inside and beyond the range
        if k % 5 == 0:
            want = slow.last + rng.normal(0, 3, n)  # small moves, x.5 ticks included
            want[rng.integers(n)] = np.rint(want[0]) + 0.5
        if k % 7 == 0:
            want[rng.integers(n, size=2)] = rng.choice(specials, 2)
        dt = float(rng.choice([0.002, 0.01, 0.01 + 1e-12, 0.05, 1.0]))
        active = None if k % 3 else rng.random(n) < 0.7
        got = fast(want.copy(), dt, None if active is None else active.copy())
        expected = slow(want.copy(), dt, active)
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, expected, err_msg=f"cycle {k}")
        np.testing.assert_array_equal(fast.last, slow.last)
        np.testing.assert_array_equal(fast.counts.range, slow.range, err_msg=f"cycle {k}")
        np.testing.assert_array_equal(fast.counts.velocity, slow.velocity, err_msg=f"cycle {k}")
        assert ((got >= jm.lo) & (got <= jm.hi)).all()
    assert slow.range.sum() > 100 and slow.velocity.sum() > 100  # the clamps really happened
