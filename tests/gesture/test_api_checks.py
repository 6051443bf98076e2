"""compile_gesture/compile_score refuse what they cannot honour, under the Python argument's name
(a 0 budget divided by zero, 1e-6 asked for 887 GiB, nan and "Left" were taken silently), take a
single lexicon directory as one (it was split into characters), and the language's ``hands``
takes ``dominant``/``nondominant`` as gestures.md says."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.cli import main
from smhw.errors import ConfigError
from smhw.gesture.library import MIN_JOINT_SPEED, compile_gesture, compile_score

from .conftest import LEXICON, human

HOLD = "gesture g\n    at chest\n    hold 0.2\n"


@pytest.mark.parametrize("speed", [0, -1, 1e-6, float("nan"), float("inf"), MIN_JOINT_SPEED / 2, "fast"])
def test_a_joint_speed_budget_that_is_not_a_sane_number_is_refused(speed: object) -> None:
    with pytest.raises(ConfigError, match=r"^joint_speed: ") as err:
        compile_gesture(HOLD, human(), joint_speed=speed)  # type: ignore[arg-type]
    assert "--" not in str(err.value)


def test_the_lowest_budget_and_none_are_taken() -> None:
    assert compile_gesture(HOLD, human(), joint_speed=MIN_JOINT_SPEED)
    assert compile_gesture(HOLD, human(), joint_speed=None)


@pytest.mark.parametrize("dominant", ["Left", "LEFT", "both", ""])
def test_a_dominant_hand_other_than_right_or_left_is_refused(dominant: str) -> None:
    with pytest.raises(ConfigError, match=rf"^dominant: must be 'right' or 'left' \(got '{dominant}'\)"):
        compile_gesture(HOLD, human(), dominant=dominant)  # type: ignore[arg-type]


def test_a_single_lexicon_directory_is_one_directory(tmp_path: Path) -> None:
    (tmp_path / "mine.gesture").write_text(HOLD.replace("gesture g", "gesture mine"))
    text = "utterance:\n    mine\n"
    for one in (str(tmp_path), tmp_path):
        assert compile_gesture(text, human(), search_path=one, joint_speed=None)
    with pytest.raises(ConfigError, match=r"^search_path: .*nodir: no such lexicon directory") as err:
        compile_gesture(text, human(), search_path=str(tmp_path / "nodir"))
    assert "--lexicon" not in str(err.value)
    assert compile_gesture("utterance:\n    hello\n", human(), search_path=str(LEXICON), joint_speed=None)


def test_the_cli_names_its_own_flag_for_a_missing_lexicon(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SMHW_CONFIG_DIR", str(tmp_path / "cfg"))
    src = tmp_path / "g.gesture"
    src.write_text(HOLD)
    play = ["play", str(src), "--config", "signer", "--bus", "sim"]
    for cmd in (["compile", str(src)], ["preview", str(src), "-o", str(tmp_path / "g.png")], play):
        assert main([*cmd, "-L", str(tmp_path / "nodir")]) == 2
        assert "--lexicon: " in capsys.readouterr().err


def test_hands_dominant_and_nondominant_are_right_and_left() -> None:
    text = "gesture g\n    hands {}\n    at chest ipsi\n    hold 0.2\n"
    for alias, side in (("dominant", "right"), ("nondominant", "left"), ("non-dominant", "left")):
        score = compile_score(text.format(alias), human(), joint_speed=None)
        assert [tl.side for tl in score.timelines] == [side]
        plain = compile_score(text.format(side), human(), joint_speed=None)
        assert [(t.chain, t.t, t.position) for t in score.targets] == [
            (t.chain, t.t, t.position) for t in plain.targets
        ]
