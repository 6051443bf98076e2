"""A group read's plan holds what it worked out once (FAST_SYNC_READ or not, the batch decoder):
each is dropped when its inputs change, so the wire follows the mode and the firmware."""

from __future__ import annotations

import dataclasses

import pytest

from smhw.drivers.dynamixel import DynamixelBus
from smhw.drivers.errors import BusError, BusUrlError
from smhw.servos import ServoModel, get_model
from smhw.sim import SimBus, sim_bus

from .conftest import SIX, MakeBus

FAST = 8 + 6 * (4 + 4)
"""Servo bytes of one FAST_SYNC_READ of six Present Positions: one combined reply."""
PLAIN = 6 * (11 + 4)
"""Servo bytes of one SYNC_READ of six Present Positions: six status packets."""


def _bytes_of_a_read(sim: SimBus, bus: object) -> int:
    before = sim.stats.servo_bytes
    got = bus.sync_read("present_position", SIX)  # type: ignore[attr-defined]
    assert got.ok and sorted(got) == list(SIX)
    after: int = sim.stats.servo_bytes
    return after - before


def _with_firmware(model: ServoModel, firmware: int) -> ServoModel:
    """The model as a servo with other firmware reports itself (the version register's default)."""
    name = model.roles["firmware_version"]
    regs = dict(model.registers)
    regs[name] = dataclasses.replace(regs[name], default=firmware)
    return dataclasses.replace(model, registers=regs)


def test_changing_fast_sync_read_drops_the_plans_and_a_bad_mode_is_refused(make: MakeBus) -> None:
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"))
    bus.broadcast_ping(SIX)
    assert _bytes_of_a_read(sim, bus) == FAST  # auto, and the firmware has it
    bus.fast_sync_read = "off"  # type: ignore[attr-defined]
    assert _bytes_of_a_read(sim, bus) == PLAIN  # not the plan's remembered FAST_SYNC_READ
    with pytest.raises(BusError, match="fast_sync_read must be one of auto, on, off, not 'yes'"):
        bus.fast_sync_read = "yes"  # type: ignore[attr-defined]
    assert bus.fast_sync_read == "off"  # type: ignore[attr-defined]  # unchanged by the refusal
    assert _bytes_of_a_read(sim, bus) == PLAIN
    bus.fast_sync_read = "auto"  # type: ignore[attr-defined]
    assert _bytes_of_a_read(sim, bus) == FAST


def test_a_servo_identified_again_with_other_firmware_changes_the_read(make: MakeBus) -> None:
    """Servo 1 starts on firmware 44 (no FAST_SYNC_READ), is updated, and pinged again: the read
    plan made before must not keep the old answer."""
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"))
    stock = sim.servo(1).model
    assert stock is get_model("xl430-w250") and stock.firmware >= 45
    sim.servo(1).model = _with_firmware(stock, 44)
    bus.broadcast_ping(SIX)
    assert bus.info(1).firmware == 44  # type: ignore[union-attr]
    assert _bytes_of_a_read(sim, bus) == PLAIN
    assert _bytes_of_a_read(sim, bus) == PLAIN  # from the plan
    sim.servo(1).model = stock  # the firmware update
    bus.ping(1)
    assert _bytes_of_a_read(sim, bus) == FAST
    sim.servo(1).model = _with_firmware(stock, 44)  # and back (a servo swapped for an older one)
    bus.ping(1)
    assert _bytes_of_a_read(sim, bus) == PLAIN
    bus.fast_sync_read = "on"  # type: ignore[attr-defined]
    with pytest.raises(BusError, match=r"servo\(s\) 1 have no FAST_SYNC_READ"):
        bus.sync_read("present_position", SIX)


def test_a_ping_that_finds_the_same_servo_keeps_the_plans(make: MakeBus) -> None:
    """Identification drops the plans only when what they hold changed (a control loop's
    re-ping must not cost a re-plan every time)."""
    _sim, bus = make(dict.fromkeys(SIX, "xl430-w250"))
    bus.broadcast_ping(SIX)
    bus.sync_read("present_position", SIX)
    plans = dict(bus._read_plans)  # what is kept is the point
    assert plans
    bus.ping(3)
    assert bus._read_plans.keys() == plans.keys()
    assert all(bus._read_plans[key] is plan for key, plan in plans.items())


def test_the_batch_decoder_and_one_by_one_agree_when_a_servo_is_missing(make: MakeBus) -> None:
    """Every servo answered: one struct call for all; one silent: the others' values one by one.
    Both give each servo's own value, negative ones too (Homing Offset: two's complement)."""
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"), fast_sync_read="off", retries=0)
    bus.broadcast_ping(SIX)
    want = {i: -5000 + 1700 * i for i in SIX}
    for i, v in want.items():
        bus.write(i, "homing_offset", v)
    assert {i: sim.servo(i).get("homing_offset") for i in SIX} == want
    assert dict(bus.sync_read("homing_offset", SIX)) == want
    sim.unplug(4)
    got = bus.sync_read("homing_offset", SIX)
    assert sorted(got.failures) == [4]
    assert dict(got) == {i: v for i, v in want.items() if i != 4}


def test_a_bad_mode_is_refused_when_the_bus_is_made(make: MakeBus) -> None:
    # open_bus checks the keyword as the URL option (BusUrlError); the constructor itself too
    with pytest.raises(BusUrlError, match="option fast_sync_read: 'yes' is not one of auto, on, off"):
        make(dict.fromkeys(SIX, "xl430-w250"), fast_sync_read="yes")
    with pytest.raises(BusError, match="fast_sync_read must be one of auto, on, off, not 'yes'"):
        DynamixelBus(sim_bus({1: "xl430-w250"}).transport(), fast_sync_read="yes")
