"""The simulator refuses nonsense where it is given (a clear SmhwError), and stays usable."""

from __future__ import annotations

import math

import pytest

from smhw.errors import SmhwError
from smhw.servos import get_model
from smhw.sim import ClockError, SimBus, SimBusError, SimSettingError, make_servo, sim_bus


@pytest.mark.parametrize("dt", [math.nan, math.inf, -math.inf, -0.5, "1"])
def test_advance_refuses_a_bad_dt_and_leaves_the_bus_usable(dt: object) -> None:
    bus = sim_bus({1: "xl430-w250"}, baudrate=1_000_000)
    bus.advance(0.25)
    with pytest.raises(ClockError, match=r"dt must be a finite number of seconds >= 0, not "):
        bus.advance(dt)  # type: ignore[arg-type]
    assert bus.clock.now() == 0.25
    bus.advance(0.25)
    assert bus.clock.now() == 0.5
    assert bus.servo(1).id == 1
    assert isinstance(ClockError("x"), SmhwError)


def test_a_numpy_seed_is_a_seed_and_a_float_is_refused() -> None:
    import numpy as np

    from smhw.errors import ConfigError

    a = sim_bus({1: "xl430-w250"}, faults="drop:0.5", seed=np.int64(2))
    b = sim_bus({1: "xl430-w250"}, faults="drop:0.5", seed=2)
    assert a.faults.rng.random() == b.faults.rng.random()
    with pytest.raises(ConfigError, match=r"^seed: must be an integer, not 2.5$"):
        sim_bus({1: "xl430-w250"}, seed=2.5)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^seed: must be an integer, not True$"):  # was taken as 1
        sim_bus({1: "xl430-w250"}, seed=True)


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("supply_voltage", math.nan, r"supply_voltage must be a number within 0..30 V, not nan"),
        ("supply_voltage", -5, r"supply_voltage must be a number within 0..30 V, not -5"),
        ("supply_voltage", "12", r"supply_voltage must be a number within 0..30 V, not '12'"),
        ("ambient", "hot", r"ambient must be a number within -40..125 °C, not 'hot'"),
        ("ambient", math.inf, r"ambient must be a number within -40..125 °C, not inf"),
    ],
)
def test_a_servo_setting_that_cannot_be_is_refused_where_it_is_set(
    name: str, value: object, message: str
) -> None:
    bus = sim_bus({1: "xl430-w250"})
    servo = bus.servo(1)
    before = getattr(servo, name)
    with pytest.raises(SimSettingError, match=rf"^{message}$"):
        setattr(servo, name, value)
    assert getattr(servo, name) == before
    bus.advance(0.5)  # still runs
    setattr(servo, name, 12.0)
    assert getattr(servo, name) == 12.0
    if name == "supply_voltage":
        with pytest.raises(SimSettingError, match=rf"^{message}$"):
            make_servo(get_model("xl430-w250"), 1, voltage=value)  # type: ignore[arg-type]


@pytest.mark.parametrize("baudrate", [math.nan, 0, -9600, math.inf, "1000000"])
def test_a_host_baud_rate_that_cannot_be_is_refused_by_the_bus(baudrate: object) -> None:
    with pytest.raises(SimBusError, match=r"^baudrate must be a finite number of bps > 0, not "):
        SimBus([make_servo(get_model("xl430-w250"), 1)], baudrate=baudrate)  # type: ignore[arg-type]
    bus = sim_bus({1: "xl430-w250"})
    with pytest.raises(SimBusError, match=r"^baudrate must be a finite number of bps > 0, not "):
        bus.set_baudrate(baudrate)  # type: ignore[arg-type]
    assert bus.baudrate == 57600


@pytest.mark.parametrize("duration", [-1, math.nan, math.inf])
def test_a_brown_out_needs_a_duration(duration: float) -> None:
    bus = sim_bus({1: "xl430-w250"})
    with pytest.raises(SimBusError, match=r"^brown_out duration must be a finite number of seconds >= 0, "):
        bus.brown_out(duration)
    assert bus.servo(1).plugged


def test_sim_bus_settings_a_servo_cannot_take_name_the_servo() -> None:
    with pytest.raises(SimBusError, match=r"^servo 1 \(xl430-w250\): xl430-w250 does not support 12345 bps"):
        sim_bus({1: "xl430-w250"}, baudrate=12345)
    with pytest.raises(
        SimBusError, match=r"^servo 3 \(sts3215\): sts3215 return_delay_time must be within 0..254, not 300$"
    ):
        sim_bus({3: "sts3215"}, return_delay=300)
    with pytest.raises(SimBusError, match=r"^servo 1 \(xl430-w250\): return_delay must be a whole number "):
        sim_bus({1: "xl430-w250"}, return_delay=2.5)  # type: ignore[arg-type]
