"""The joint map: coupling, calibration (one definition of angle <-> ticks), limits in servo space."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smhw.runtime import Puppet, load_puppet
from smhw.runtime.jointmap import GoalLimiter, JointMap, joint_index, minimum_jerk, ramp_duration

from .conftest import ARM, SIGNER


@pytest.fixture(scope="module")
def arm_map() -> tuple[Puppet, JointMap]:
    p = load_puppet(ARM)
    return p, JointMap(p.body, p.servos)


def test_ticks_are_the_calibration_files_conversion(arm_map: tuple[Puppet, JointMap]) -> None:
    p, jm = arm_map
    rng = np.random.default_rng(1)
    for _ in range(20):
        s = rng.uniform(-2, 2, len(p.servos))
        ticks = jm.ticks(s)
        for i, servo in enumerate(p.servos):
            assert ticks[i] == pytest.approx(servo.calibration.ticks(float(s[i])), abs=1e-9)
            assert jm.angles(ticks)[i] == pytest.approx(servo.calibration.angle(ticks[i]), abs=1e-12)


def test_a_coupled_servo_turns_by_the_weighted_sum_of_its_joints(arm_map: tuple[Puppet, JointMap]) -> None:
    p, jm = arm_map
    idx = joint_index(p.body)
    q = np.zeros(jm.n_joints)
    q[idx[("grip", "a")]] = 0.4
    q[idx[("grip", "b")]] = 0.6
    q[idx[("arm", "elbow")]] = 1.1
    q[idx[("arm", "roll")]] = 0.7  # virtual: no servo sees it
    s = jm.servo_angles(q)
    names = [x.name for x in p.servos]
    assert s[names.index("grip")] == pytest.approx(0.4 + 0.5 * 0.6)
    assert s[names.index("elbow")] == pytest.approx(1.1)
    assert not jm.driven[idx[("arm", "roll")]]


def test_measured_servo_angles_back_to_joints_change_as_little_as_possible(
    arm_map: tuple[Puppet, JointMap],
) -> None:
    p, jm = arm_map
    idx = joint_index(p.body)
    q = np.linspace(0.1, 0.9, jm.n_joints)
    s = jm.servo_angles(q) + np.array([0.05, -0.02, 0.0, 0.3])
    valid = np.array([True, True, True, True])
    back = jm.joints_from_servos(q, s, valid)
    assert jm.servo_angles(back) == pytest.approx(s)  # consistent with the measurement
    assert back[idx[("arm", "roll")]] == q[idx[("arm", "roll")]]  # virtual joints keep the model's value
    # the coupled servo's 0.3 rad is spread along its coefficients (1, 0.5): the least-norm correction
    da = back[idx[("grip", "a")]] - q[idx[("grip", "a")]]
    db = back[idx[("grip", "b")]] - q[idx[("grip", "b")]]
    assert da / db == pytest.approx(2.0)
    # a servo not read leaves its joints alone
    back2 = jm.joints_from_servos(q, s, np.array([True, False, True, True]))
    assert back2[idx[("arm", "elbow")]] == q[idx[("arm", "elbow")]]


def test_the_safe_range_is_calibration_and_joint_limits_and_eeprom(arm_map: tuple[Puppet, JointMap]) -> None:
    p, _ = arm_map
    jm = JointMap(p.body, p.servos)
    names = [x.name for x in p.servos]
    e = names.index("elbow")  # direction -1, limits 0..150 deg: ticks 2048 - 150 deg .. 2048
    assert jm.hi[e] == 2048
    assert jm.lo[e] == math.ceil(2048 - math.radians(150) / p.servo("elbow").calibration.rad_per_tick - 1e-9)
    g = names.index("grip")  # 0..90 deg + 0.5 x 0..90 deg = 0..135 deg of servo angle
    assert jm.lo[g] == 2048
    assert jm.hi[g] == math.floor(2048 + math.radians(135) / p.servo("grip").calibration.rad_per_tick + 1e-9)
    jm.narrow(e, 1500, 1900)
    assert (jm.lo[e], jm.hi[e]) == (1500, 1900)


@settings(max_examples=60, deadline=None)
@given(
    wants=st.lists(
        st.lists(st.floats(-20000, 20000, allow_nan=False), min_size=4, max_size=4), min_size=1, max_size=30
    ),
    dt=st.floats(0.001, 0.05),
)
def test_no_goal_ever_leaves_the_safe_range_or_moves_faster_than_allowed(
    arm_map: tuple[Puppet, JointMap], wants: list[list[float]], dt: float
) -> None:
    _, jm = arm_map
    lim = GoalLimiter(jm)
    last = lim.reset(np.full(4, 2048.0) - np.array([0, 100, 0, 0]))
    step = np.maximum(1, np.floor(jm.max_ticks_per_s * dt))
    for w in wants:
        goal = lim(np.array(w), dt)
        assert np.all(goal >= jm.lo) and np.all(goal <= jm.hi)
        assert np.all(np.abs(goal - last) <= step)
        last = goal


def test_clamps_are_counted_and_inactive_servos_keep_their_goal(arm_map: tuple[Puppet, JointMap]) -> None:
    _, jm = arm_map
    lim = GoalLimiter(jm)
    lim.reset(np.array([2048.0, 1900.0, 2048.0, 2100.0]))
    want = np.array([100000.0, 1900.0, 2049.0, 2100.0])  # servo 0 far out of range
    g = lim(want, 0.01)
    assert lim.counts.range[0] == 1 and lim.counts.velocity[0] == 1
    assert lim.counts.range[1:].sum() == 0
    assert g[2] == 2049
    g2 = lim(np.array([2048.0, 1000.0, 2048.0, 2100.0]), 0.01, active=np.array([True, False, True, True]))
    assert g2[1] == 1900  # inactive: unchanged, not counted
    assert lim.counts.velocity[1] == 0


def test_a_goal_that_is_not_a_number_holds_the_last_one(arm_map: tuple[Puppet, JointMap]) -> None:
    """NaN cast to ticks is INT64_MIN: clamped, it would walk the servo to its low limit."""
    _, jm = arm_map
    lim = GoalLimiter(jm)
    lim.reset(np.array([2048.0, 1900.0, 2048.0, 2100.0]))
    g = lim(np.array([np.nan, 1900.0, np.inf, 2101.0]), 0.01)
    assert g.tolist() == [2048, 1900, 2048, 2101]
    assert lim.counts.range.tolist() == [1, 0, 1, 0] and lim.counts.velocity.sum() == 0
    g = lim(np.array([-np.inf, np.nan, 2049.0, 2101.0]), 0.01, active=np.array([True, False, True, True]))
    assert g.tolist() == [2048, 1900, 2049, 2101]
    assert lim.counts.range.tolist() == [2, 0, 1, 0]  # the inactive servo is not counted


def test_minimum_jerk_starts_and_ends_at_rest() -> None:
    assert minimum_jerk(0.0) == 0.0 and minimum_jerk(1.0) == 1.0 and minimum_jerk(0.5) == 0.5
    h = 1e-6
    for u in (0.0, 1.0):
        lo, hi = max(0.0, u - h), min(1.0, u + h)
        assert abs(minimum_jerk(hi) - minimum_jerk(lo)) / (hi - lo) < 1e-4
    # peak speed 1.875 x distance / duration at the middle
    assert (minimum_jerk(0.5 + h) - minimum_jerk(0.5 - h)) / (2 * h) == pytest.approx(1.875, rel=1e-6)
    assert ramp_duration(1.0, 0.5, 0.2) == pytest.approx(3.75)
    assert ramp_duration(0.01, 0.5, 0.2) == 0.2


def test_the_signer_rest_pose_is_inside_every_safe_range() -> None:
    p = load_puppet(SIGNER)
    jm = JointMap(p.body, p.servos)
    rest = np.concatenate([c.rest for c in p.body.chains])
    ticks = jm.ticks(jm.servo_angles(rest))
    assert np.all(jm.in_range(ticks))
    assert np.all(jm.lo < jm.hi)


def test_a_huge_finite_goal_moves_toward_its_own_side(arm_map: tuple[Puppet, JointMap]) -> None:
    """Beyond 9.2e18 ticks the cast to int64 overflows to INT64_MIN as NaN does: +1e30 must move
    the servo up (velocity-limited), not down."""
    _, jm = arm_map
    lim = GoalLimiter(jm)
    last = lim.reset(np.array([2048.0, 1900.0, 2048.0, 2100.0]))
    g = lim(np.array([1e30, -1e30, 2048.0, 2100.0]), 0.01)
    assert g[0] > last[0] and g[1] < last[1]
    assert lim.counts.range.tolist() == [1, 1, 0, 0] and lim.counts.velocity.tolist() == [1, 1, 0, 0]


def test_the_warm_up_compiles_what_a_cycle_calls(arm_map: tuple[Puppet, JointMap]) -> None:
    """numba compiles the limiter's kernel on first use (most of a second, cold): the session's
    warm-up before the loop must compile the very specialization the cycles call."""
    from smhw.runtime.jointmap import _limit

    _, jm = arm_map
    lim = GoalLimiter(jm)
    lim.warm_up()
    compiled = list(_limit.signatures)
    assert compiled
    lim.reset(np.array([2048.0, 1900.0, 2048.0, 2100.0]))
    lim(np.array([2050.0, 1900.0, 2048.0, 2100.0]), 0.01)
    lim(np.array([2050.0, 1900.0, 2048.0, 2100.0]), 0.01, active=np.array([True, False, True, True]))
    assert list(_limit.signatures) == compiled
