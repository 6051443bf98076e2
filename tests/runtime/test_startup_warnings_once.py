"""`smhw play` prints each start-up warning once: in full on the progress console before the show
(while the operator can still stop it), and as a count in the summary's totals."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.calibration.data import Calibration, save
from smhw.runtime import buses, load_puppet

from .conftest import ARM, REACH


def test_an_eeprom_limit_warning_is_printed_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from smhw.cli import main

    arm = load_puppet(ARM)
    cal = Calibration(puppet="testarm", servos={s.name: s.calibration for s in arm.servos})
    elbow = cal.servos["elbow"].model_copy(update={"range_min": cal.servos["elbow"].range_min + 10})
    path = save(cal.with_servo("elbow", elbow), tmp_path / "cal.toml")
    real = buses.simulated_buses
    # the simulated servos keep the EEPROM of the config's own calibration: their position
    # limits differ from the file's (a warning, not an error)
    monkeypatch.setattr(buses, "simulated_buses", lambda puppet, **kw: real(arm, **kw))
    args = ["--config", str(ARM), "--calibration", str(path), "--bus", "sim", "--duration", "0.3"]
    code = main(["play", str(REACH), *args, "--quiet"])
    captured = capsys.readouterr()
    out, err = " ".join(captured.out.split()), " ".join(captured.err.split())
    assert code == 0, out + err
    both = out + " " + err
    assert both.count("min_position_limit") == 1, both
    assert "elbow (arm." in err and "min_position_limit" in err  # in full, before the show
    assert "start-up warnings 1 (printed before the show)" in out  # the summary counts it
