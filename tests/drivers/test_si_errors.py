"""SI reads and writes refuse what cannot be converted with an error naming servo and register."""

from __future__ import annotations

import math

import pytest

from smhw.drivers import ServoValueError, open_bus, units
from smhw.errors import SmhwError
from smhw.servos import get_model


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "1.0"])
def test_a_non_finite_si_value_names_servo_and_register(value: object) -> None:
    bus = open_bus("sim://?servo=1:xl430-w250")
    with pytest.raises(
        ServoValueError, match=rf"^servo 1, register goal_position: {value!r} is not a finite number of rad"
    ):
        bus.write_si(1, "goal_position", value)  # type: ignore[arg-type]
    with pytest.raises(ServoValueError, match=r"^register goal_position: .* is not a finite number of rad"):
        units.from_si(get_model("xl430-w250"), "goal_position", value)  # type: ignore[arg-type]


def test_an_si_value_outside_the_servos_limits_is_refused_in_the_callers_unit() -> None:
    bus = open_bus("sim://?servo=1:xl430-w250")
    with pytest.raises(ServoValueError) as exc:
        bus.write_si(1, "goal_position", 100.0)
    assert str(exc.value) == (
        "servo 1, register goal_position: 100 rad is outside 0..6.28165 rad (65190 is outside 0..4095: "
        "the servo's position limits); nothing was sent"
    )
    assert bus.read(1, "goal_position") == 2048  # untouched
    bus.write_si(1, "goal_position", 1.0)
    assert bus.read(1, "goal_position") == round(1.0 / get_model("xl430-w250").position_scale)


def test_reading_a_register_without_a_unit_in_si_is_an_smhw_error() -> None:
    bus = open_bus("sim://?servo=1:xl430-w250")
    no_unit = r"^servo 1, register id: has no unit conversion on xl430-w250"
    with pytest.raises(ServoValueError, match=no_unit) as exc:
        bus.read_si(1, "id")
    assert isinstance(exc.value, SmhwError)
