"""The code in docs/model.md runs as written (a snippet that names undefined things is a defect)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "model.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_the_controller_snippet_runs(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    (snippet,) = [b for b in python_blocks(DOC.read_text()) if "Controller(" in b]
    monkeypatch.chdir(tmp_path)  # it must not depend on the working directory
    exec(compile(snippet, f"{DOC}:controller API", "exec"), {"__name__": "__doc__"})


def test_the_docs_give_the_blend_window_the_code_has() -> None:
    from smhw.model.layout import WINDOW

    for doc in (DOC, DOC.with_name("targets.md")):
        text = " ".join(doc.read_text().split())
        said = re.findall(
            r"(?:up to|at most) (\w+) steps are followed at once|follows up to `WINDOW` = (\d+) steps", text
        )
        assert said, doc
        assert all((a or b) == str(WINDOW) for a, b in said), (doc, said)


def test_the_body_config_example_loads(tmp_path: Path) -> None:
    from smhw.model.config import load_body

    section = DOC.read_text().split("## Body configs", 1)[1]
    example = re.findall(r"```toml\n(.*?)```", section, flags=re.S)[0]
    (tmp_path / "body.toml").write_text(example)
    body = load_body(tmp_path / "body.toml")
    assert body.chain_names == ("right_arm", "left_arm")
    assert body.chain("right_arm").loop.filter_frequency == 25
