"""The calibration file against the servos' EEPROM: the start-up check reports, --apply rewrites."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from smhw.calibration.eeprom import apply, check_eeprom, compare
from smhw.calibration.problems import CalibrationError
from smhw.calibration.puppet import load_uncalibrated
from smhw.runtime.buses import Link, open_links
from smhw.runtime.checks import STARTUP_CHECKS, CheckContext, StartupError
from smhw.runtime.config import Puppet, load_puppet
from smhw.runtime.session import play
from smhw.sim import SimBus

from .conftest import CONFIGS, Run, random_mounts, run_all, steps_doc

SO101 = CONFIGS / "so101.toml"


@pytest.fixture
def calibrated(
    tmp_path: Path, start_run: Callable[..., Run], write_steps: Callable[..., Path]
) -> tuple[Puppet, dict[str, SimBus]]:
    """An SO-101 calibrated on the simulator: the puppet loaded with its file, and its servos."""
    puppet = load_uncalibrated(SO101)
    run = start_run(SO101, write_steps(steps_doc(puppet, random_mounts(puppet, seed=3))))
    run_all(run, tmp_path / "cal.toml")
    run.close()
    return load_puppet(SO101, calibration=tmp_path / "cal.toml"), run.sims


def _links(puppet: Puppet, sims: dict[str, SimBus]) -> list[Link]:
    return open_links(puppet, sims)


def test_freshly_calibrated_servos_match(calibrated: tuple[Puppet, dict[str, SimBus]]) -> None:
    puppet, sims = calibrated
    links = _links(puppet, sims)
    assert compare(puppet, links) == []
    assert check_eeprom(CheckContext(puppet, links)) == []


def test_a_replaced_servo_is_reported_then_applied(calibrated: tuple[Puppet, dict[str, SimBus]]) -> None:
    puppet, sims = calibrated
    bus = sims["arm"]
    spare = bus.servo(3)  # the elbow servo swapped for a spare: factory offset and limits
    for name, value in (("homing_offset", 0), ("min_angle_limit", 0), ("max_angle_limit", 4095)):
        spare._set(name, value)
    links = _links(puppet, sims)
    found = compare(puppet, links)
    assert {(m.servo, m.register, m.level) for m in found} == {
        ("elbow_flex", "homing_offset", "error"),
        ("elbow_flex", "min_angle_limit", "warning"),
        ("elbow_flex", "max_angle_limit", "warning"),
    }
    findings = check_eeprom(CheckContext(puppet, links))
    errors = [f for f in findings if f.level == "error"]
    assert len(errors) == 1 and "elbow_flex" in str(errors[0])
    assert (
        f"`smhw calibrate {puppet.path} --apply --calibration {puppet.calibration_source} --bus URL`"
        in str(errors[0])
    )  # a command to run as printed (but for the bus)

    # the runtime refuses to start on it (with this check in its list), before any torque
    with pytest.raises(StartupError, match=r"elbow_flex .* EEPROM homing_offset is 0, the calibration says"):
        play(puppet, [], sims, duration=0.1, checks=[*STARTUP_CHECKS, check_eeprom])
    assert all(s.get("torque_enable") == 0 for s in bus.servos)

    written = apply(puppet, links)
    assert len(written) == 3
    assert compare(puppet, links) == []
    cal = puppet.servo("elbow_flex").calibration
    assert (spare.get("homing_offset"), spare.get("min_angle_limit"), spare.get("max_angle_limit")) == (
        cal.homing_offset,
        cal.range_min,
        cal.range_max,
    )


def test_apply_turns_torque_off_only_when_allowed(calibrated: tuple[Puppet, dict[str, SimBus]]) -> None:
    puppet, sims = calibrated
    links = _links(puppet, sims)
    servo = sims["arm"].servo(2)
    servo._set("homing_offset", 7)
    links[0].bus.torque_on([2])
    with pytest.raises(CalibrationError, match=r"shoulder_lift: .*has torque on"):
        apply(puppet, links)
    assert servo.get("homing_offset") == 7
    apply(puppet, links, torque_off=True)
    assert servo.get("homing_offset") == puppet.servo("shoulder_lift").calibration.homing_offset
    assert servo.get("torque_enable") == 0


def test_uncalibrated_puppet_has_nothing_to_compare(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SMHW_CONFIG_DIR", str(tmp_path))  # no calibration file anywhere
    plain = load_puppet(SO101)
    assert not plain.calibrated
    assert check_eeprom(CheckContext(plain, [])) == []  # nothing read: there are no buses at all
