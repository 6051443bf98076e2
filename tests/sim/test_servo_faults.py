"""The timed servo faults of a SPEC, ``hold@IDS:T1-T2`` and ``heat:T/CELSIUS``: parsed like
the others, and acting on the bus's clock through the servo's own firmware (overload and
overheating error bits, the Shutdown register), as ``SimServo.hold`` / ``.ambient`` do in process.

Over a pty they are tested in ``test_serve.py``'s way, with ``smhw sim serve --faults``."""

from __future__ import annotations

import math
import select
import subprocess
import sys
import time
from pathlib import Path

import dynamixel_sdk as dxl
import pytest

from smhw.errors import ConfigError
from smhw.sim import SimBus, sim_bus
from smhw.sim.faults import FaultPlan, parse_spec

from .conftest import port_for

OK = dxl.COMM_SUCCESS
PRESENT_POSITION, PRESENT_TEMPERATURE, GOAL_POSITION, TORQUE_ENABLE = 132, 146, 116, 64
OVERLOAD, OVERHEAT = 0x20, 0x04  # Hardware Error Status bits (XL430, e-manual)


# -- the grammar ------------------------------------------------------------------------------


def test_hold_and_heat_parse_like_unplug_and_brownout() -> None:
    hold, forever, heat, room = parse_spec("hold@2:1.5-3s, hold@1+3:500ms, heat@3:10s/110C, heat:2s/-5°C")
    assert (hold.kind, hold.ids, hold.start, hold.end) == ("hold", frozenset({2}), 1.5, 3.0)
    assert (forever.ids, forever.start, forever.end) == (frozenset({1, 3}), 0.5, None)
    assert (heat.kind, heat.ids, heat.start, heat.celsius) == ("heat", frozenset({3}), 10.0, 110.0)
    assert (room.ids, room.celsius) == (None, -5.0)  # no @IDS: the air around every servo
    assert parse_spec("heat@1:0/90")[0].celsius == 90.0


def test_a_hold_with_an_end_is_released_then_in_time_order() -> None:
    plan = FaultPlan.parse("heat@1:2s/80,hold@1:1s-3s,unplug@2:2.5s,brownout:0.5s")
    got = [(f.kind, f.start) for f in plan.events()]
    assert got == [("brownout", 0.5), ("hold", 1.0), ("heat", 2.0), ("unplug", 2.5), ("release", 3.0)]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("hold:1s", "'hold:1s': say which servos, e.g. hold@2:1s-3s"),
        ("hold@1:2s-1s", "'hold@1:2s-1s': the release time must come after the hold time"),
        ("hold@1:2s-2s", "must come after"),
        ("hold@1:soon", "'hold@1:soon': bad time 'soon': write seconds like 1.5, 1.5s or 1500ms"),
        ("hold@1:1s-later", "'hold@1:1s-later': bad time 'later'"),
        ("hold@x:1s", "'hold@x:1s': servo IDs must be numbers joined by '+'"),
        ("heat@3:10s", "'heat@3:10s': heat needs T/CELSIUS, the time and the ambient it sets"),
        ("heat@3:10s/hot", "'heat@3:10s/hot': bad temperature 'hot': write degrees Celsius like 110, 110C"),
        ("heat@3:10s/", "bad temperature ''"),
        ("heat@3:10s/90F", "bad temperature '90F'"),
        ("heat@3:10s/200C", "'heat@3:10s/200C': an ambient of 200 °C is outside -40..125 °C"),
        ("heat@3:10s/-41", "outside -40..125 °C"),
        ("heat@3:then/90", "'heat@3:then/90': bad time 'then'"),
        (
            "freeze@1:1s",
            "unknown fault 'freeze'; known: drop, late, corrupt, truncate, noise, unplug, "
            "brownout, hold, heat",
        ),
    ],
)
def test_bad_hold_and_heat_items_name_the_item_and_what_is_allowed(spec: str, message: str) -> None:
    with pytest.raises(ConfigError, match="--faults") as err:
        parse_spec(spec)
    assert message in str(err.value)


def test_a_bad_time_or_probability_names_its_item_too() -> None:
    with pytest.raises(ConfigError, match=r"--faults: 'late:0.1/soon': bad time 'soon'"):
        parse_spec("drop:0.1, late:0.1/soon")
    with pytest.raises(ConfigError, match=r"--faults: 'drop@2:lots': bad probability 'lots'"):
        parse_spec("drop@2:lots")


def test_a_servo_fault_on_a_missing_servo_is_refused() -> None:
    with pytest.raises(
        ConfigError, match=r"'hold@7:1s': no servo 7 on the simulated bus; bus 'sim' has IDs 1"
    ):
        FaultPlan.parse("hold@7:1s").check_servo_ids({"sim": [1]})
    with pytest.raises(ConfigError, match=r"'heat@2\+7:1s/90': no servo 7"):
        FaultPlan.parse("heat@2+7:1s/90").check_servo_ids({"sim": [1, 2]})


