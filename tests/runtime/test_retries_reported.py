"""The summary counts the exchanges the bus tried again, per servo: what a noisy cable shows first."""

from __future__ import annotations

from rich.console import Console

from smhw.model.targets import Target
from smhw.runtime import Puppet
from smhw.runtime.summary import print_summary

from .conftest import run_show, sims_for


def test_retries_come_from_the_bus_and_reach_the_summary(arm: Puppet, reach: list[Target]) -> None:
    clean, _ = sims_for(arm)
    _, quiet = run_show(arm, reach, clean)
    assert all(s.retries == 0 for s in quiet.servos)
    noisy, _ = sims_for(arm, faults="drop:0.05", seed=3)
    session, result = run_show(arm, reach, noisy)
    health = session._links[0].bus.health()
    assert [s.retries for s in result.servos] == [health[s.id].retries for s in result.servos]
    assert sum(s.retries for s in result.servos) > 0
    console = Console(record=True, width=140)
    print_summary(result, console)
    text = console.export_text()
    total = sum(s.retries for s in result.servos)
    assert f"exchanges tried again {total} (no reply " in text and "retries" in text
    console = Console(record=True, width=140)
    print_summary(quiet, console)
    assert "no exchange tried again" in console.export_text()
