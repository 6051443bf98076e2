from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from smhw.calibration.data import (
    Calibration,
    ServoCalibration,
    default_path,
    load,
    require_servos,
    save,
)
from smhw.errors import ConfigError


def _cal() -> Calibration:
    return Calibration(
        puppet="so101",
        servos={
            "shoulder_pan": ServoCalibration(
                bus="main",
                id=1,
                model="sts3215",
                homing_offset=-300,
                direction=-1,
                range_min=800,
                range_max=3300,
                reference_ticks=2048,
                reference_angle=0.0,
            ),
            "elbow": ServoCalibration.default("main", 3, "xl430-w250"),
        },
    )


def test_round_trip(tmp_path: Path) -> None:
    path = save(_cal(), tmp_path / "cal" / "so101.toml")
    back = load(path)
    assert back == _cal().model_copy(update={"created": back.created})
    assert back.servos["shoulder_pan"].homing_offset == -300
    assert not list(path.parent.glob("*.tmp")), "temporary file left behind"


def test_conversion_and_direction() -> None:
    c = _cal().servos["shoulder_pan"]
    assert c.ticks(0.0) == 2048
    # direction -1: a positive angle lowers the ticks
    assert c.ticks(math.pi / 2) == pytest.approx(2048 - 1024)
    assert c.angle(c.ticks(0.3)) == pytest.approx(0.3)
    lo, hi = c.angle_range()
    assert lo < 0 < hi


def test_default_is_mid_range() -> None:
    c = ServoCalibration.default("b", 2, "ax-12a")
    assert (c.reference_ticks, c.range_min, c.range_max, c.direction) == (512, 0, 1023, 1)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("range_min = 800", None),
        ("range_max = 700", "range_min (800) must be below range_max (700)"),
        ("homing_offset = -300", None),
        ("homing_offset = -3000", "homing_offset"),
        ("direction = -1", None),
        ("direction = 2", "direction"),
        ('model = "sts3215"', None),
        ('model = "sts3216"', "unknown servo model 'sts3216'"),
    ],
)
def test_validation_names_line_and_key(tmp_path: Path, edit: str, message: str | None) -> None:
    path = save(_cal(), tmp_path / "c.toml")
    text = path.read_text()
    key = edit.split(" = ")[0]
    lines = text.splitlines()
    start = lines.index("[servos.shoulder_pan]")
    for i in range(start, len(lines)):
        if lines[i].startswith(f"{key} = "):
            lines[i] = edit
            break
    path.write_text("\n".join(lines) + "\n")
    if message is None:
        load(path)
        return
    with pytest.raises(ConfigError) as exc:
        load(path)
    assert message in str(exc.value)
    assert str(path) in str(exc.value) and "servos.shoulder_pan" in str(exc.value)


def test_corrupt_file_is_an_error_not_replaced(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("format = 1\npuppet = \n")
    with pytest.raises(ConfigError, match=r"c.toml:2"):
        load(path)
    assert path.read_text() == "format = 1\npuppet = \n"


def test_newer_format_refused(tmp_path: Path) -> None:
    path = save(_cal(), tmp_path / "c.toml")
    path.write_text(path.read_text().replace("format = 1", "format = 7"))
    with pytest.raises(ConfigError, match="newer than this smhw"):
        load(path)


def test_failed_write_keeps_previous(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = save(_cal(), tmp_path / "c.toml")
    before = path.read_text()

    def boom(*a: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(ConfigError, match=r"c\.toml: cannot write it: disk full"):
        save(_cal().with_servo("elbow", ServoCalibration.default("main", 4, "xl430-w250")), path)
    assert path.read_text() == before
    assert not list(tmp_path.glob("*.tmp"))


def test_require_servos() -> None:
    cal = _cal()
    require_servos(
        cal, {"shoulder_pan": ("main", 1, "sts3215"), "elbow": ("main", 3, "xl430-w250")}, "x.toml"
    )
    with pytest.raises(
        ConfigError, match=r"'elbow' was calibrated as xl430-w250 id 3 .* config says xl430-w250 id 5"
    ):
        require_servos(
            cal, {"shoulder_pan": ("main", 1, "sts3215"), "elbow": ("main", 5, "xl430-w250")}, "x.toml"
        )


def test_default_path_env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("SMHW_CONFIG_DIR", str(tmp_path))
    assert default_path("my puppet") == tmp_path / "calibration" / "my_puppet.toml"
