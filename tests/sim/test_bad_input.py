"""The simulator refuses nonsense where it is given (a clear SmhwError), and stays usable."""

from __future__ import annotations

import math

import pytest

from smhw.errors import SmhwError
from smhw.sim import ClockError, sim_bus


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
    with pytest.raises(ConfigError, match=r"^seed: 2.5 is not an integer"):
        sim_bus({1: "xl430-w250"}, seed=2.5)  # type: ignore[arg-type]
