"""``point at PLACE`` (gestures.md, stroke steps): a move toward the place, where ``at PLACE`` puts
the palm, with the fingers ending pointed at it; in compile_score, compile_gesture, smhw compile
and smhw preview (the step crashed every one of them with an AssertionError)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smhw.cli import main
from smhw.gesture.errors import GestureError, Source, Span
from smhw.gesture.library import compile_gesture, compile_score
from smhw.gesture.space import SigningSpace
from smhw.gesture.syntax import Location
from smhw.model.targets import load_targets

from .conftest import human

TEXT = "gesture a\n    at chest\n    stroke:\n        point at {place}\n"


def _place(words: str) -> np.ndarray:
    site, *rest = words.split()
    lateral = next((w for w in rest if w not in ("touching", "near", "mid", "far")), None)
    depth = next((w for w in rest if w in ("touching", "near", "mid", "far")), None)
    loc = Location(site, lateral, depth, Span(Source("t", ""), 1, 1))
    return SigningSpace(human()).location(loc, "right")


@pytest.mark.parametrize("place", ["nose", "head", "chest ipsi far", "shoulder contra"])
def test_point_at_moves_toward_the_place_and_points_the_fingers_at_it(place: str) -> None:
    score = compile_score(TEXT.format(place=place), human())
    (ready,) = [k for k in score.keys["right"] if k.label == "a:ready"]
    (stroke,) = [k for k in score.keys["right"] if k.label == "a"]
    goal = _place(place)
    start, end = ready.state.position, stroke.state.position
    to_goal = (goal - start) / np.linalg.norm(goal - start)
    moved = end - start
    # a straight move along the line to the place: medium size, at most half the way there
    medium = 0.20 * SigningSpace(human()).arm_length
    assert np.linalg.norm(moved) == pytest.approx(min(medium, np.linalg.norm(goal - start) / 2))
    assert moved / np.linalg.norm(moved) == pytest.approx(to_goal, abs=1e-9)
    # the fingers point from where the hand ends at the place
    assert stroke.state.fingers == pytest.approx(to_goal, abs=1e-9)
    assert abs(float(np.dot(stroke.state.palm, stroke.state.fingers))) < 1e-9


def test_point_at_nose_points_up_from_the_chest_and_chest_ipsi_far_forward_and_out() -> None:
    nose = compile_score(TEXT.format(place="nose"), human()).keys["right"][1].state.fingers
    far = compile_score(TEXT.format(place="chest ipsi far"), human()).keys["right"][1].state.fingers
    assert nose[2] > 0.9  # the nose's place is straight above the chest's
    assert far[0] > 0.5 and far[1] < -0.3  # forward and to the right hand's own side (-y)


def test_point_at_takes_a_size_a_duration_and_repetitions() -> None:
    score = compile_score(TEXT.format(place="head small 0.6s x2"), human())
    keys = [k for k in score.keys["right"] if k.label == "a"]
    assert len(keys) == 4  # there and back twice
    assert keys[1].t - keys[0].t == pytest.approx(0.6)
    start = score.keys["right"][0].state.position
    assert np.linalg.norm(keys[0].state.position - start) == pytest.approx(
        0.10 * SigningSpace(human()).arm_length
    )
    assert keys[-1].state.position == pytest.approx(start)


def test_point_at_where_the_hand_already_is_is_an_error_at_the_place() -> None:
    with pytest.raises(GestureError, match="already at 'chest': there is nothing to point at"):
        compile_score(TEXT.format(place="chest"), human())


def test_compile_gesture_and_the_cli_compile_and_preview_point_at(tmp_path: Path) -> None:
    src = tmp_path / "one.gesture"
    src.write_text(TEXT.format(place="nose"))
    targets = compile_gesture(src, human())
    assert any(t.chain == "right_arm" and t.position is not None for t in targets)
    assert main(["compile", str(src), "-o", str(tmp_path / "one.toml")]) == 0
    assert len(load_targets(tmp_path / "one.toml", human())) == len(targets)
    assert main(["preview", str(src), "-o", str(tmp_path / "one.png")]) == 0
    assert (tmp_path / "one.png").stat().st_size > 1000
