"""Body-config mistakes a maker makes (degrees in a radian field, mm for m, an axis of two
numbers, a chain hanging from itself, a joint with no range) are refused at file:line: key."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.errors import ConfigError
from smhw.model.config import load_body
from smhw.model.targets import loads_targets

BODY = """version = 1
name = "lamp"

[chains.arm]
root = "body"
end = { xyz = [0, 0, 0.12] }

[[chains.arm.joints]]
name = "base_yaw"
axis = [0, 0, 1]
limits = [-2.6, 2.6]

[[chains.arm.joints]]
name = "elbow"
origin = { xyz = [0, 0, 0.18], rpy = [0, 0, 0] }
axis = [0, 1, 0]
limits_deg = [-20, 150]
"""


def body_with(tmp_path: Path, old: str, new: str) -> Path:
    assert old in BODY
    path = tmp_path / "lamp.toml"
    path.write_text(BODY.replace(old, new))
    return path


def test_the_body_loads_as_written(tmp_path: Path) -> None:
    body = load_body(body_with(tmp_path, "", ""))
    assert body.chain("arm").reach == pytest.approx(0.30)


@pytest.mark.parametrize(
    ("old", "new", "where", "words"),
    [
        (
            "limits = [-2.6, 2.6]",
            "limits = [-150, 150]",
            ":11: chains.arm.joints[0].limits:",
            "[-150, 150] is more than a turn (2 pi): this field is in rad, so it looks like degrees; "
            "for degrees write limits_deg = [-150, 150]",
        ),
        (
            "limits = [-2.6, 2.6]",
            "limits = [-2.6, 2.6]\nrest = 90",
            ":12: chains.arm.joints[0].rest:",
            "for degrees write rest_deg = 90",
        ),
        (
            "rpy = [0, 0, 0]",
            "rpy = [0, 90, 0]",
            ":15: chains.arm.joints[1].origin.rpy:",
            "in rad that is [0, 1.571, 0]",
        ),
        (
            "xyz = [0, 0, 0.18]",
            "xyz = [0, 0, 180]",
            ":15: chains.arm.joints[1].origin.xyz:",
            "chain 'arm' is 180.1 m long, over the 10 m a body may reach: lengths are in m",
        ),
        (
            "limits_deg = [-20, 150]",
            "limits_deg = [10, 10]",
            ":17: chains.arm.joints[1].limits_deg:",
            "limits_deg = [10, 10] leaves it no range",
        ),
        ("limits = [-2.6, 2.6]", "limits = [0.5, 0.5]", ":11: chains.arm.joints[0].limits:", "no range"),
        (
            "axis = [0, 0, 1]",
            "axis = [0, 1]",
            ":10: chains.arm.joints[0].axis:",
            "needs 3 numbers [x, y, z]: a direction, e.g. axis = [0, 0, 1] (got [0, 1])",
        ),
        (
            "axis = [0, 0, 1]",
            'axis = "z"',
            ":10: chains.arm.joints[0].axis:",
            "e.g. axis = [0, 0, 1] (got 'z')",
        ),
        (
            "limits_deg = [-20, 150]",
            "limits_deg = [-20]",
            ":17: chains.arm.joints[1].limits_deg:",
            "needs 2 numbers [min, max]",
        ),
        (
            'root = "body"',
            'root = "arm.base_yaw"',
            ":5: chains.arm.root:",
            "root 'arm.base_yaw' names this chain itself",
        ),
    ],
)
def test_a_mistake_is_named_where_it_was_written(
    tmp_path: Path, old: str, new: str, where: str, words: str
) -> None:
    path = body_with(tmp_path, old, new)
    with pytest.raises(ConfigError) as info:
        load_body(path)
    message = str(info.value)
    assert message.startswith(str(path) + where), message
    assert words in message


def test_a_target_orientation_in_degrees_is_refused(tmp_path: Path) -> None:
    body = load_body(body_with(tmp_path, "", ""))
    text = 'version = 1\n[[target]]\nchain = "arm"\nt = 1.0\norientation = { rpy = [0, 90, 0] }\n'
    with pytest.raises(
        ConfigError, match=r"t\.toml:5: target\[0\]\.orientation\.rpy: \[0, 90, 0\] is more than a turn"
    ):
        loads_targets(text, body, "t.toml")
    assert loads_targets(text.replace("90", "1.5"), body)[0].orientation is not None
