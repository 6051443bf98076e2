"""The calibration scripts that ship with smhw calibrate the SO-101 and the Koch on the simulator,
and the calibrated puppet then plays there (docs/calibration.md's "try it on the simulator")."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.calibration.data import load
from smhw.cli import main


@pytest.mark.parametrize("name", ["so101", "koch"])
def test_the_bundled_script_calibrates_and_the_result_plays(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)  # no configs/ here: names only, as after pip install
    cal = tmp_path / "cal.toml"
    args = [
        "calibrate",
        name,
        "--bus",
        "sim",
        "--non-interactive",
        "--steps",
        name,
        "--calibration",
        str(cal),
    ]
    assert main(args) == 0, capsys.readouterr().err
    servos = load(cal).servos
    assert len(servos) == 6
    assert servos["shoulder_pan"].direction == -1  # the script mounts it the other way round
    assert any(s.homing_offset != 0 for s in servos.values())
    show = tmp_path / "pan.toml"
    show.write_text('version = 1\n[[target]]\nchain = "arm"\nt = 1.0\nangles = { shoulder_pan = 0.3 }\n')
    capsys.readouterr()
    assert (
        main(["play", str(show), "--config", name, "--bus", "sim", "--calibration", str(cal), "--quiet"]) == 0
    )
    assert "the show finished" in capsys.readouterr().out
