"""smhw preview's messages: a target file given to it is told apart without naming another command
as the one that was run ('smhw compile takes gesture files'), and -o naming the gesture itself
names the path once as the output and once as the input (it said it three times)."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.cli import main

from ..conftest import ROOT


def test_a_target_file_is_not_a_gesture_for_preview(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    targets = tmp_path / "t.toml"
    assert main(["compile", str(ROOT / "configs" / "gestures" / "yes.gesture"), "-o", str(targets)]) == 0
    capsys.readouterr()
    assert main(["preview", str(targets), "-o", str(tmp_path / "t.png")]) == 2
    err = capsys.readouterr().err
    assert "not a gesture file" in err and "smhw compile and smhw preview take" in err
    assert "smhw compile takes" not in err


def test_an_output_over_the_gesture_names_it_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "x.gesture"
    src.write_text((ROOT / "configs" / "gestures" / "yes.gesture").read_text())
    assert main(["preview", str(src), "-o", str(src)]) == 2
    err = capsys.readouterr().err
    assert f"--output: {src} is the gesture file: the output would overwrite it" in err
    assert err.count(str(src)) == 1
    # written another way (a relative path), the input's own path is given too
    assert main(["preview", str(src), "-o", f"{tmp_path}/../{tmp_path.name}/x.gesture"]) == 2
    assert f"is the gesture file ({src})" in capsys.readouterr().err
