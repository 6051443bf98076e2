"""``smhw play --help`` says what the code does: the default show length."""

from __future__ import annotations

from typing import TYPE_CHECKING

from smhw.model.generate import MAX_DEFAULT_DURATION, SETTLE, SETTLE_AFTER_MOVEMENT, default_duration
from smhw.model.targets import Target
from smhw.runtime.cli import DURATION_HELP

from .conftest import REPO

if TYPE_CHECKING:
    from smhw.model.chains import Body


def test_the_duration_help_gives_the_codes_figures(human: Body) -> None:
    assert f"the end of the last movement the targets imply + {SETTLE_AFTER_MOVEMENT:g} s" in DURATION_HELP
    assert f"the last target + its hold + {SETTLE:g} s" in DURATION_HELP
    assert f"a default over {MAX_DEFAULT_DURATION / 60:g} minutes is refused" in DURATION_HELP
    # the audit's case: one target at t = 0.8 plays 1.8 s, the floor, not its movement + 0.5 s
    one = [Target("right_arm", 0.8, angles={"elbow_flex": 0.3})]
    assert default_duration(one, body=human) == 0.8 + SETTLE


def test_runtime_md_says_the_same() -> None:
    text = " ".join((REPO / "docs" / "runtime.md").read_text().split())
    assert DURATION_HELP.removeprefix("show length (").split(";")[0] in text
