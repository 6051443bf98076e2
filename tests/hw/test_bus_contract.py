"""The driver contract, on real servos: run with SMHW_HW_PORT set (skipped otherwise).

    SMHW_HW_PORT=/dev/ttyUSB0 [SMHW_HW_DRIVER=dynamixel|feetech] [SMHW_HW_BAUD=1000000] \\
        [SMHW_HW_PROTOCOL=2] .venv/bin/pytest tests/hw

Safe to run on an assembled arm: nothing moves. Torque is only switched on after every goal has
been set to the servo's present position (the servos hold still), and it is switched off at the end
of each test whatever happens. The same checks run on the simulator in
tests/drivers/test_contract_sim.py, which imports the test functions below and supplies its own
``contract_bus`` fixture (the hardware one is in tests/hw/conftest.py).
"""

from __future__ import annotations

import pytest

from smhw.drivers import EepromTorqueError, ServoBus, ServoRegisterError, ServoValueError

Contract = tuple[ServoBus, list[int]]


def _hold_still(bus: ServoBus, ids: list[int]) -> None:
    """Goal := present position, so that torque on moves nothing."""
    present = bus.sync_read("present_position", ids)
    present.raise_failures()
    goal = {i: present[i] for i in ids}
    for i in ids:
        bus.write(i, bus.model(i).roles["goal_position"], goal[i])


def test_identity_matches_the_control_table(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    for i in ids:
        info = bus.ping(i)
        model = bus.model(i)
        assert info.model is model
        assert bus.read(i, model.roles["model_number"]) == info.model_number == model.model_number
        assert bus.read(i, model.roles["firmware_version"]) == info.firmware


def test_group_read_agrees_with_single_reads(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    group = bus.sync_read("present_position", ids)
    assert group.ok, group.failures
    for i in ids:
        assert abs(bus.read(i, "present_position") - group[i]) <= 20  # a servo may creep a little
    volts = {i: bus.read(i, bus.model(i).roles["present_voltage"]) for i in ids}
    assert all(v > 0 for v in volts.values())


def test_contiguous_registers_in_one_read(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    model = bus.model(ids[0])
    pos, vel = model.role("present_position"), model.role("present_velocity")
    assert pos is not None and vel is not None
    first, second = sorted((pos, vel), key=lambda r: r.address)
    if second.address != first.address + first.size:
        pytest.skip(f"{model.name}: {first.name} and {second.name} are not contiguous")
    same = [i for i in ids if bus.model(i) is model]
    got = bus.sync_read([first.name, second.name], same)
    assert got.ok and all(set(v) == {first.name, second.name} for v in got.values())


def test_refusals_before_sending(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    servo = ids[0]
    model = bus.model(servo)
    goal = model.registers[model.roles["goal_position"]]
    too_far = (goal.max or model.position_max) + 1
    with pytest.raises(ServoValueError, match=rf"servo {servo}, register {goal.name}: {too_far} is outside"):
        bus.write(servo, goal.name, too_far)
    with pytest.raises(ServoValueError, match="is read-only"):
        bus.write(servo, "present_position", 0)
    with pytest.raises(
        ServoRegisterError, match=rf"servo {servo}: {model.name} has no register 'goal_positon'"
    ):
        bus.read(servo, "goal_positon")


def test_eeprom_refused_while_torque_on(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    servo = ids[0]
    model = bus.model(servo)
    delay = model.roles["return_delay_time"]
    value = bus.read(servo, delay)
    _hold_still(bus, [servo])
    bus.torque_on([servo])
    try:
        with pytest.raises(EepromTorqueError, match=rf"servo {servo}, register {delay}: is in EEPROM"):
            bus.write(servo, delay, value)
    finally:
        bus.torque_off([servo])
    bus.write(servo, delay, value)  # allowed again, and unchanged


def test_torque_for_a_set_and_for_all(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    _hold_still(bus, ids)
    bus.torque_on(ids[:1])
    name = bus.model(ids[0]).roles["torque_enable"]
    assert bus.read(ids[0], name) == 1
    bus.torque_off()
    assert all(bus.read(i, bus.model(i).roles["torque_enable"]) == 0 for i in ids)


def test_sync_write_reaches_every_servo(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    present = bus.sync_read("present_position", ids)
    bus.sync_write("goal_position", {i: present[i] for i in ids})  # torque is off: nothing moves
    for i in ids:
        assert bus.read(i, bus.model(i).roles["goal_position"]) == present[i]


def test_one_reply_per_ping_and_health(contract_bus: Contract) -> None:
    bus, ids = contract_bus
    for i in ids:
        assert bus.count_replies(i) == (1, 0), f"servo {i}: two servos share this ID?"
    before = {i: bus.health()[i].transactions for i in ids}
    bus.sync_read("present_position", ids)
    assert all(bus.health()[i].transactions == before[i] + 1 for i in ids)
