"""Faults during a show: nothing escapes, no unsafe goal reaches a servo, the policy is applied, the
recording stays whole. Faults are made on the simulator (unplug, brown-out, hold, heat, supply)."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from smhw.drivers import open_bus
from smhw.model.targets import Target
from smhw.runtime import CycleInfo, PlayResult, Puppet, Session, load_puppet, play
from smhw.sim import SimBus

from .conftest import (
    ARM,
    Goals,
    Servers,
    assert_goals_safe,
    column,
    read_csv,
    run_show,
    sims_for,
    two_bus_arm,
)


class At:
    """A cycle hook that does something once, at show time ``t``; remembers the cycle."""

    columns = ()

    def __init__(self, t: float, action: Callable[[], None]) -> None:
        self.t = t
        self.action = action
        self.cycle: int | None = None

    def __call__(self, info: CycleInfo) -> list[float]:
        if self.cycle is None and info.t >= self.t:
            self.cycle = info.cycle
            self.action()
        return []


def _variant(tmp_path: Path, **replace: str) -> Puppet:
    text = ARM.read_text()
    for old, new in replace.items():
        old = old.replace("_", " ")
        assert old in text, old
        text = text.replace(old, new, 1)
    p = tmp_path / "arm.toml"
    p.write_text(text)
    return load_puppet(p)


def _puppet(tmp_path: Path, on_fault: str = "stop", fault: str = "rest", retries: int = 1) -> Puppet:
    text = ARM.read_text().replace(
        "ramp_time = 0.5",
        f'ramp_time = 0.5\nfault = "{fault}"\n\n'
        f'[runtime.watchdog]\nmissed_cycles = 5\non_fault = "{on_fault}"',
    )
    text = text.replace("baud = 1_000_000", f"baud = 1_000_000\nretries = {retries}")
    p = tmp_path / "arm.toml"
    p.write_text(text)
    return load_puppet(p)


def _intact(path: Path, result: PlayResult) -> tuple[list[str], list[list[str]]]:
    header, rows = read_csv(path)
    assert len(rows) == result.rows == result.timing.cycles
    assert all(len(r) == len(header) for r in rows)
    t = np.array(column(header, rows, "t"))
    assert np.all(np.diff(t) > 0)
    return header, rows


def _torque(sims: dict[str, SimBus], puppet: Puppet) -> list[int]:
    return [sims[s.bus].servo(s.id).get("torque_enable") for s in puppet.servos]


def _run(
    puppet: Puppet, targets: list[Target], tmp_path: Path, hook: At | None = None, **kw: object
) -> tuple[PlayResult, dict[tuple[str, int], Goals], dict[str, SimBus], Path]:
    duration = kw.pop("duration", None)
    sims, goals = sims_for(puppet, **kw)
    out = tmp_path / "show.csv"
    hooks = [hook] if hook is not None else []
    _, result = run_show(puppet, targets, sims, record=out, hooks=hooks, duration=duration)
    assert_goals_safe(puppet, goals)
    return result, goals, sims, out


def test_an_unplugged_servo_stops_the_show_within_the_watchdog_window(
    tmp_path: Path, reach: list[Target]
) -> None:
    p = _puppet(tmp_path)
    box: dict[str, SimBus] = {}
    hook = At(0.6, lambda: box["main"].unplug(2))
    sims, goals = sims_for(p)
    box.update(sims)
    out = tmp_path / "show.csv"
    _, result = run_show(p, reach, sims, record=out, hooks=[hook])
    assert_goals_safe(p, goals)
    assert result.reason == "fault" and result.policy == "rest"
    (event,) = result.faults
    assert (event.servo, event.joints, event.bus, event.id, event.cause) == (
        "elbow",
        "arm.elbow",
        "main",
        2,
        "no reply",
    )
    # each failed read waits out its timeouts, so the cycles after the unplug overrun and run every
    # other deadline: the fault is seen by the first cycle that runs once the window has passed
    window = p.runtime.watchdog.missed_cycles
    assert hook.cycle is not None and window <= event.cycle - hook.cycle <= window + 1
    assert "elbow (arm.elbow; bus 'main', id 2): no reply" in str(event)
    # the detail splits the silent cycles into reads asked and left unanswered (the summary's
    # "missed" column) and cycles the overruns skipped, so the two numbers do not seem to disagree
    found = re.fullmatch(
        r"no position reply for (\d+) cycles "
        r"\((\d+) reads unanswered, (\d+) cycles skipped by overruns\) \(.*\)",
        event.detail,
    )
    assert found, event.detail
    silent, unanswered, skipped = map(int, found.groups())
    (elbow_report,) = [s for s in result.servos if s.name == "elbow"]
    assert silent >= window and unanswered == elbow_report.missed_reads and unanswered + skipped == silent
    assert event.t - 0.06 < result.show_time <= event.t  # the show stopped as soon as it was seen
    # the others ramped to rest and went limp; the elbow is not written after it failed
    assert _torque(sims, p)[0] == 0 and _torque(sims, p)[2:] == [0, 0]
    assert result.torque_on_at_end == ("elbow",)  # it cannot hear the torque-off: reported, not hidden
    t_fail = goals[("main", 2)].values
    assert all(t <= t_fail[-1][0] for t, _ in t_fail)
    header, rows = _intact(out, result)
    elbow = column(header, rows, "arm.elbow.measured")
    n_after = sum(1 for r in rows if float(r[0]) > event.t)
    assert n_after > 10 and all(math.isnan(v) for v in elbow[-n_after:])


@pytest.mark.parametrize(
    ("delay", "missed_cycles", "reason"),
    [(0.03, 5, "finished"), (0.06, 5, "fault"), (0.06, 8, "finished")],
)
def test_missed_cycles_is_a_time_window(
    tmp_path: Path, reach: list[Target], delay: float, missed_cycles: int, reason: str
) -> None:
    """One servo's reply stalls once (docs/runtime.md, "The watchdog"): at 100 Hz a 30 ms stall
    fits the default window of 5 periods; a 60 ms stall does not, since the cycles the failed
    reads' timeouts overran count as time without news, and a window of 8 rides it out."""
    text = ARM.read_text().replace(
        "ramp_time = 0.5", f"ramp_time = 0.5\n\n[runtime.watchdog]\nmissed_cycles = {missed_cycles}"
    )
    (tmp_path / "arm.toml").write_text(text)
    p = load_puppet(tmp_path / "arm.toml")
    assert p.runtime.rate == 100 and p.runtime.watchdog.missed_cycles == missed_cycles
    sims, goals = sims_for(p)
    hook = At(0.6, lambda: sims["main"].faults.once("late", 2, delay))
    _, result = run_show(p, reach, sims, hooks=[hook])
    assert_goals_safe(p, goals)
    assert hook.cycle is not None
    assert result.reason == reason
    (elbow,) = [s for s in result.servos if s.name == "elbow"]
    assert elbow.missed_reads >= 1  # the stall was seen either way
    if reason == "fault":
        # the servos after the elbow in the read wait for its reply, so they go silent too
        assert "elbow" in [e.servo for e in result.faults]
        for e in result.faults:
            found = re.match(r"no position reply for (\d+) cycles", e.detail)
            assert e.cause == "no reply" and found and int(found.group(1)) >= missed_cycles
    else:
        assert not result.faults


