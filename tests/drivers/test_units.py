"""SI conversions from each model's table (one definition of every scale: smhw.servos)."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from smhw.drivers import ServoBus, ServoValueError
from smhw.drivers.units import from_si, to_si
from smhw.servos import get_model
from smhw.sim import SimBus

MakeBus = Callable[..., tuple[SimBus, ServoBus]]


@pytest.mark.parametrize(
    ("model", "register", "raw", "si"),
    [
        ("xl430-w250", "present_position", 1024, math.pi / 2),
        ("xl430-w250", "goal_velocity", 100, 100 * 0.0239691227),
        ("xl430-w250", "present_input_voltage", 111, 11.1),
        ("xl330-m288", "present_current", -250, -0.25),
        ("xm430-w350", "present_current", 100, 0.269),
        ("sts3215", "present_position", 2048, math.pi),
        ("sts3215", "present_voltage", 74, 7.4),
        ("sts3215", "present_temperature", 40, 40.0),
        ("scs0009", "present_position", 1024, math.radians(300)),
        ("ax-12a", "present_position", 512, math.radians(150)),
    ],
)
def test_to_si_and_back(model: str, register: str, raw: int, si: float) -> None:
    m = get_model(model)
    assert to_si(m, register, raw) == pytest.approx(si)
    assert from_si(m, register, si) == raw


def test_codes_have_no_unit_and_ranges_are_checked() -> None:
    with pytest.raises(ValueError, match="register operating_mode: has no unit conversion on xl430-w250"):
        to_si(get_model("xl430-w250"), "operating_mode", 3)
    with pytest.raises(ServoValueError, match=r"register goal_position: 6 rad is outside 0..5.2"):
        from_si(get_model("ax-12a"), "goal_position", 6.0)


def test_bus_reads_and_writes_si(make: MakeBus) -> None:
    sim, bus = make({1: "xl430-w250"})
    assert bus.read_si(1, "present_position") == pytest.approx(math.pi)
    assert bus.read_si(1, "present_temperature") == 25.0
    bus.torque_on()
    bus.write_si(1, "goal_position", math.pi / 2)
    assert sim.servo(1).get("goal_position") == 1024
