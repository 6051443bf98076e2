"""One message for a servo name the puppet lacks, wherever it is given: the start-up checks'
reads (CheckContext) and ``start_angles`` say it as a calibration steps file does
(tests/calibration/test_unknown_servo.py): ``Puppet.unknown_servo_message``, with the closest names
(smhw.textsource.suggest) or the full list."""

from __future__ import annotations

import pytest

from smhw.errors import ConfigError, SmhwError
from smhw.runtime import Session, load_puppet, simulated_buses
from smhw.runtime.checks import CheckContext, Finding

from .conftest import ARM


def test_a_check_reading_a_misspelt_servo_is_told_the_closest_name() -> None:
    arm = load_puppet(ARM)

    def misspelt(ctx: CheckContext) -> list[Finding]:
        ctx.read("elbw", "present_input_voltage")
        return []

    with Session(arm, simulated_buses(arm), checks=[misspelt]) as s, pytest.raises(SmhwError) as info:
        s.start()
    assert str(info.value) == "testarm has no servo 'elbw'; did you mean 'elbow'?"
    assert (
        arm.unknown_servo_message("xyz")
        == "testarm has no servo 'xyz'; its servos are: elbow, grip, shoulder, wrist"
    )


def test_start_angles_say_it_the_same_way() -> None:
    arm = load_puppet(ARM)
    with pytest.raises(ConfigError) as info:
        simulated_buses(arm, {"elbw": 0.1})
    assert info.value.reason == "testarm has no servo 'elbw'; did you mean 'elbow'?"
