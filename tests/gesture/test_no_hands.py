"""Gestures on a body whose arms have no hand chain (a maker's two-arm puppet): what the arm cannot
do is reported at each statement's file:line, and the arm keys still carry joint angles from the
bounded inverse kinematics, every joint the loop's barrier + 0.03 rad inside its limits
(docs/gestures.md, "How gestures become targets"). Before, the statements were dropped without a
word and the arm keys had no angles, so the loop drove shoulder_abd to its limit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from smhw.gesture.armpose import EXTRA_MARGIN
from smhw.gesture.library import compile_score
from smhw.model.chains import Body
from smhw.model.config import load_body
from smhw.viz.recording import simulate

from .conftest import LEXICON

DUO = """\
version = 1
name = "duo"

[chains.right_arm]
root = "body"
origin = { xyz = [0, -0.08, 0.25] }
end = { joint = "elbow_flex", xyz = [0, 0, -0.10] }

[[chains.right_arm.joints]]
name = "shoulder_flex"
parent = "root"
axis = [0, -1, 0]
limits_deg = [-60, 170]

[[chains.right_arm.joints]]
name = "shoulder_abd"
axis = [-1, 0, 0]
limits_deg = [-10, 120]

[[chains.right_arm.joints]]
name = "shoulder_rot"
axis = [0, 0, 1]
limits_deg = [-80, 80]

[[chains.right_arm.joints]]
name = "elbow_flex"
origin = { xyz = [0, 0, -0.10] }
axis = [0, -1, 0]
limits_deg = [0, 140]
rest_deg = 10

[chains.left_arm]
mirror = "right_arm"
"""

PALM = """\
gesture p
    shape fist
    palm down
    fingers forward
    at chest ipsi near
    stroke:
        straight forward small
        twist small
        point up 5cm
        shape flat
"""


@pytest.fixture(scope="module")
def duo(tmp_path_factory: pytest.TempPathFactory) -> Body:
    path = tmp_path_factory.mktemp("duo") / "duo.toml"
    path.write_text(DUO)
    return load_body(path)


def test_each_statement_the_arm_cannot_perform_is_reported_at_its_line(duo: Body, tmp_path: Path) -> None:
    src = tmp_path / "palm.gesture"
    src.write_text(PALM)
    score = compile_score(src, duo, joint_speed=None)
    dropped = [w for w in score.warnings if "has no hand chain" in w]
    where = {w.split(": gesture")[0] for w in dropped}
    # shape, palm, fingers; twist, point (its fingers), the stroke's shape; never 'at' or 'straight'
    assert where == {f"{src}:{n}:5" for n in (2, 3, 4)} | {f"{src}:{n}:9" for n in (8, 9, 10)}
    assert all("right_arm has no hand chain (right_hand)" in w for w in dropped)
    assert any("'twist small' is left out" in w for w in dropped)
    assert any("'point up 5cm' moves the arm, but the fingers' direction is left out" in w for w in dropped)
    # the movement itself is kept
    arm = [t for t in score.targets if t.chain == "right_arm"]
    assert len({t.position for t in arm}) > 3


def test_a_gesture_used_twice_is_reported_once_per_statement(duo: Body) -> None:
    text = PALM + "utterance:\n    p\n    p\n"
    score = compile_score(text, duo, joint_speed=None)
    dropped = [w for w in score.warnings if "has no hand chain" in w]
    assert len(dropped) == len(set(dropped)) == 6


@pytest.mark.parametrize("name", ["hello", "more"])
def test_arm_keys_carry_angles_inside_the_limit_margin(duo: Body, name: str) -> None:
    score = compile_score(LEXICON / f"{name}.gesture", duo)
    arms = [t for t in score.targets if t.chain in ("right_arm", "left_arm")]
    assert arms and all(t.angles is not None for t in arms)
    for t in arms:
        chain = duo.chain(t.chain)
        margin = chain.loop.limit_margin + EXTRA_MARGIN
        assert t.angles is not None
        for j in chain.joints:
            q = t.angles[j.name]
            assert j.lower + margin - 1e-9 <= q <= j.upper - margin + 1e-9, (t.chain, j.name, q)
    # and the model, driven by them, keeps off the limits (before: shoulder_abd ran onto -10 deg)
    rec = simulate(duo, score.targets, record_rate=100.0)
    for chain in duo.chains:
        cols = rec.joints(chain.name)
        for j in chain.joints:
            q = np.asarray(cols[j.name])
            assert min(float(np.min(q - j.lower)), float(np.min(j.upper - q))) > math.radians(1.0)