def test_with_on_fault_continue_the_rest_of_the_puppet_goes_on(tmp_path: Path, reach: list[Target]) -> None:
    p = _puppet(tmp_path, on_fault="continue")
    box: dict[str, SimBus] = {}
    hook = At(0.6, lambda: box["main"].unplug(2))
    sims, goals = sims_for(p)
    box.update(sims)
    _, result = run_show(p, reach, sims, hooks=[hook])
    assert_goals_safe(p, goals)
    assert result.reason == "finished" and len(result.faults) == 1
    assert result.show_time == pytest.approx(result.duration, abs=0.011)
    shoulder = result.servos[0]
    assert shoulder.fault is None and shoulder.worst_tracking < 0.1
    torque = _torque(sims, p)
    assert torque[0] == 0 and torque[2:] == [0, 0]
    assert result.torque_on_at_end == ("elbow",)  # unplugged for good: it never heard the torque-off


def test_two_percent_dropped_and_corrupted_replies_do_not_stop_the_show(
    tmp_path: Path, reach: list[Target]
) -> None:
    p = _puppet(tmp_path, retries=0)
    result, _, sims, out = _run(p, reach, tmp_path, faults="drop:0.02,corrupt:0.02", seed=3)
    assert result.reason == "finished" and result.faults == ()
    assert sims["main"].stats.faults > 20  # the faults really happened
    assert sum(s.missed_reads for s in result.servos) > 10  # ... and were ridden out as stale reads
    assert all(s.worst_tracking < 0.1 for s in result.servos)
    header, rows = _intact(out, result)
    measured = np.array(column(header, rows, "arm.shoulder.measured"))
    assert 0 < np.isnan(measured).sum() < 0.1 * len(rows)  # empty where the reply was lost
    assert _torque(sims, p) == [0, 0, 0, 0]