# -- on the bus's clock, through the firmware ------------------------------------------------


def _xl430s(faults: str) -> tuple[SimBus, dxl.PortHandler, dxl.PacketHandler]:
    bus = sim_bus({1: "xl430-w250", 2: "xl430-w250"}, baudrate=1_000_000, return_delay=0, faults=faults)
    port, ph = port_for(bus), dxl.PacketHandler(2.0)
    for sid in (1, 2):
        assert ph.write1ByteTxRx(port, sid, TORQUE_ENABLE, 1)[:2] == (OK, 0)
    return bus, port, ph


def _goal(t: float) -> int:
    """Back and forth every 0.5 s until 3 s, then far out at 4000 (so a shaft held at 3 s strains)."""
    return 4000 if t >= 3.0 else (3000 if math.floor(t / 0.5) % 2 else 1000)


def _seesaw(bus: SimBus, port: dxl.PortHandler, ph: dxl.PacketHandler, until: float) -> list[tuple]:
    """Drive servos 1 and 2 to :func:`_goal` until bus time ``until`` exactly; every 50 ms read
    (time, servo 1's position, its error byte, servo 2's error byte)."""
    rows: list[tuple[float, int, int, int]] = []
    goal = None
    while (left := until - bus.clock.now()) > 0.01:
        t = bus.clock.now()
        if _goal(t) != goal:
            goal = _goal(t)
            for sid in (1, 2):
                ph.write4ByteTxRx(port, sid, GOAL_POSITION, goal)
        pos, result, error = ph.read4ByteTxRx(port, 1, PRESENT_POSITION)
        assert result == OK
        _, _, error2 = ph.read4ByteTxRx(port, 2, PRESENT_POSITION)
        rows.append((t, pos, error, error2))
        bus.advance(max(0.0, min(0.05, until - bus.clock.now())))
    bus.advance(max(0.0, left))
    return rows


def test_a_held_shaft_stays_put_and_the_firmware_flags_an_overload() -> None:
    """``hold@1:1s-2s`` blocks servo 1 from bus time 1 s to 2 s (too short to overload: it moves
    again after), ``hold@1:3s`` for good: 2 s of saturated output later the firmware sets the
    overload bit and drops torque (XL430 Shutdown 52 includes overload). Servo 2 is not touched."""
    bus, port, ph = _xl430s("hold@1:1s-2s,hold@1:3s")
    rows = _seesaw(bus, port, ph, 6.0)

    def positions(a: float, b: float) -> list[int]:
        return [pos for t, pos, _, _ in rows if a <= t < b]

    assert max(positions(0.3, 1.0)) - min(positions(0.3, 1.0)) > 1000  # it moves before
    held = positions(1.0, 2.0)
    assert max(held) - min(held) <= 1  # blocked, though the goals keep changing
    assert max(positions(2.1, 3.0)) - min(positions(2.1, 3.0)) > 1000  # released, it moves again
    flagged = [t for t, _, error, _ in rows if error & 0x80]  # the Alert bit of the status
    assert flagged and 5.0 <= flagged[0] <= 5.2  # 2 s (OVERLOAD_TIME) of straining after 3 s
    assert all(error == 0 for t, _, error, _ in rows if t < 5.0)
    value, result, _ = ph.read1ByteTxRx(port, 1, 70)  # Hardware Error Status
    assert result == OK and value & OVERLOAD
    assert ph.read1ByteTxRx(port, 1, TORQUE_ENABLE)[0] == 0  # the firmware's shutdown
    assert all(e2 == 0 for *_, e2 in rows) and ph.read1ByteTxRx(port, 2, TORQUE_ENABLE)[0] == 1
    assert bus.servo(1).held  # no end: held for good


def test_heat_sets_the_ambient_and_the_servo_warms_to_its_limit() -> None:
    """``heat@2:10s/110C``: from bus time 10 s servo 2 warms towards 110 °C (its thermal time
    constant, not a jump); past its limit (XL430: 72 °C) the firmware flags overheating and drops
    torque. Servo 1, in the same room at 25 °C, stays cool."""
    bus, port, ph = _xl430s("heat@2:10s/110C")
    temps: list[tuple[float, int]] = []
    while bus.clock.now() < 120.0:
        value, result, _ = ph.read1ByteTxRx(port, 2, PRESENT_TEMPERATURE)
        assert result == OK
        temps.append((bus.clock.now(), value))
        bus.advance(1.0)
    before = [c for t, c in temps if t < 10.0]
    assert set(before) == {25}
    at = {round(t): c for t, c in temps}
    assert 25 < at[20] < at[30] < at[40] < 72  # warming, on its time constant
    limit = ph.read1ByteTxRx(port, 2, 31)[0]  # Temperature Limit
    assert limit == 72
    value, result, _ = ph.read1ByteTxRx(port, 2, 70)
    assert result == OK and value & OVERHEAT
    assert ph.read1ByteTxRx(port, 2, TORQUE_ENABLE)[0] == 0
    assert bus.servo(2).ambient == 110.0 and bus.servo(2).temperature > limit
    assert ph.read1ByteTxRx(port, 1, PRESENT_TEMPERATURE)[0] == 25
    assert ph.read1ByteTxRx(port, 1, 70)[0] == 0


