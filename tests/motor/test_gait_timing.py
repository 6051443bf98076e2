"""Gait timing and pace (smhw.motor.gaittiming) on synthetic contact sequences whose double
support, foot-offs, strides and steps are known."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import ArrayLike

from smhw.motor import gaittiming as gt

DT = 0.001


def _track(name: str, t: ArrayLike, contact: ArrayLike, x: ArrayLike | None = None) -> gt.FootTrack:
    """A foot's track fed one sample at a time, as a walk feeds it."""
    tt = np.asarray(t, dtype=float)
    xx = np.full(tt.shape, math.nan) if x is None else np.asarray(x, dtype=float)
    out = gt.FootTrack(name)
    for row in np.column_stack([tt, np.asarray(contact, dtype=float), xx]).tolist():
        out.add(*row)
    return out


def _walk(
    period: float, stance: float, cycles: int = 6, stride: float = 1.3, shift: float = 0.5
) -> dict[str, gt.FootTrack]:
    """Two feet, each on the ground for ``stance`` of every cycle from its heel strike, the right
    foot ``shift`` of a cycle after the left; heels advance ``stride`` per cycle at constant speed
    (a foot stays where it landed until it lifts). Both feet start on the ground."""
    t = np.arange(0.0, cycles * period, DT)
    out = {}
    for name, phase in (("left_foot", 0.0), ("right_foot", shift)):
        u = (t / period - phase) % 1.0
        on = (u < stance) | (t / period < phase)  # standing before its first strike
        k = np.floor(t / period - phase)  # the strike of the current cycle
        x = np.where(on, k * stride + phase * stride, np.nan)
        out[name] = _track(name, t, on, x)
    return out


@pytest.mark.parametrize("stance", [0.52, 0.6, 0.65])
def test_double_support_and_landmarks_of_a_symmetric_walk(stance: float) -> None:
    left, right = gt.measure_feet(_walk(1.1, stance))
    for timing in (left, right):
        assert len(timing.cycles) == 3  # 5 strikes (standing at 0), 4 cycles, the first skipped
        # both feet are down from each strike until the other lifts: 2 x (stance - 0.5) in total
        assert timing.mean("double_support") == pytest.approx(2 * (stance - 0.5), abs=2e-3)
        assert timing.mean("initial_double_support") == pytest.approx(stance - 0.5, abs=2e-3)
        assert timing.mean("terminal_double_support") == pytest.approx(stance - 0.5, abs=2e-3)
        assert timing.mean("opposite_foot_off") == pytest.approx(stance - 0.5, abs=2e-3)
        assert timing.mean("opposite_foot_contact") == pytest.approx(0.5, abs=2e-3)
        assert timing.mean("foot_off") == pytest.approx(stance, abs=2e-3)
        assert timing.cadence == pytest.approx(120 / 1.1, rel=1e-3)
        assert timing.mean("stride_m") == pytest.approx(1.3)
        assert timing.mean("step_m") == pytest.approx(0.65)
        assert timing.speed == pytest.approx(1.3 / 1.1, rel=1e-3)
    steady = gt.steady_pace([left, right])
    assert steady["speed_m_s"] == pytest.approx(1.3 / 1.1, abs=1e-3)
    assert steady["step_m"] == pytest.approx(0.65)
    assert steady["cadence_steps_min"] == pytest.approx(120 / 1.1, abs=0.1)
    assert gt.steady_pace([])["speed_m_s"] is None


def test_the_bands_take_a_human_walk_and_refuse_a_short_stance() -> None:
    human = gt.measure_feet(_walk(1.1, 0.62))  # double support 24 %, opposite foot-off 12 %
    assert all(t.passed for t in human)
    for stance in (0.52, 0.7):  # the shipped walk's stance; a shuffle
        timing = gt.measure_feet(_walk(1.1, stance))[0]
        assert not timing.passed
        assert not timing.within("double_support") and not timing.within("foot_off")
        assert timing.within("opposite_foot_contact")


def test_an_asymmetric_walk_separates_the_two_double_support_periods() -> None:
    # the right foot lands at 40 % of the left cycle: the left's terminal double support is longer
    left = gt.measure_feet(_walk(1.0, 0.6, shift=0.4))[0]
    assert left.mean("opposite_foot_contact") == pytest.approx(0.4, abs=2e-3)
    assert left.mean("terminal_double_support") == pytest.approx(0.2, abs=2e-3)  # 0.4 .. 0.6
    assert left.mean("initial_double_support") == pytest.approx(0.0, abs=2e-3)  # right off at 0.0
    assert left.mean("double_support") == pytest.approx(0.2, abs=2e-3)
    assert not left.within("opposite_foot_contact")


def test_running_has_no_double_support_and_no_opposite_foot_off_in_stance() -> None:
    # stance 35 %: each foot is alone on the ground, with flight phases between
    left = gt.measure_feet(_walk(0.7, 0.35))[0]
    assert left.mean("double_support") == pytest.approx(0.0, abs=1e-9)
    assert left.mean("initial_double_support") == 0.0 and left.mean("terminal_double_support") == 0.0
    assert left.mean("foot_off") == pytest.approx(0.35, abs=2e-3)
    assert left.mean("opposite_foot_off") == pytest.approx(0.85, abs=2e-3)  # it lifts in this foot's swing
    assert not left.passed


def test_a_track_keeps_each_transition_and_the_heel_at_each_strike() -> None:
    track = gt.FootTrack("left_foot")
    contact = [1, 0, 1, 1, 0.2, math.nan, 0.9, 1]  # over 0.5 is on the ground; NaN is not
    struck = [track.add(float(t), c, 10.0 + t) for t, c in enumerate(contact)]
    assert struck == [False, False, True, False, False, False, True, False]  # the start is no strike
    assert track.initially_on is True
    assert track.strikes == [2.0, 6.0] and track.strike_x == [12.0, 16.0]
    assert track.offs == [1.0, 4.0]
    assert track.on_at(0.5) and not track.on_at(1.0) and track.on_at(3.5) and not track.on_at(5.0)


def test_a_cycle_without_an_event_is_nan_and_fails_its_band() -> None:
    left = _track("left_foot", [0, 1, 2, 3, 4, 5], [0, 1, 0, 1, 0, 1], [0, 0, 1, 1, 2, 2])
    never = _track("right_foot", [0, 5], [1, 1], [0, 0])  # on the ground throughout
    timing = gt.measure(left, never, skip=0)
    assert len(timing.cycles) == 2
    assert math.isnan(timing.mean("opposite_foot_off")) and math.isnan(timing.mean("opposite_foot_contact"))
    assert timing.mean("double_support") == pytest.approx(0.5)
    assert not timing.within("opposite_foot_off")
    assert math.isnan(timing.mean("step_m")) and timing.mean("stride_m") == pytest.approx(1.0)
    json = timing.as_json()
    assert json["opposite_foot_off"] is None and "opposite_foot_off" in json["outside_band"]
    assert json["double_support"] == pytest.approx(0.5) and json["passed"] is False


def test_only_two_feet_are_timed() -> None:
    one = {"left_foot": _track("left_foot", [0, 1], [0, 1])}
    assert gt.measure_feet(one) == []
