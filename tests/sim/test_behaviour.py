"""What a simulated servo does, observed through the vendor SDKs as a host would observe it."""

from __future__ import annotations

import dynamixel_sdk as dxl
import pytest
import scservo_sdk as scs

from smhw.protocol import dxl2
from smhw.sim import SimBus, sim_bus

from .conftest import port_for

OK = dxl.COMM_SUCCESS
TORQUE, GOAL, PRESENT, MOVING, HW_ERROR = 64, 116, 132, 122, 70
RPM_UNIT, ACC_UNIT = 0.229, 214.577  # rev/min, rev/min²


def ph2() -> dxl.Protocol2PacketHandler:
    return dxl.PacketHandler(2.0)


def signed32(v: int) -> int:
    return v - (1 << 32) if v & 0x80000000 else v


def signed16(v: int) -> int:
    return v - (1 << 16) if v & 0x8000 else v


def time_until_still(bus: SimBus, port: object, sid: int, step: float = 0.002, limit: float = 10.0) -> float:
    ph = ph2()
    t0 = bus.clock.now()
    while bus.clock.now() - t0 < limit:
        bus.advance(step)
        if ph.read1ByteTxRx(port, sid, MOVING)[0] == 0:
            return bus.clock.now() - t0
    raise AssertionError("still moving")