def test_a_brown_out_ends_torque_safe(tmp_path: Path, reach: list[Target]) -> None:
    p = _puppet(tmp_path)
    box: dict[str, SimBus] = {}
    hook = At(0.5, lambda: box["main"].brown_out(0.1))
    sims, goals = sims_for(p)
    box.update(sims)
    out = tmp_path / "show.csv"
    _, result = run_show(p, reach, sims, record=out, hooks=[hook])
    assert_goals_safe(p, goals)
    assert result.reason == "fault"
    assert {e.cause for e in result.faults} <= {"no reply", "torque off"} and result.faults
    assert _torque(sims, p) == [0, 0, 0, 0]
    assert result.torque_on_at_end == ()
    _intact(out, result)


def test_a_held_servo_overloads_and_the_policy_is_applied(tmp_path: Path, reach: list[Target]) -> None:
    p = _puppet(tmp_path)
    box: dict[str, SimBus] = {}

    def hold() -> None:
        sim = box["main"]
        sim.servo(1).hold(sim.clock.now())

    sims, goals = sims_for(p)
    box.update(sims)
    out = tmp_path / "show.csv"
    _, result = run_show(p, reach, sims, record=out, hooks=[At(0.3, hold)], duration=4.0)
    assert_goals_safe(p, goals)
    assert result.reason == "fault" and result.policy == "rest"
    (event,) = result.faults
    assert (event.servo, event.id, event.cause) == ("shoulder", 1, "overload")
    assert "overload" in event.detail
    assert event.t > 2.0  # the firmware waits 2 s of saturated output before it flags the overload
    assert _torque(sims, p) == [0, 0, 0, 0]
    header, rows = _intact(out, result)
    # the hold shows in the recording: measured stays put while the model's command moves on
    shoulder = np.array(column(header, rows, "arm.shoulder.measured"))
    command = np.array(column(header, rows, "arm.shoulder"))
    t = np.array(column(header, rows, "t"))
    held = (t > 0.4) & (t < event.t)
    assert np.nanmax(np.abs(shoulder[held] - command[held])) > 0.1
    assert np.nanmax(shoulder[held]) - np.nanmin(shoulder[held]) < 0.01


def test_overheating_trips_within_the_slow_register_interval(tmp_path: Path, reach: list[Target]) -> None:
    p = _puppet(tmp_path)
    box: dict[str, SimBus] = {}

    def heat() -> None:
        servo = box["main"].servo(3)  # XL330: limit 70 °C, the watchdog acts above 65 °C
        servo.ambient = servo.temperature = 67.0

    hook = At(0.4, heat)
    sims, goals = sims_for(p)
    box.update(sims)
    _, result = run_show(p, reach, sims, hooks=[hook])
    assert_goals_safe(p, goals)
    (event,) = result.faults
    assert (event.servo, event.cause) == ("wrist", "overheating")
    assert "67 °C is above 65 °C" in event.detail
    assert hook.cycle is not None and event.cycle - hook.cycle <= p.runtime.slow_every
    assert _torque(sims, p) == [0, 0, 0, 0]


