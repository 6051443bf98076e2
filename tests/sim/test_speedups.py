"""The simulator's caches and shortcuts answer as the plain computation would.

The derived register values (:class:`smhw.sim.servo.Derived`) are kept until a register they come
from is written; the step loop stops at an exact fixed point; the CRC goes two bytes per step;
the bus remembers which servos hear it. Each is held here to the long way round;
``test_golden_traces.py`` holds the whole simulator to the bytes it gave before these existed.
"""

from __future__ import annotations

import random
from typing import Any

import pytest

from smhw.protocol import dxl2
from smhw.servos import get_model
from smhw.sim import SimServo, make_servo, motion, sim_bus
from smhw.sim.servo import REST_STEP, Derived

MODELS = ["xl430-w250", "xl330-m288", "xm430-w350", "ax-12a", "sts3215", "scs0009"]


def derived_fields(d: Derived) -> dict[str, Any]:
    return {name: getattr(d, name) for name in Derived.__slots__ if hasattr(d, name)}


@pytest.mark.parametrize("model", MODELS)
def test_present_state_registers_never_feed_the_derived_values(model: str) -> None:
    """Publishing Present Position and the like keeps the derived values valid."""
    servo = make_servo(get_model(model), 1)
    servo._derive()
    assert servo._derived_from, "the derived values come from some registers"
    assert not servo._derived_from & set(servo._live)


@pytest.mark.parametrize("model", MODELS)
def test_derived_values_always_equal_a_fresh_derivation(model: str) -> None:
    """After any write the host can make, the kept values are those the registers give now."""
    rng = random.Random(model)
    servo = make_servo(get_model(model), 1)
    writable = [r for r in servo.model.registers.values() if r.writable and not r.name.startswith("indirect")]
    t = 0.0
    for _ in range(600):
        reg = rng.choice(writable)
        lo = reg.min if reg.min is not None else 0
        hi = reg.max if reg.max is not None else (1 << (8 * reg.size - 1)) - 1
        value = rng.randint(lo, hi) if rng.random() < 0.9 else rng.choice([0, 1])
        t += rng.choice([0.0, 0.001, 0.02, 0.3])
        servo.advance(t)
        checked = servo.check_write(reg.address, reg.to_raw(value).to_bytes(reg.size, "little"))
        if isinstance(checked, dict):
            servo.apply(checked)
        kept = derived_fields(servo._derived or servo._derive())
        servo._derived = None
        assert derived_fields(servo._derive()) == kept, reg.name


@pytest.mark.parametrize("model", MODELS)
def test_a_servo_at_rest_at_ambient_costs_one_step_however_long_it_idles(model: str) -> None:
    """Torque off, booted, at the ambient temperature: the first step changes nothing, so the
    loop ends there; the state is what every further step would have left. Once it knows it is
    at that fixed point, later calls take no step at all."""
    servo = make_servo(get_model(model), 1)
    servo.advance(1.0)  # booted
    servo._still = None  # forget that it ended on a fixed point: it must find it again
    resets = 0
    reset = servo.follower.reset

    def counting_reset(pos: float) -> None:
        nonlocal resets
        resets += 1
        reset(pos)

    servo.follower.reset = counting_reset  # type: ignore[method-assign]
    before = (servo.actual, servo.temperature, servo.output, servo.live, bytes(servo.mem))
    servo.advance(3601.0)
    servo.refresh()
    assert resets == 1
    assert servo.t == 3601.0
    servo.advance(7201.0)  # known to be at the fixed point: no step
    servo.refresh()
    assert resets == 1
    assert servo.t == 7201.0
    after = (servo.actual, servo.temperature, servo.output, servo.live, bytes(servo.mem))
    assert after[:4] == before[:4]
    tick = servo.model.registers.get("realtime_tick")
    if tick is not None:  # the one register that moves with time alone
        assert after[4][: tick.address] == before[4][: tick.address]
    else:
        assert after[4] == before[4]