def test_the_spec_and_the_python_api_are_one_fault() -> None:
    """The same hold by SPEC and by ``SimServo.hold``/``release`` at the same bus times give the
    same bytes: one definition of the fault."""
    spec_bus, spec_port, spec_ph = _xl430s("hold@1:1s-2s,hold@1:3s")
    api_bus, api_port, api_ph = _xl430s("")
    spec_rows: list[tuple] = []
    api_rows: list[tuple] = []
    for until, action in ((1.0, "hold"), (2.0, "release"), (3.0, "hold"), (6.0, None)):
        spec_rows += _seesaw(spec_bus, spec_port, spec_ph, until)
        api_rows += _seesaw(api_bus, api_port, api_ph, until)
        assert api_bus.clock.now() == until
        if action:
            getattr(api_bus.servo(1), action)(until)
    assert len(spec_rows) > 100 and spec_rows == api_rows
    assert spec_ph.read1ByteTxRx(spec_port, 1, 70)[0] & OVERLOAD  # (and both overloaded)
    assert api_ph.read1ByteTxRx(api_port, 1, 70)[0] & OVERLOAD


# -- over a real pty -------------------------------------------------------------------------


def test_sim_serve_holds_a_servo_on_the_wall_clock() -> None:
    """``smhw sim serve --faults hold@1:0.5s``: a client on the pty sees servo 1 move, then stay
    blocked from 0.5 s after the server started though its goal is far, and 2 s of straining
    later (the goal is sent at 0.6 s) its overload alarm, on the wall clock."""
    smhw = Path(sys.executable).with_name("smhw")
    command = [str(smhw), "sim", "serve", "--servo", "1=xl430-w250", "--baud", "1000000", "--quiet"]
    proc = subprocess.Popen(
        [*command, "--faults", "hold@1:0.5s"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        ready, _, _ = select.select([proc.stdout], [], [], 20.0)
        assert ready, "smhw sim serve printed no pty path"
        path = proc.stdout.readline().strip()
        start = time.monotonic()  # the server's clock started a moment before: times here are later
        port, ph = dxl.PortHandler(path), dxl.PacketHandler(2.0)
        assert port.openPort() and port.setBaudRate(1_000_000)
        assert ph.write1ByteTxRx(port, 1, TORQUE_ENABLE, 1)[:2] == (OK, 0)
        assert ph.write4ByteTxRx(port, 1, GOAL_POSITION, 1000)[:2] == (OK, 0)
        rows: list[tuple[float, int, int]] = []
        far = False
        while (t := time.monotonic() - start) < 3.3:
            if t >= 0.6 and not far:
                far = ph.write4ByteTxRx(port, 1, GOAL_POSITION, 4000)[0] == OK
            pos, result, error = ph.read4ByteTxRx(port, 1, PRESENT_POSITION)
            if result == OK:
                rows.append((t, pos, error))
            time.sleep(0.02)
        port.closePort()
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    moved = [p for t, p, _ in rows if t < 0.45]
    held = [p for t, p, _ in rows if t > 0.55]
    assert moved and max(moved) - min(moved) > 300
    assert held and max(held) - min(held) <= 1 and min(held) < 3000
    alarm = [t for t, _, e in rows if e & 0x80]
    assert alarm and 2.5 < alarm[0] < 3.1, alarm[:1]  # straining from 0.6 s, + 2 s


def test_a_hold_lets_go_of_the_servo_it_blocked_even_after_its_id_changed() -> None:
    """``hold@1:1s-2s`` is a hand on servo 1's shaft: when the host gives that servo ID 5 during
    the hold, the release at 2 s still frees it (it used to look for ID 1 again and miss it, so
    the shaft stayed blocked for good), and the servo that takes ID 1 later is not touched."""
    bus, port, ph = _xl430s("hold@1:1s-2s")
    bus.advance(1.5)
    assert bus.servo(1).held
    assert ph.write1ByteTxRx(port, 1, TORQUE_ENABLE, 0)[:2] == (OK, 0)  # ID is in the EEPROM area
    assert ph.write1ByteTxRx(port, 1, 7, 5)[:2] == (OK, 0)  # ID (address 7) 1 -> 5
    bus.advance(1.0)
    assert not bus.servo(5).held
    assert ph.write1ByteTxRx(port, 5, TORQUE_ENABLE, 1)[:2] == (OK, 0)
    start = ph.read4ByteTxRx(port, 5, PRESENT_POSITION)[0]
    assert ph.write4ByteTxRx(port, 5, GOAL_POSITION, start + 1000)[1] == OK
    bus.advance(1.0)
    assert ph.read4ByteTxRx(port, 5, PRESENT_POSITION)[0] == start + 1000  # it moves again
