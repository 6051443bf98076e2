"""The docs' examples run as written (a doc example that fails is the first thing a user meets)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from smhw.cli import main

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_the_target_file_example_reaches_every_target(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (DOCS / "targets.md").read_text()
    example = re.search(r"```toml\n(.*?)```", text, re.S)
    assert example is not None
    show = tmp_path / "example.toml"
    show.write_text(example.group(1))
    assert main(["generate", str(show), "--config", "human", "--record", str(tmp_path / "out.csv")]) == 0
    err = capsys.readouterr().err
    assert "warning" not in err, err