@pytest.mark.parametrize("model", MODELS)
def test_skipping_the_steps_at_a_fixed_point_changes_nothing(model: str) -> None:
    """Two servos get the same seeded mix of goal and torque writes, hands (hold, release, a
    turn of the shaft), supply, ambient and temperature changes and waits; one always steps
    (it never knows it is at a fixed point), the other skips what it knows would change
    nothing. Physics, error bits and control table stay equal after every action."""
    rng = random.Random(model)
    table = get_model(model)
    plain, quick = make_servo(table, 1), make_servo(table, 1)
    plain._still_key = object  # type: ignore[method-assign]  # a new key each time: never equal
    torque = table.register(table.roles["torque_enable"])
    goal = table.register(table.roles["goal_position"])
    t = 0.0
    skipped = 0
    for _ in range(400):
        t += rng.choice([0.0, 1e-4, 0.004, 0.01, 0.3, 2.0])
        action = rng.random()
        for servo in (plain, quick):
            state = random.Random(action)  # the same choices for both
            if action < 0.3:
                value = state.randint(table.position_min, table.position_max)
                servo.write(goal.address, goal.to_raw(value).to_bytes(goal.size, "little"), t)
            elif action < 0.4:
                servo.write(torque.address, bytes((state.choice([0, 1, 1]),)), t)
            elif action < 0.45:
                servo.hold(t)
            elif action < 0.5:
                servo.release(t)
            elif action < 0.55:
                servo.move_by_hand(state.uniform(-50, 50), t)
            elif action < 0.6:
                servo.supply_voltage = state.choice([servo.model.nominal_voltage, 3.0, 15.0])
            elif action < 0.65:
                servo.ambient = state.choice([25.0, 70.0])
            elif action < 0.69:
                servo.temperature = servo.ambient
            elif action < 0.7:
                servo.temperature = state.uniform(20.0, 80.0)
            else:
                t_wait = t + state.choice([0.001, 0.05, 1.0])
                if servo is quick and servo._still is not None and servo._still == servo._still_key():
                    skipped += 1
                servo.advance(t_wait)
            servo.refresh()
        t = max(plain.t, t)
        for servo in (plain, quick):
            servo.advance(t)
            servo.refresh()
        assert (quick.actual, quick.temperature, quick.output, quick.shaft_velocity) == (
            plain.actual,
            plain.temperature,
            plain.output,
            plain.shaft_velocity,
        )
        assert (quick.live, quick.latched, bytes(quick.mem)) == (plain.live, plain.latched, bytes(plain.mem))
    assert skipped > 5  # the shortcut was taken, not only the long way


@pytest.mark.parametrize("model", MODELS)
def test_a_warm_servo_cools_step_by_step(model: str) -> None:
    """Above the ambient temperature nothing is skipped: 20 rest steps of heat, one by one."""
    servo = make_servo(get_model(model), 1)
    servo.advance(1.0)
    servo.temperature = 60.0
    servo.advance(2.0)
    expected = 60.0
    for _ in range(round(1.0 / REST_STEP)):
        expected = motion.heat(expected, servo.ambient, 0.0, REST_STEP)
    assert servo.temperature == pytest.approx(expected, rel=0, abs=1e-12)


def crc16_bitwise(data: bytes | bytearray | list[int], crc: int = 0) -> int:
    """CRC-16/UMTS the slow way: poly 0x8005, MSB first, one bit at a time."""
    for byte in data:
        crc ^= (byte & 0xFF) << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def test_crc16_two_bytes_per_step_equals_the_bitwise_crc() -> None:
    rng = random.Random(16)
    for n in [*range(40), 255, 1024]:
        for _ in range(20):
            data = bytes(rng.randrange(256) for _ in range(n))
            start = rng.randrange(65536)
            want = crc16_bitwise(data, start)
            assert dxl2.crc16(data, start) == want
            assert dxl2.crc16(bytearray(data), start) == want
            assert dxl2.crc16(list(data), start) == want


def test_fast_segment_crc_equals_the_crc_over_its_bytes() -> None:
    rng = random.Random(17)
    crc = dxl2.crc16(dxl2.fast_status_header([4, 4]))
    for _ in range(200):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 9)))
        segment, after = dxl2.fast_segment(crc, rng.randrange(256), rng.randrange(253), data)
        assert after == crc16_bitwise(segment, crc)
        crc = after