def test_an_input_voltage_alarm_trips_at_once(tmp_path: Path, reach: list[Target]) -> None:
    p = _puppet(tmp_path, on_fault="continue")
    box: dict[str, SimBus] = {}

    def surge() -> None:
        box["main"].servo(4).supply_voltage = 12.0  # an XL330 (5 V) on the 12 V supply

    hook = At(0.4, surge)
    sims, goals = sims_for(p)
    box.update(sims)
    _, result = run_show(p, reach, sims, hooks=[hook])
    assert_goals_safe(p, goals)
    (event,) = result.faults
    assert (event.servo, event.cause) == ("grip", "input voltage")
    assert hook.cycle is not None and event.cycle - hook.cycle <= 2
    assert result.reason == "finished"


def test_a_servo_whose_torque_drops_is_caught(tmp_path: Path, reach: list[Target]) -> None:
    p = _puppet(tmp_path, fault="hold")
    box: dict[str, SimBus] = {}

    def drop() -> None:
        sim = box["main"]
        servo = sim.servo(2)
        assert servo.write(servo.reg("torque_enable").address, bytes([0]), sim.clock.now()) is None

    hook = At(0.4, drop)
    sims, goals = sims_for(p)
    box.update(sims)
    _, result = run_show(p, reach, sims, hooks=[hook])
    assert_goals_safe(p, goals)
    (event,) = result.faults
    assert (event.servo, event.cause) == ("elbow", "torque off")
    assert hook.cycle is not None and event.cycle - hook.cycle <= p.runtime.slow_every
    assert result.policy == "hold"  # the fault policy: the rest holds where it was
    assert _torque(sims, p) == [1, 0, 1, 1]
    assert set(result.torque_on_at_end) == {"shoulder", "wrist", "grip"}


def test_an_adapter_pulled_mid_show_ends_the_rest_of_the_puppet_torque_safe(
    tmp_path: Path, reach: list[Target], serve: Servers
) -> None:
    """Two buses over two ``smhw sim serve`` ptys, and one server killed mid-show: like a USB
    adapter pulled out, every call on its port now fails, flushing input included. Nothing
    escapes, its servos are reported (they can hear nothing), and the other bus ramps to rest and
    turns torque off."""
    config = two_bus_arm(tmp_path)
    puppet = load_puppet(config)
    main = serve("--servo", "1=xl430-w250", "--servo", "2=xl430-w250", "--baud", "1000000")
    b = serve("--servo", "3=xl330-m288", "--servo", "4=xl330-m288", "--baud", "1000000")
    hook = At(0.6, lambda: serve.kill(b))
    out = tmp_path / "show.csv"
    result = play(
        puppet,
        reach,
        {"main": f"dynamixel://{main}", "b": f"dynamixel://{b}"},
        record=out,
        hooks=[hook],
        handle_signals=False,
    )
    assert hook.cycle is not None
    assert result.reason == "fault" and result.policy == "rest"
    assert {e.servo for e in result.faults} == {"wrist", "grip"}
    assert all(e.cause == "bus error" and "is gone" in str(e) for e in result.faults)
    assert result.torque_on_at_end == ("wrist", "grip")
    _intact(out, result)
    with open_bus(f"dynamixel://{main}?baud=1000000") as bus:
        assert [bus.read(i, "torque_enable") for i in (1, 2)] == [0, 0]


def test_torque_off_tries_buses_whose_port_failed_last(tmp_path: Path, reach: list[Target]) -> None:
    """A port that failed may be wedged (each write then takes its wire time + 1 s before it gives
    up): the healthy buses' servos are turned off first."""
    config = two_bus_arm(tmp_path)
    puppet = load_puppet(config)
    sims, _ = sims_for(puppet)
    session = Session(puppet, sims)
    order: list[str] = []
    for link in session.links:
        inner = link.bus.torque_off

        def spy(servos: object = None, *, _name: str = link.name, _inner: object = inner) -> None:
            order.append(_name)
            _inner(servos)  # type: ignore[operator]

        link.bus.torque_off = spy  # type: ignore[method-assign]
    try:
        assert [link.name for link in session.links] == ["b", "main"]  # config order: b first
        session._ports_failed.add("b")
        session._torque_off_all(session.links)
    finally:
        session.close()
    assert order == ["main", "b"]
