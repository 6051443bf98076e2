"""The command line's start-up does not pay for the package's version lookup.

importlib.metadata costs about 30 ms to import: before, ``import smhw`` paid it, so every command
started that much later, and the window in which a SIGTERM still killed ``smhw`` silently (before
``smhw.cli.main`` takes the stop signals) was that much longer. The version is looked up on first
use instead (``smhw.__getattr__``, ``smhw --version``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import smhw

SMHW = Path(sys.executable).with_name("smhw")


def _modules_after(code: str, tmp_path: Path) -> str:
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path
    )
    return res.stdout


def test_importing_the_command_line_does_not_look_up_the_version(tmp_path: Path) -> None:
    out = _modules_after("import sys, smhw.cli; print('importlib.metadata' in sys.modules)", tmp_path)
    assert out.strip() == "False"


def test_the_version_is_still_there_when_asked_for(tmp_path: Path) -> None:
    from importlib.metadata import version

    assert smhw.__version__ == version("smhw")
    res = subprocess.run([str(SMHW), "--version"], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert res.stdout == f"smhw {version('smhw')}\n"


def test_an_unknown_attribute_is_still_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="has no attribute 'version_info'"):
        smhw.version_info  # noqa: B018
