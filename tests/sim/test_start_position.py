"""One meaning per name: ``position`` is rad and ``position_ticks`` an encoder count, in the
Python API as in a sim config file; non-finite numbers in a sim config file are file:line errors."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from smhw.errors import ConfigError
from smhw.servos import get_model
from smhw.sim import SimSettingError, make_servo
from smhw.sim.config import build_bus, load_config

STS = get_model("sts3215")


def _file(tmp_path: Path, line: str) -> Path:
    path = tmp_path / "bus.toml"
    path.write_text(f'[[servo]]\nid = 1\nmodel = "sts3215"\n{line}\n')
    return path


@pytest.mark.parametrize(
    ("line", "ticks"),
    [("position = 3.1416", 3.1416 / STS.position_scale), ("position_ticks = 1000", 1000.0), ("", 2048.0)],
)
def test_the_file_and_the_api_start_the_shaft_at_the_same_place(
    tmp_path: Path, line: str, ticks: float
) -> None:
    from_file = build_bus(load_config(_file(tmp_path, line))).servos[0]
    key, _, value = line.partition(" = ")
    from_api = make_servo(STS, 1, **({key: float(value)} if key else {}))  # type: ignore[arg-type]
    assert from_file.actual == pytest.approx(ticks) and from_api.actual == pytest.approx(ticks)


def test_an_encoder_count_given_as_position_is_refused() -> None:
    with pytest.raises(
        SimSettingError,
        match=r"^position must be a number within -50.2624..50.2624 rad \(sts3215's Goal Position",
    ):
        make_servo(STS, 3, position=1000)
    assert make_servo(STS, 3, position_ticks=1000).present_position == 1000
    with pytest.raises(SimSettingError, match=r"^give position \(rad\) or position_ticks, not both$"):
        make_servo(STS, 3, position=1.0, position_ticks=1000)


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_positions_are_refused_in_the_api(value: float) -> None:
    with pytest.raises(SimSettingError, match=r"^position must be a number within"):
        make_servo(STS, 1, position=value)
    with pytest.raises(SimSettingError, match=r"^position_ticks must be a finite encoder count"):
        make_servo(STS, 1, position_ticks=value)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("position = nan", r"4: servo\[0\].position: Input should be a finite number \(got nan\)"),
        ("position = inf", r"4: servo\[0\].position: Input should be a finite number \(got inf\)"),
        ("voltage = nan", r"4: servo\[0\].voltage: Input should be a finite number \(got nan\)"),
        (
            "position = 1000.0",
            r"4: servo\[0\].position: position must be a number within -50.2624..50.2624 rad",
        ),
    ],
)
def test_a_sim_config_file_refuses_non_finite_numbers_at_file_line_key(
    tmp_path: Path, line: str, message: str
) -> None:
    path = _file(tmp_path, line)
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(path))}:{message}"):
        load_config(path)
