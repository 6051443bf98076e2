"""Session._take_all (the usual cycle's reads filed at once) against the general path it
shortcuts: the same recording, goals, faults and counts when replies are lost, a servo overheats
or loses torque in a slow read taken in a shortcut cycle, or flags a hardware alarm."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest

from smhw.model.targets import Target
from smhw.runtime import Puppet, Session
from smhw.sim import SimBus

from .conftest import assert_goals_safe, play_session, sims_for
from .test_faults import At, _puppet


class Shortcut(Session):
    """The session as it is, counting the cycles the shortcut filed."""

    shortcut_cycles = 0

    def _take_all(self, reads: Sequence[Any], k: int) -> None:
        self.shortcut_cycles += 1
        super()._take_all(reads, k)


class GeneralOnly(Shortcut):
    """Every cycle's reads filed by the general path: the shortcut's condition (no servo failed
    yet) made false for the call, then put back as the failures say."""

    def _take_reads(self, reads: Sequence[Any], k: int) -> None:
        was = self._some_failed
        self._some_failed = True
        try:
            super()._take_reads(reads, k)
        finally:
            self._some_failed = was or not self.active.all()


def _heat(sims: dict[str, SimBus]) -> None:
    servo = sims["main"].servo(3)  # XL330: the watchdog acts above 65 °C
    servo.ambient = servo.temperature = 67.0


def _torque_drop(sims: dict[str, SimBus]) -> None:
    sim = sims["main"]
    servo = sim.servo(2)
    assert servo.write(servo.reg("torque_enable").address, bytes([0]), sim.clock.now()) is None


def _surge(sims: dict[str, SimBus]) -> None:
    sims["main"].servo(4).supply_voltage = 12.0  # an XL330 on 12 V: a hardware alarm


SCENARIOS: dict[str, tuple[dict[str, Any], Callable[[dict[str, SimBus]], None] | None]] = {
    "lost replies": ({"faults": "drop:0.03,corrupt:0.02", "seed": 5}, None),
    "overheating": ({}, _heat),
    "torque off": ({}, _torque_drop),
    "alarm": ({}, _surge),
}


def _show(
    kind: type[Shortcut], puppet: Puppet, targets: list[Target], out: Path, scenario: str
) -> tuple[Shortcut, Any, Any]:
    sim_kw, action = SCENARIOS[scenario]
    sims, goals = sims_for(puppet, **sim_kw)
    hooks = [At(0.4, lambda: action(sims))] if action is not None else []
    session = kind(puppet, sims)
    result = play_session(session, targets, record=out, hooks=hooks)
    assert_goals_safe(puppet, goals)
    return session, result, {key: g.values for key, g in goals.items()}


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_the_shortcut_files_reads_as_the_general_path_does(
    tmp_path: Path, reach: list[Target], scenario: str
) -> None:
    puppet = _puppet(tmp_path, on_fault="continue", retries=0)
    a, result_a, goals_a = _show(Shortcut, puppet, reach, tmp_path / "a.csv", scenario)
    b, result_b, goals_b = _show(GeneralOnly, puppet, reach, tmp_path / "b.csv", scenario)
    assert a.shortcut_cycles > 50 and b.shortcut_cycles == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert goals_a == goals_b
    assert result_a.faults == result_b.faults and result_a.servos == result_b.servos
    assert result_a.clamps == result_b.clamps and result_a.reason == result_b.reason
    if scenario == "lost replies":
        assert result_a.faults == () and sum(s.missed_reads for s in result_a.servos) > 5
    else:
        assert len(result_a.faults) == 1  # the fault happened, after cycles the shortcut filed
