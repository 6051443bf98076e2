"""Puppet-config mistakes named at the key that holds them: a velocity limit beyond the servo
model, a missing name, inline calibration values, a coupling of a joint already driven."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from smhw.errors import ConfigError
from smhw.runtime import load_puppet
from smhw.servos import get_model

from .conftest import ARM

ARM_TEXT = ARM.read_text()


def _error(tmp_path: Path, text: str) -> tuple[str, list[str]]:
    path = tmp_path / "puppet.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_puppet(path)
    return str(info.value), text.splitlines()


def _at(lines: list[str], start: str) -> int:
    """The 1-based line that starts with ``start`` (after the calibration table's header)."""
    return next(i for i, t in enumerate(lines, 1) if t.startswith(start))


def test_a_velocity_limit_beyond_the_servo_model_is_refused(tmp_path: Path) -> None:
    top = get_model("xl430-w250").max_speed
    assert 5.2 < top < 6.5  # 57 rpm: 300 °/s is within it, 400 °/s is not
    for value, hint in (
        ("300", " (300 °/s is 5.24 rad/s)"),
        ("400", ""),
        ("6.5", " (6.5 °/s is 0.11 rad/s)"),
    ):
        text = ARM_TEXT.replace('joint = "arm.elbow"', f'joint = "arm.elbow"\nmax_velocity = {value}')
        message, lines = _error(tmp_path, text)
        line = _at(lines, "max_velocity")
        assert message == (
            f"{tmp_path / 'puppet.toml'}:{line}: servos.elbow.max_velocity: {float(value):g} rad/s is "
            f"faster than an xl430-w250 can turn (its no-load speed is {top:.2f} rad/s = "
            f"{math.degrees(top):.0f} °/s): max_velocity is in rad/s of the servo angle{hint}; leave it "
            "out for the model's top speed"
        )
    at_top = ARM_TEXT.replace('joint = "arm.elbow"', f'joint = "arm.elbow"\nmax_velocity = {top!r}')
    path = tmp_path / "top.toml"
    path.write_text(at_top)
    assert load_puppet(path).servo("elbow").max_velocity == top  # the model's own speed is fine


def test_a_puppet_config_needs_a_name(tmp_path: Path) -> None:
    message, _ = _error(tmp_path, ARM_TEXT.replace('name = "testarm"\n', ""))
    assert message.startswith(
        f'{tmp_path / "puppet.toml"}: name: a puppet config needs a name, e.g. name = "puppet"'
    )
    assert "calibration/NAME.toml" in message
    # smhw release and calibrate read the config uncalibrated: the same message, not pydantic's
    from smhw.calibration.puppet import load_uncalibrated

    with pytest.raises(
        ConfigError, match=r'puppet.toml: name: a puppet config needs a name, e.g. name = "puppet"'
    ):
        load_uncalibrated(tmp_path / "puppet.toml")


@pytest.mark.parametrize(
    ("table", "key", "says"),
    [
        ("homing_offset = 3000", "homing_offset", "must be within -"),
        (
            "range_min = 0\nrange_max = 100",
            "range_min",
            "reference_ticks 2048 is outside range_min..range_max",
        ),
        ("reference_angle = 30", "reference_angle", "does not overlap what its joints allow"),
        (
            "reference_ticks = 3500\nreference_angle = -2.0",
            "reference_angle",
            "does not overlap what its joints allow",
        ),
    ],
)
def test_inline_calibration_mistakes_are_named_at_their_key(
    tmp_path: Path, table: str, key: str, says: str
) -> None:
    text = ARM_TEXT.replace("[calibration.elbow]\ndirection = -1", f"[calibration.elbow]\n{table}")
    message, lines = _error(tmp_path, text)
    line = _at(lines, key)
    assert message.startswith(f"{tmp_path / 'puppet.toml'}:{line}: calibration.elbow.{key}: "), message
    assert says in message


def test_a_coupling_of_a_joint_already_driven_is_named_at_its_joints_line(tmp_path: Path) -> None:
    text = ARM_TEXT.replace('joints = { "grip.a" = 1.0, "grip.b" = 0.5 }', 'joints = { "arm.elbow" = -1.0 }')
    message, lines = _error(tmp_path, text)
    line = _at(lines, 'joints = { "arm.elbow"')
    assert message == (
        f"{tmp_path / 'puppet.toml'}:{line}: servos.grip.joints.arm.elbow: joint arm.elbow is already "
        "driven by servo 'elbow'; one servo per joint"
    )
