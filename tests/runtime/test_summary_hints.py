"""The summary's overrun hint names the cause the start-up check found: a bus too slow for the
rate is not a CPU to be given real-time priority."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from rich.console import Console

from smhw.model.targets import load_targets
from smhw.runtime import load_puppet, simulated_buses
from smhw.runtime.summary import print_summary

from .conftest import ARM, REACH, run_show


def _summary(result: object) -> str:
    console = Console(record=True, width=200)
    print_summary(result, console)  # type: ignore[arg-type]
    return " ".join(console.export_text().split())


def test_a_bus_too_slow_for_the_rate_is_named_instead_of_the_cpu(tmp_path: Path) -> None:
    slow = tmp_path / "slow.toml"
    slow.write_text(ARM.read_text().replace("baud = 1_000_000", "baud = 57600"))
    puppet = load_puppet(slow)
    _, result = run_show(
        puppet, load_targets(REACH, puppet.body), simulated_buses(puppet), rate=200, duration=0.3
    )
    assert result.timing.overrun_fraction > 0.5
    assert any("every cycle will overrun" in str(f) for f in result.findings)
    for virtual in (True, False):  # as on the simulator, and as the same run on hardware would read
        text = _summary(dataclasses.replace(result, virtual=virtual))
        assert "of the deadlines were missed: bus 'main' is too slow for 200 Hz" in text
        assert "raise the baud rate ([buses.NAME] baud" in text and "lower the rate (--rate" in text
        assert "--priority 50" not in text


def test_overruns_with_a_fast_enough_bus_still_suggest_priority(tmp_path: Path) -> None:
    puppet = load_puppet(ARM)
    _, result = run_show(puppet, [], simulated_buses(puppet), duration=0.2)
    assert result.findings == ()
    busy = dataclasses.replace(
        result, virtual=False, timing=dataclasses.replace(result.timing, overruns=result.timing.cycles // 2)
    )
    assert busy.timing.overrun_fraction > 0.4
    text = _summary(busy)
    assert "--priority 50 (runtime.priority)" in text and "too slow for" not in text
