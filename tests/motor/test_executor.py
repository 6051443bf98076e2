"""Running machines against the real controller: operators, events, timing, and what is recorded."""

from __future__ import annotations

import math

import pytest

from smhw.model.chains import Body
from smhw.model.controller import Controller
from smhw.motor.compiler import compile_program
from smhw.motor.errors import ProgramRunError
from smhw.motor.events import Event
from smhw.motor.executor import INACTIVE, Executor
from smhw.motor.parser import parse_program

FEET = ("left_foot", "right_foot")
POSES = (
    "pose up: shoulder_flex = 60 deg, elbow_flex = 30 deg\n"
    "pose down: shoulder_flex = 10 deg, elbow_flex = 20 deg\n"
)
RATE = 100.0


def setup(text: str, body: Body) -> tuple[Executor, Controller]:
    cp = compile_program(parse_program(POSES + text, "t.smp"), body, feet=FEET)
    return Executor(cp), Controller(cp.body)


def run(ex: Executor, ctl: Controller, until: float, events: dict[int, list[Event]] | None = None) -> float:
    """Step at RATE until the program ends or ``until``; ``events`` by cycle index. Returns the end time."""
    k = 0
    t = 0.0
    while t <= until:
        t = k / RATE
        ex.step(t, ctl, (events or {}).get(k, []))
        ctl.advance(t)
        if ex.done:
            return t
        k += 1
    return t


def entered(ex: Executor, machine: str, label: str) -> list[float]:
    return [r.t for r in ex.transitions if r.machine == machine and r.label == label]


def test_sequence_loop_and_elapsed_timing(human: Body) -> None:
    ex, ctl = setup(
        "machine arm:\n    loop 3:\n        reach right_arm up in 0.5 s until elapsed\n"
        "        reach right_arm down in 0.25 s until elapsed\n",
        human,
    )
    end = run(ex, ctl, 10)
    assert ex.done
    assert [s.target.chain for s in ex.sent] == ["right_arm"] * 6
    times = [s.t for s in ex.sent]
    assert times == pytest.approx([0.0, 0.5, 0.75, 1.25, 1.5, 2.0], abs=0.011)
    assert [s.target.t - s.t for s in ex.sent] == pytest.approx([0.5, 0.25] * 3, abs=1e-9)
    assert end == pytest.approx(2.25, abs=0.011)


def test_reach_until_reached_waits_for_the_model(human: Body) -> None:
    ex, ctl = setup("machine arm:\n    reach right_arm up in 0.6 s\n", human)
    end = run(ex, ctl, 5)
    assert ex.done
    ident = ex.sent[0].id
    assert ctl.reached(ident)
    err = ctl.target_errors(ident)[2]
    assert err is not None and err <= human.chain("right_arm").loop.angle_tolerance
    assert end > 0.6  # the loop takes a movement time to get there
    # one cycle earlier it was not yet within tolerance
    ex2, ctl2 = setup("machine arm:\n    reach right_arm up in 0.6 s\n", human)
    run(ex2, ctl2, end - 2 / RATE)
    assert not ex2.done


def test_all_waits_for_every_branch_and_first_stops_the_others(human: Body) -> None:
    ex, ctl = setup(
        "machine m:\n    all:\n        wait 0.3 s\n    and:\n        wait 0.6 s\n    emit joined\n"
        "    first:\n        wait 0.2 s\n    or:\n        wait 1 s\n        reach right_arm up\n",
        human,
    )
    run(ex, ctl, 5)
    assert ex.done
    assert entered(ex, "m", "emit joined") == [pytest.approx(0.6, abs=0.011)]
    stopped = [r for r in ex.transitions if r.label == "(stopped)"]
    assert len(stopped) == 1 and stopped[0].t == pytest.approx(0.8, abs=0.011)
    assert not ex.sent  # the slow branch was stopped before its reach


def test_choose_takes_the_first_guard_that_fires(human: Body) -> None:
    text = (
        "machine m:\n    choose:\n        when contact(left_foot):\n            emit landed\n"
        "        after 0.5 s:\n            emit late\n"
    )
    ex, ctl = setup(text, human)
    run(ex, ctl, 2, {20: [Event("contact", "left_foot", 0.2)]})
    assert entered(ex, "m", "emit landed") and not entered(ex, "m", "emit late")
    ex, ctl = setup(text, human)
    run(ex, ctl, 2, {70: [Event("contact", "left_foot", 0.7)]})
    assert entered(ex, "m", "emit late") == [pytest.approx(0.5, abs=0.011)]


def test_events_are_seen_only_by_states_that_were_already_waiting(human: Body) -> None:
    # the second await starts in the cycle of the first contact and must not take that contact
    ex, ctl = setup(
        "machine m:\n    await contact(left_foot)\n    await contact(left_foot)\n    emit two\n", human
    )
    run(ex, ctl, 1, {10: [Event("contact", "left_foot", 0.1)]})
    assert not ex.done
    ex, ctl = setup(
        "machine m:\n    await contact(left_foot)\n    await contact(left_foot)\n    emit two\n", human
    )
    run(ex, ctl, 1, {10: [Event("contact", "left_foot", 0.1)], 30: [Event("contact", "left_foot", 0.3)]})
    assert ex.done and entered(ex, "m", "emit two") == [pytest.approx(0.3)]


