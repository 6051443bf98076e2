"""Return Delay Time brought to the config's value before torque (smhw.runtime.settings), checked on
the simulator's side of the wire."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.drivers import open_bus
from smhw.errors import ConfigError
from smhw.model.targets import Target
from smhw.runtime import Puppet, load_puppet
from smhw.sim import SimBus

from .conftest import ARM, run_show, sims_for


def _delays(sim: SimBus) -> dict[int, int]:
    return {s.id: sim.servo(s.id).get("return_delay_time") for s in sim.servos}


def _eeprom_writes(sim: SimBus) -> list[tuple[int, int]]:
    """Record (servo, address) of every write instruction that reaches a servo."""
    seen: list[tuple[int, int]] = []
    for servo in sim.servos:
        original = servo.write

        def write(
            address: int, data: bytes, t: float, servo: object = servo, original: object = original
        ) -> object:
            seen.append((servo.id, address))  # type: ignore[attr-defined]
            return original(address, data, t)  # type: ignore[operator]

        servo.write = write  # type: ignore[method-assign]
    return seen


def _with(tmp_path: Path, line: str) -> Puppet:
    text = ARM.read_text()
    p = tmp_path / "arm.toml"
    p.write_text(text.replace("[buses.main]\n", f"[buses.main]\n{line}\n", 1))
    return load_puppet(p)


def test_factory_return_delays_are_set_to_zero_once(arm: Puppet, reach: list[Target]) -> None:
    sims, _ = sims_for(arm)
    sim = sims["main"]
    with open_bus(sim) as bus:  # two servos as they leave the factory: 250 x 2 µs
        bus.write(1, "return_delay_time", 250)
        bus.write(3, "return_delay_time", 250)
    assert _delays(sim)[1] == 250
    writes = _eeprom_writes(sim)
    run_show(arm, reach, sims, duration=0.1)
    assert set(_delays(sim).values()) == {0}
    address = arm.servos[0].model.register("return_delay_time").address
    assert sorted(sid for sid, a in writes if a == address) == [1, 3]  # only where it differed
    writes.clear()
    run_show(arm, reach, sims, duration=0.1)
    assert not [w for w in writes if w[1] == address]  # nothing rewritten at the next start


def test_a_configured_delay_and_keep(arm: Puppet, reach: list[Target], tmp_path: Path) -> None:
    sims, _ = sims_for(arm)
    run_show(_with(tmp_path, "return_delay = 100e-6"), reach, sims, duration=0.1)
    assert set(_delays(sims["main"]).values()) == {50}
    sims, _ = sims_for(arm)
    with open_bus(sims["main"]) as bus:
        bus.write(2, "return_delay_time", 250)
    run_show(_with(tmp_path, 'return_delay = "keep"'), reach, sims, duration=0.1)
    assert _delays(sims["main"])[2] == 250


def test_a_servo_holding_torque_is_left_with_a_warning(arm: Puppet, reach: list[Target]) -> None:
    sims, _ = sims_for(arm)
    with open_bus(sims["main"]) as bus:
        bus.write(4, "return_delay_time", 250)
        bus.write(4, "torque_enable", 1)
    _, result = run_show(arm, reach, sims, duration=0.1)
    assert _delays(sims["main"])[4] == 250
    (warning,) = [f for f in result.findings if "Return Delay Time" in f.message]
    assert "500 µs, not 0 µs, and torque is on" in warning.message and warning.level == "warning"


def test_an_impossible_delay_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="return_delay"):
        _with(tmp_path, "return_delay = 1e-3")
