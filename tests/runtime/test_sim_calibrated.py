"""`--bus sim` for a calibrated puppet: the simulated servos carry the calibration's EEPROM."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from smhw.calibration.data import Calibration, save
from smhw.calibration.eeprom import expected_registers
from smhw.runtime import load_puppet, simulated_buses
from smhw.runtime.buses import rest_angle

from .conftest import column, read_csv, run_show

OFFSET = {"so101": -700, "koch": 300}
"""A homing offset per puppet: Feetech STS (Present = Actual - Offset, wrapping), Dynamixel X
(Present = Actual + Offset within one turn)."""


@pytest.mark.parametrize("name", ["so101", "koch"])
def test_a_calibrated_puppet_plays_on_the_simulator(name: str, tmp_path: Path) -> None:
    base = load_puppet(name)
    cal = Calibration(
        puppet=name,
        servos={
            s.name: s.calibration.model_copy(update={"homing_offset": OFFSET[name]}) for s in base.servos
        },
    )
    puppet = load_puppet(name, calibration=save(cal, tmp_path / "cal.toml"))
    assert puppet.calibrated
    sims = simulated_buses(puppet)
    for s in puppet.servos:  # the EEPROM as `smhw calibrate` leaves it
        servo = next(v for v in sims[s.bus].servos if v.id == s.id)
        for register, value in expected_registers(s.model, s.calibration).items():
            assert servo.get(register) == value, (s.name, register)
    record = tmp_path / "still.csv"
    _, result = run_show(puppet, [], sims, duration=0.3, record=record)
    # the start-up check compares EEPROM and file: an offset missing from the simulated EEPROM
    # is an error there ("EEPROM homing_offset is 0, the calibration says ...")
    assert result.reason == "finished" and result.faults == ()
    assert [f for f in result.findings if "EEPROM" in str(f)] == []
    header, rows = read_csv(record)
    for s in puppet.servos:
        (chain, joint, _), *_ = s.joints
        measured = column(header, rows, f"{chain}.{joint}.measured")[0]
        want = rest_angle(puppet, s) if len(s.joints) == 1 else measured
        assert math.isclose(measured, want, abs_tol=1.5 * s.calibration.rad_per_tick), s.name


def test_a_refused_start_lists_its_errors_before_its_warnings(tmp_path: Path) -> None:
    from smhw.runtime.checks import StartupError

    from .conftest import ARM

    arm = load_puppet(ARM)
    sims = simulated_buses(arm)  # set up before the file below was written
    cal = Calibration(puppet="testarm", servos={s.name: s.calibration for s in arm.servos})
    elbow = cal.servos["elbow"].model_copy(update={"range_min": cal.servos["elbow"].range_min + 10})
    wrist = cal.servos["wrist"].model_copy(update={"homing_offset": 100})
    changed = cal.with_servo("elbow", elbow).with_servo("wrist", wrist)
    puppet = load_puppet(ARM, calibration=save(changed, tmp_path / "cal.toml"))
    with pytest.raises(StartupError) as info:
        run_show(puppet, [], sims, duration=0.1)
    lines = str(info.value).splitlines()
    assert lines[0].endswith("start-up checks failed; no torque was enabled:")
    assert lines[1].startswith("  - wrist (arm.")  # the servo named once, at the start
    assert "EEPROM homing_offset is 0, the calibration says 100" in lines[1]
    assert lines[2] == "  warnings (1; they alone would not stop the start):"
    assert lines[3].startswith("  - elbow (arm.") and "min_position_limit" in lines[3]
    assert len(lines) == 4