def test_velocity_profile_shapes_the_move(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    pv, pa, distance = 100, 50, 1500
    ph.write4ByteTxRx(port, 1, 108, pa)
    ph.write4ByteTxRx(port, 1, 112, pv)
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    v = pv * RPM_UNIT / 60 * 4096  # ticks/s
    a = pa * ACC_UNIT / 3600 * 4096  # ticks/s²
    expected = distance / v + v / a  # trapezoid: accelerate, cruise, decelerate
    ph.write4ByteTxRx(port, 1, GOAL, 2048 + distance)
    x_bus.advance(expected / 2)
    velocity = signed32(ph.read4ByteTxRx(port, 1, 128)[0])
    assert velocity == pytest.approx(pv, abs=1)  # cruising at Profile Velocity
    assert ph.read1ByteTxRx(port, 1, 123)[0] & 0x32 == 0x32  # profile ongoing, trapezoidal
    took = expected / 2 + time_until_still(x_bus, port, 1)
    assert took == pytest.approx(expected, abs=0.01)
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == 2048 + distance
    assert ph.read1ByteTxRx(port, 1, 123)[0] & 0x01  # in position


def test_time_based_profile_takes_the_given_time(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    ph.write1ByteTxRx(port, 2, 10, 0x04)  # drive mode: time-based profile
    ph.write4ByteTxRx(port, 2, 112, 800)  # 800 ms in total
    ph.write4ByteTxRx(port, 2, 108, 200)  # 200 ms to accelerate
    assert ph.write4ByteTxRx(port, 2, 108, 500) == (OK, dxl2.ErrorNumber.DATA_LIMIT)  # > half
    ph.write1ByteTxRx(port, 2, TORQUE, 1)
    ph.write4ByteTxRx(port, 2, GOAL, 2048 - 600)
    assert time_until_still(x_bus, port, 2) == pytest.approx(0.8, abs=0.01)


def test_without_a_profile_the_motor_speed_limits_the_move(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    ph.write4ByteTxRx(port, 1, GOAL, 4095)
    top = 57 / 60 * 4096  # XL430-W250: 57 rpm at 11.1 V
    assert time_until_still(x_bus, port, 1) == pytest.approx(2047 / top, abs=0.03)


def test_homing_offset_and_reverse_drive_mode(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    s = x_bus.servo(1)
    ph.write4ByteTxRx(port, 1, 20, 1000 & 0xFFFFFFFF)
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == 3048
    ph.write4ByteTxRx(port, 1, 20, (-1000) & 0xFFFFFFFF)
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == 1048
    ph.write4ByteTxRx(port, 1, 20, 0)
    ph.write1ByteTxRx(port, 1, 10, 0x01)  # reverse
    start = s.actual
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == 2048  # still within one turn
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    ph.write4ByteTxRx(port, 1, GOAL, 2548)
    x_bus.advance(2.0)
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == 2548
    assert x_bus.servo(1).actual == pytest.approx(start - 500)  # the shaft turned the other way


def test_torque_off_servo_is_back_drivable(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    x_bus.servo(3).move_by_hand(-300, x_bus.clock.now())
    assert ph.read4ByteTxRx(port, 3, PRESENT)[0] == 1748
    x_bus.servo(3).hand_to(2500, x_bus.clock.now())
    assert ph.read4ByteTxRx(port, 3, PRESENT)[0] == 2500
    # with torque on, the servo pushes back to its goal
    ph.write4ByteTxRx(port, 3, GOAL, 2500)
    ph.write1ByteTxRx(port, 3, TORQUE, 1)
    x_bus.servo(3).move_by_hand(400, x_bus.clock.now())
    x_bus.advance(1.0)
    assert ph.read4ByteTxRx(port, 3, PRESENT)[0] == 2500


def test_load_and_current_when_free_and_when_blocked(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    for sid in (1, 3):
        ph.write4ByteTxRx(port, sid, 112, 60)
        ph.write1ByteTxRx(port, sid, TORQUE, 1)
        ph.write4ByteTxRx(port, sid, GOAL, 3500)
    x_bus.advance(0.3)
    free_load = signed16(ph.read2ByteTxRx(port, 1, 126)[0])  # XL430: Present Load, 0.1 %
    free_current = signed16(ph.read2ByteTxRx(port, 3, 126)[0])  # XL330: Present Current, mA
    assert 0 < free_load < 200 and 0 < free_current < 350
    for sid in (1, 3):
        x_bus.servo(sid).hold(x_bus.clock.now())
    x_bus.advance(1.0)
    assert signed16(ph.read2ByteTxRx(port, 1, 126)[0]) == 1000  # straining at full output
    assert signed16(ph.read2ByteTxRx(port, 3, 126)[0]) == 1750  # current limit
    volts = ph.read2ByteTxRx(port, 1, 144)[0]
    assert 105 <= volts <= 111  # 11.1 V supply, sagging under load


def test_blocked_servo_overloads_and_reboot_clears_it(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    x_bus.servo(1).hold(x_bus.clock.now())
    ph.write4ByteTxRx(port, 1, GOAL, 3000)
    x_bus.advance(1.0)
    assert ph.read1ByteTxRx(port, 1, HW_ERROR) == (0, OK, 0)
    x_bus.advance(1.5)
    value, result, error = ph.read1ByteTxRx(port, 1, HW_ERROR)
    assert (value, result, error) == (0x20, OK, dxl2.ALERT)  # overload, alert bit on every status
    assert ph.read1ByteTxRx(port, 1, TORQUE)[0] == 0  # the firmware dropped torque
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (OK, dxl2.ALERT | dxl2.ErrorNumber.RESULT_FAIL)
    x_bus.servo(1).release(x_bus.clock.now())
    assert ph.reboot(port, 1) == (OK, dxl2.ALERT)
    x_bus.advance(0.1)
    assert ph.read1ByteTxRx(port, 1, HW_ERROR) == (0, OK, 0)
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (OK, 0)


def test_sustained_load_heats_the_motor_until_it_shuts_down(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    ph.write1ByteTxRx(port, 1, 63, 0x04)  # shut down on overheating only
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    x_bus.servo(1).hold(x_bus.clock.now())
    ph.write4ByteTxRx(port, 1, GOAL, 3000)
    temperatures = []
    while ph.read1ByteTxRx(port, 1, TORQUE)[0] == 1:
        x_bus.advance(5.0)
        temperatures.append(ph.read1ByteTxRx(port, 1, 146)[0])
        assert len(temperatures) < 40, "never overheated"
    heating = temperatures[:-1]  # the last sample may already include some cooling
    assert heating == sorted(heating) and heating[0] < heating[-1]
    assert max(temperatures) > 65  # sampled every 5 s; the shutdown comes past 72 °C
    value, _, error = ph.read1ByteTxRx(port, 1, HW_ERROR)
    assert value & 0x04 and error & dxl2.ALERT  # overheating, latched
    x_bus.advance(60.0)  # torque off: it cools down
    assert ph.read1ByteTxRx(port, 1, 146)[0] < max(temperatures) - 10


def test_input_voltage_error(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    for sid in (1, 3):
        ph.write1ByteTxRx(port, sid, TORQUE, 1)
        x_bus.servo(sid).supply_voltage = 15.0
    x_bus.advance(0.1)
    # XL430: voltage is not in its default Shutdown mask: alert, but torque stays on
    assert ph.read1ByteTxRx(port, 1, HW_ERROR) == (0x01, OK, dxl2.ALERT)
    assert ph.read1ByteTxRx(port, 1, TORQUE)[0] == 1
    # XL330 (Shutdown 53) drops torque
    assert ph.read1ByteTxRx(port, 3, HW_ERROR) == (0x01, OK, dxl2.ALERT)
    assert ph.read1ByteTxRx(port, 3, TORQUE)[0] == 0
    x_bus.servo(1).supply_voltage = 11.1
    x_bus.advance(0.1)
    assert ph.read1ByteTxRx(port, 1, HW_ERROR) == (0, OK, 0)  # not latched: the condition passed


def test_id_change_takes_effect_after_the_reply(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    assert ph.write1ByteTxRx(port, 2, 7, 9) == (OK, 0)  # the reply still comes from ID 2
    assert ph.ping(port, 2)[1] == dxl.COMM_RX_TIMEOUT
    assert ph.ping(port, 9) == (1060, OK, 0)


def test_baud_change_takes_effect_as_on_hardware(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    assert ph.write1ByteTxRx(port, 1, 8, 1) == (OK, 0)  # 57600, answered at the old rate
    assert ph.ping(port, 1)[1] == dxl.COMM_RX_TIMEOUT
    assert ph.ping(port, 2) == (1060, OK, 0)
    port.setBaudRate(57600)
    assert ph.ping(port, 1) == (1060, OK, 0)
    assert ph.ping(port, 2)[1] == dxl.COMM_RX_TIMEOUT


def test_ax12_goal_write_turns_torque_on_and_wheel_mode_spins() -> None:
    bus = sim_bus({1: "ax-12a"}, baudrate=1_000_000)
    port, ph = port_for(bus), dxl.PacketHandler(1.0)
    assert ph.write2ByteTxRx(port, 1, 30, 300) == (OK, 0)
    assert ph.read1ByteTxRx(port, 1, 24)[0] == 1
    bus.advance(2.0)
    assert ph.read2ByteTxRx(port, 1, 36)[0] == 300
    ph.write2ByteTxRx(port, 1, 8, 0)  # CW = CCW = 0: wheel mode
    ph.write2ByteTxRx(port, 1, 32, 512)  # half speed, counter-clockwise
    bus.advance(0.5)
    speed = ph.read2ByteTxRx(port, 1, 38)[0]  # 0.111 rpm units: half of 59 rpm is ~266
    assert 250 <= speed & 0x3FF <= 280 and not speed & 0x400


def test_feetech_overload_unloads_and_reports_in_every_status(scs_end: None) -> None:
    bus = sim_bus({1: "sts3215"}, baudrate=1_000_000)
    port, ph = port_for(bus), scs.PacketHandler(0)
    ph.write1ByteTxRx(port, 1, 40, 1)
    bus.servo(1).hold(bus.clock.now())
    ph.write2ByteTxRx(port, 1, 42, 3500)
    bus.advance(2.5)  # protection time 200 × 10 ms
    value, result, error = ph.read1ByteTxRx(port, 1, 65)
    assert (value & 0x20, result, error & 0x20) == (0x20, scs.COMM_SUCCESS, 0x20)
    assert ph.read1ByteTxRx(port, 1, 40)[0] == 0  # unloaded
    assert ph.read2ByteTxRx(port, 1, 60)[0] == 0  # no output, no load


def test_velocity_mode_and_velocity_limit(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    assert ph.write1ByteTxRx(port, 1, 11, 1) == (OK, 0)  # velocity control
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (OK, 0)
    assert ph.write4ByteTxRx(port, 1, 104, 500) == (OK, dxl2.ErrorNumber.DATA_LIMIT)  # > Velocity Limit 265
    assert ph.write4ByteTxRx(port, 1, 104, (-100) & 0xFFFFFFFF) == (OK, 0)
    x_bus.advance(0.5)
    assert signed32(ph.read4ByteTxRx(port, 1, 128)[0]) == -100
    before = signed32(ph.read4ByteTxRx(port, 1, PRESENT)[0])
    x_bus.advance(1.0)
    turned = signed32(ph.read4ByteTxRx(port, 1, PRESENT)[0]) - before
    assert turned == pytest.approx(-100 * RPM_UNIT / 60 * 4096, rel=0.01)  # 22.9 rpm for a second


def test_indirect_addresses_gather_registers(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    for i in range(4):  # indirect data 1..4 -> present position bytes
        assert ph.write2ByteTxRx(port, 1, 168 + 2 * i, PRESENT + i) == (OK, 0)
    assert ph.write2ByteTxRx(port, 1, 168 + 8, 65) == (OK, 0)  # indirect data 5 -> LED
    assert ph.write1ByteTxRx(port, 1, 228, 1) == (OK, 0)  # writes go through to the LED
    x_bus.servo(1).hand_to(1234, x_bus.clock.now())
    data, result, _ = ph.readTxRx(port, 1, 224, 5)
    assert result == OK and int.from_bytes(bytes(data[:4]), "little") == 1234 and data[4] == 1
    assert ph.write2ByteTxRx(port, 1, 168, 10) == (OK, dxl2.ErrorNumber.DATA_RANGE)  # below 64


def test_secondary_id_acts_without_answering(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    for sid in (1, 2):
        assert ph.write1ByteTxRx(port, sid, 12, 100) == (OK, 0)
    assert ph.write1ByteTxRx(port, 100, 65, 1)[0] == dxl.COMM_RX_TIMEOUT  # no status from a group
    x_bus.advance(0.001)
    assert [x_bus.servo(i).get("led") for i in (1, 2, 3)] == [1, 1, 0]


def test_control_table_backup_and_restore(x_bus: SimBus) -> None:
    port, ph = port_for(x_bus), ph2()
    t = x_bus.transport()

    def backup(op: int) -> int:
        t.write(
            dxl2.encode_instruction(
                1, dxl2.Instruction.CONTROL_TABLE_BACKUP, bytes((op,)) + dxl2.BACKUP_MAGIC
            )
        )
        (status,) = dxl2.StatusParser().feed(t.read(11, t.now() + 0.01))
        return status.error  # type: ignore[union-attr]

    assert ph.write2ByteTxRx(port, 1, 84, 1234) == (OK, 0)  # position P gain
    assert backup(1) == 0
    assert ph.read1ByteTxRx(port, 1, 147) == (1, OK, 0)  # backup ready
    assert ph.write2ByteTxRx(port, 1, 84, 10) == (OK, 0)
    assert backup(2) == 0
    assert ph.read2ByteTxRx(port, 1, 84) == (1234, OK, 0)
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    assert backup(1) == dxl2.ErrorNumber.ACCESS  # torque must be off


def test_a_servo_without_supply_does_not_move_and_never_crashes_the_bus() -> None:
    """0 V gives no torque and no top speed: goals are taken, the shaft stays, nothing raises."""
    from smhw.sim import sim_bus as _sim_bus

    sim = _sim_bus({1: "xl430-w250"}, return_delay=0)
    servo = sim.servo(1)
    servo.supply_voltage = 0.0
    start = servo.get("present_position")
    assert servo.write(64, b"\x01", sim.clock.now()) is None
    assert servo.write(116, (start + 900).to_bytes(4, "little"), sim.clock.now()) is None
    sim.advance(0.5)
    assert abs(sim.servo(1).get("present_position") - start) <= 1


def test_sign_magnitude_bits_above_the_sign_bit_are_ignored_not_fatal() -> None:
    """A Feetech field written with stray high bits (homing offset 00 F0: bits 12-15) is stored and
    read back without them; the servo still answers."""
    from smhw.drivers import open_bus
    from smhw.sim import sim_bus as _sim_bus

    sim = _sim_bus({1: "sts3215"}, return_delay=0)
    with open_bus(sim) as bus:
        bus.ping(1)
        body = bytes((1, 5, 3, 31, 0x00, 0xF8))  # WRITE id 1 @31: 00 F8 (sign bit 11 and bits 12-15)
        packet = b"\xff\xff" + body + bytes((~sum(body) & 0xFF,))
        bus.port.send(packet)
        status = bus.transport.read(6, bus.transport.now() + 0.01)
        assert status[:5] == b"\xff\xff\x01\x02\x00"  # acknowledged, no error
        assert bus.read(1, "homing_offset") == 0  # magnitude 0, negative sign: 0


def test_the_offset_the_firmware_ignores_in_position_mode_is_the_models() -> None:
    """|Homing Offset| above the model's position_mode_offset_limit (1024 on the X series) is
    ignored in position mode; the simulator reads that limit from the model, as the calibration
    loader does, rather than a copy of the number."""
    import dataclasses

    from smhw.servos import get_model
    from smhw.sim.servo import make_servo

    x = get_model("xl430-w250")
    assert x.position_mode_offset_limit == 1024
    ignored = make_servo(x, 1, position_ticks=2048, registers={"homing_offset": 1500})
    assert ignored.present_position == 2048
    wider = dataclasses.replace(x, position_mode_offset_limit=2000)
    honoured = make_servo(wider, 1, position_ticks=2048, registers={"homing_offset": 1500})
    assert honoured.present_position == 2048 + 1500