def test_signals_synchronise_machines_within_a_cycle(human: Body) -> None:
    ex, ctl = setup(
        "machine a:\n    wait 0.3 s\n    emit go\n"
        "machine b:\n    await go\n    reach right_arm up in 0.4 s until elapsed\n",
        human,
    )
    run(ex, ctl, 2)
    assert [s.t for s in ex.sent] == [pytest.approx(0.3, abs=1e-9)]


def test_await_reached_of_a_chain(human: Body) -> None:
    ex, ctl = setup(
        "machine a:\n    reach right_arm up in 0.5 s until elapsed\nmachine b:\n    wait 0.1 s\n"
        "    await reached(right_arm)\n    emit there\n",
        human,
    )
    run(ex, ctl, 5)
    t = entered(ex, "b", "emit there")[0]
    assert t > 0.5
    assert ctl.reached(ex.sent[0].id)


def test_hold_keeps_the_last_target(human: Body) -> None:
    ex, ctl = setup(
        "machine m:\n    reach right_arm up in 0.5 s until elapsed\n    hold right_arm for 1 s\n"
        "    reach right_arm down in 0.5 s until elapsed\n",
        human,
    )
    run(ex, ctl, 5)
    first, held, last = ex.sent
    assert held.target.angles == first.target.angles and held.target.hold == 1.0
    assert last.t == pytest.approx(held.t + 1.0, abs=0.011)


def test_targets_stay_in_time_order_for_the_model(human: Body) -> None:
    ex, ctl = setup(
        "machine m:\n    reach right_arm up in 2 s until elapsed or contact(left_foot)\n"
        "    reach right_arm down in 0.2 s until elapsed\n",
        human,
    )
    run(ex, ctl, 4, {30: [Event("contact", "left_foot", 0.3)]})
    first, second = ex.sent
    assert second.t == pytest.approx(0.3, abs=0.011)  # the program moved on at the contact ...
    assert second.target.t > first.target.t  # ... and its target still comes after the one sent before


def test_recorded_state_values(human: Body) -> None:
    ex, ctl = setup("machine m:\n    all:\n        wait 0.2 s\n    and:\n        wait 0.4 s\n", human)
    assert ex.columns == ["fsm.m", "fsm.m.all4.1", "fsm.m.all4.2"]
    ex.step(0.0, ctl)
    v = ex.values()
    m = ex.program.machine("m")
    assert m.states[int(v[0])].label == "all (2 branches)"
    assert all(x != INACTIVE for x in v)
    run(ex, ctl, 2)
    v = ex.values()
    assert v[1] == INACTIVE and v[2] == INACTIVE
    assert m.states[int(v[0])].final


def test_a_loop_that_never_waits_is_stopped(human: Body) -> None:
    ex, ctl = setup("machine m:\n    loop 20000:\n        emit x\n", human)
    with pytest.raises(ProgramRunError) as info:
        ex.step(0.0, ctl)
    assert "the program does not wait" in str(info.value) and "t.smp:" in str(info.value)


def test_count_loops_of_instant_bodies_are_fine(human: Body) -> None:
    ex, ctl = setup("machine m:\n    loop 5:\n        emit x\n", human)
    ex.step(0.0, ctl)
    assert ex.done and len(entered(ex, "m", "emit x")) == 5


def test_program_start_is_logged(human: Body, caplog: pytest.LogCaptureFixture) -> None:
    ex, ctl = setup("machine m:\n    wait 0.1 s\n", human)
    with caplog.at_level("INFO", logger="smhw.motor"):
        run(ex, ctl, 1)
    text = caplog.text
    assert "m: [-1] -> [0] start (program start)" in text
    assert "wait 0.1 s" in text and "(after 0.1 s)" in text
    assert math.isfinite(ex.transitions[-1].t)


def test_a_branch_stopped_by_first_takes_no_step_in_the_cycle_it_is_stopped(human: Body) -> None:
    """``first:`` stops its other branches when one ends; a stopped branch that was inside an
    ``all:`` must not then see "all of its (now no) branches ended" and go on in the same cycle:
    it used to send the reach after the ``all:``, after the stop, and the chain went there
    instead of to the pose the program ends on."""
    ex, ctl = setup(
        "machine m:\n"
        "    first:\n"
        "        all:\n"
        "            wait 1 s\n"
        "        and:\n"
        "            wait 2 s\n"
        "        reach right_arm up in 0.5 s until elapsed\n"
        "    or:\n"
        "        await halt\n"
        "    reach right_arm down in 0.5 s until elapsed\n"
        "machine stopper:\n"
        "    wait 0.3 s\n"
        "    emit halt\n",
        human,
    )
    run(ex, ctl, 5)
    assert ex.done
    assert [s.target.t - s.t for s in ex.sent] == pytest.approx([0.5], abs=1e-9)
    assert ex.sent[0].t == pytest.approx(0.3, abs=0.011)  # only 'down', sent when halt came
    assert entered(ex, "m", "reach right_arm up in 0.5 s until elapsed") == []