def test_the_bus_hears_servos_that_change_id_baud_power_or_plug() -> None:
    """The bus's memory of who hears it follows every change that matters."""
    bus = sim_bus(dict.fromkeys((1, 2, 3), "xl430-w250"), baudrate=1_000_000, return_delay=0)

    def heard() -> list[int]:
        return sorted(bus.by_id(bus.clock.now()))

    def fresh() -> list[int]:
        tolerance = 0.03 * bus.baudrate
        t = bus.clock.now()
        return sorted(
            s.get("id")
            for s in bus.servos
            if s.plugged and t >= s.ready_at and abs(s.baudrate - bus.baudrate) <= tolerance
        )

    servo: SimServo = bus.servo(2)
    assert heard() == fresh() == [1, 2, 3]
    servo.apply({"id": 7})
    assert heard() == fresh() == [1, 3, 7]
    bus.unplug(7)
    assert heard() == fresh() == [1, 3]
    bus.plug(7)  # it boots for 50 ms
    assert heard() == fresh() == [1, 3]
    bus.advance(0.06)
    assert heard() == fresh() == [1, 3, 7]
    bus.servo(1).apply({"baud_rate": 1})  # 57600 bps: no longer at the host's rate
    assert heard() == fresh() == [3, 7]
    bus.brown_out(0.1)
    assert heard() == fresh() == []
    bus.advance(0.2)
    assert heard() == fresh() == [3, 7]  # ID and baud rate are EEPROM: they survive the power cut


def test_taking_everything_at_once_equals_taking_burst_by_burst() -> None:
    """The bus counts the bytes not yet taken, so the host's usual wait (for all of them) and
    take (all that arrived) skip the walk over the bursts; both answer as the walk does."""
    from smhw.sim.devices import Reply

    rng = random.Random(5)
    bus = sim_bus({1: "xl430-w250"}, baudrate=1_000_000, return_delay=0)
    t = 0.0
    for _ in range(300):
        replies = [
            Reply(rng.randrange(1, 5), bytes(rng.randrange(256) for _ in range(rng.randrange(1, 20))), delay)
            for delay in rng.choices([0.0, 0.0, 2e-5, 1e-3], k=rng.randrange(1, 6))
        ]
        bus._schedule(replies, t)
        pending = sum(b.size - b.taken for b in bus._rx)
        assert bus._untaken == pending
        for n in range(1, pending + 3):
            assert bus.arrival_of(n) == bus._arrival_of(n), n
        when = rng.choice([t, t + 1e-4, bus._rx[-1].end, bus._rx[-1].end + 1.0, bus._rx[0].end])
        limit = rng.choice([None, None, 1, pending, pending + 5, rng.randrange(1, pending + 1)])
        expected, room = bytearray(), limit
        for b in bus._rx:  # what has arrived by ``when``, burst by burst, up to ``limit``
            want = b.arrived(when) - b.taken
            if room is not None:
                want = min(want, room)
                room -= want
            expected += b.data[b.taken : b.taken + want]
            if b.taken + want < b.size:
                break
        assert bus.take(when, limit) == bytes(expected)
        t = max(t, when)


def test_a_goal_planned_after_the_supply_sags_keeps_to_the_slower_top_speed() -> None:
    """The profile's bounds are kept while the derived values and the supply stay; a supply
    change alone (no register written) gives new ones."""
    servo = make_servo(get_model("xm430-w350"), 1)
    goal = servo.reg("goal_position")
    servo.write(servo.reg("torque_enable").address, b"\x01", 0.0)
    servo.write(goal.address, (3000).to_bytes(4, "little"), 0.01)
    fast = servo.follower.peak  # Profile Velocity 0: the motor's top speed or Velocity Limit
    servo.supply_voltage = servo.model.nominal_voltage / 2
    assert servo.top_speed < fast
    servo.write(goal.address, (1000).to_bytes(4, "little"), 3.0)  # the first move is over
    assert servo.follower.peak <= servo.top_speed
