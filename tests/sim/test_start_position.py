"""One meaning per name: ``position`` is rad and ``position_ticks`` an encoder count, in the
Python API as in a sim config file; non-finite numbers in a sim config file are file:line errors."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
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
        match=r"^servo 3 \(sts3215\): position must be a number within -50.2624..50.2624 rad "
        r"\(sts3215's Goal Position",
    ):
        make_servo(STS, 3, position=1000.0)
    assert make_servo(STS, 3, position_ticks=1000).present_position == 1000
    with pytest.raises(
        SimSettingError, match=r"^servo 3 \(sts3215\): give position \(rad\) or position_ticks, not both$"
    ):
        make_servo(STS, 3, position=1.0, position_ticks=1000)


@pytest.mark.parametrize(
    ("model", "count"), [("sts3215", 20), ("xl430-w250", 1000), ("xl430-w250", np.int64(7))]
)
def test_an_integer_position_is_refused_even_within_the_rad_range(model: str, count: object) -> None:
    """An int reads as an encoder count, yet 20 was taken as 20 rad (three turns) on an STS3215,
    1000 as 1000 rad on an XL430 (inside its extended position range). ``position`` takes rad as
    a float; 0 means the same shaft place either way (0 rad is tick 0) and is kept."""
    m = get_model(model)
    with pytest.raises(
        SimSettingError,
        match=rf"^servo 5 \({model}\): position is in rad, as a float; {count} is an integer, "
        rf"which reads as an encoder count: give position_ticks={count} for ticks, or "
        rf"position={count}.0 for rad$",
    ):
        make_servo(m, 5, position=count)  # type: ignore[arg-type]
    assert make_servo(m, 5, position=0).actual == make_servo(m, 5, position=0.0).actual == 0.0
    assert make_servo(m, 5, position=1.2).actual == pytest.approx(1.2 / m.position_scale)


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_positions_are_refused_in_the_api(value: float) -> None:
    with pytest.raises(SimSettingError, match=r"^servo 1 \(sts3215\): position must be a number within"):
        make_servo(STS, 1, position=value)
    with pytest.raises(SimSettingError, match=r"^servo 1 \(sts3215\): position_ticks must be a finite"):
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
