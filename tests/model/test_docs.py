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
