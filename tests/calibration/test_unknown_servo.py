"""A calibration steps file that names a servo the puppet lacks gets the runtime's message
(``Puppet.unknown_servo_message``: the closest names, smhw.textsource.suggest), at its file, line and key."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from smhw.calibration.flow import Calibrator
from smhw.calibration.puppet import load_uncalibrated
from smhw.calibration.steps import load_steps
from smhw.errors import ConfigError

from .conftest import CONFIGS, steps_doc


def test_a_steps_file_naming_a_misspelt_servo_is_told_the_closest_name(
    write_steps: Callable[..., Path],
) -> None:
    puppet = load_uncalibrated(CONFIGS / "so101.toml")
    doc = steps_doc(puppet, {})
    doc["step"][1]["hand"]["elbow_flx"] = [0.1]
    with pytest.raises(ConfigError) as info:
        load_steps(write_steps(doc), puppet)
    assert info.value.key == "step[1].hand.elbow_flx"
    assert info.value.reason == "so101 has no servo 'elbow_flx'; did you mean 'elbow_flex'?"
    doc["step"][1]["hand"] = {"xyz": [0.1]}
    with pytest.raises(ConfigError) as info:
        load_steps(write_steps(doc, "other.toml"), puppet)
    assert info.value.reason == (
        "so101 has no servo 'xyz'; its servos are: elbow_flex, gripper, shoulder_lift, shoulder_pan, "
        "wrist_flex, wrist_roll"
    )


def test_the_calibrator_names_an_unknown_servo_with_the_puppets_one_message() -> None:
    puppet = load_uncalibrated(CONFIGS / "so101.toml")
    with pytest.raises(KeyError) as got:
        Calibrator(puppet, [], servos=["elbw_flex"])
    assert got.value.args[0] == puppet.unknown_servo_message("elbw_flex")
    assert "did you mean 'elbow_flex'" in got.value.args[0]
