"""The motor-law metrics on profiles with known answers (motor-science.md §3a)."""

from __future__ import annotations

import numpy as np
import pytest

from smhw import motorlaws


def polynomial_reach(kind: str, n: int = 20001) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 1.0, n)
    if kind == "jerk":
        x = 10 * s**3 - 15 * s**4 + 6 * s**5
    else:  # minimum snap: speed ~ s^3 (1 - s)^3
        x = 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7
    t = np.concatenate([np.linspace(-0.5, 0.0, 500, endpoint=False), s, 1.0 + np.linspace(0, 0.5, 501)[1:]])
    pos = np.concatenate([np.zeros(500), x, np.ones(500)])
    return t, np.stack([0.3 * pos, -0.1 * pos, np.zeros_like(pos)], axis=1)


@pytest.mark.parametrize(("kind", "ratio"), [("jerk", 1.66), ("snap", 1.75)])
def test_reference_profiles_on_the_five_percent_window(kind: str, ratio: float) -> None:
    t, x = polynomial_reach(kind)
    p = motorlaws.speed_profile(t, x)
    assert p.peak_to_mean == pytest.approx(ratio, abs=0.01)
    assert p.time_to_peak == pytest.approx(0.5, abs=0.01)
    assert p.peaks == 1
    assert p.straightness < 1e-9
    assert p.distance == pytest.approx(np.hypot(0.3, 0.1), rel=0.02)


def test_whole_movement_minimum_jerk_is_1_875() -> None:
    t, x = polynomial_reach("jerk")
    p = motorlaws.speed_profile(t, x, fraction=1e-9)
    assert p.peak_to_mean == pytest.approx(1.875, abs=0.01)


def test_two_movements_with_and_without_a_stop() -> None:
    t = np.linspace(0, 2, 4001)
    bump = lambda c: np.exp(-(((t - c) / 0.15) ** 2))  # noqa: E731
    continuous = np.cumsum(bump(0.6) + bump(0.95)) * (t[1] - t[0])
    stopped = np.cumsum(bump(0.5) + bump(1.5)) * (t[1] - t[0])
    assert motorlaws.count_peaks(motorlaws.speed(t, continuous)) == 2
    assert min(motorlaws.min_speed_ratios(t, continuous)) > 0.2
    assert motorlaws.min_speed_ratios(t, stopped)[0] < 0.01


def test_bad_samples() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        motorlaws.speed([0, 1, 1], [0, 1, 2])
    with pytest.raises(ValueError, match="shape"):
        motorlaws.speed([0, 1, 2], np.zeros((2, 3)))


def test_bad_inputs_get_clear_errors() -> None:
    t, x = polynomial_reach("jerk", 201)
    v = motorlaws.speed(t, x)
    assert motorlaws.movement_window(v) == motorlaws.movement_window(
        list(v), np.float64(0.05), np.int64(int(np.argmax(v)))
    )
    cases = [
        (lambda: motorlaws.movement_window([]), "non-empty 1-D array of speeds"),
        (lambda: motorlaws.movement_window(t, x), r"fraction: .*takes speeds v"),  # (t, positions) by mistake
        (lambda: motorlaws.movement_window(v, 1.5), r"fraction: needs a number in \[0, 1\)"),
        (lambda: motorlaws.movement_window(v, around=len(v)), "around: needs a sample index"),
        (lambda: motorlaws.movement_window([1.0, float("nan")]), "finite"),
        (lambda: motorlaws.speed(t, np.where(t > 0.5, np.nan, 0.0)), "positions: must be finite"),
        (lambda: motorlaws.speed([0.0, 1.0], [0.0, 1.0]), "at least 3 samples"),
        (lambda: motorlaws.speed("abc", [1, 2, 3]), "t: needs numbers"),
        (lambda: motorlaws.peak_indices(v, prominence=-1), "prominence"),
    ]
    for call, words in cases:
        with pytest.raises(motorlaws.MotorLawError, match=words):
            call()
    assert issubclass(motorlaws.MotorLawError, ValueError)  # callers catching ValueError still do
    assert motorlaws.peak_indices([]) == []
