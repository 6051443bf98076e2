"""``python -m smhw`` interrupted exits 130, as the console script does.

CPython marks a KeyboardInterrupt that ends code run from a string (``exec(str)``: what
dataclasses and namedtuple run at import) as unhandled even when a caller catches it, and under
``python -m`` it then ends the process as killed by SIGINT (-2) whatever the exit code: a stop
signal during a command's imports made ``python -m smhw`` die that way after printing
"interrupted" (a reviewer saw it in 6 of 94 runs). The test puts that KeyboardInterrupt in the
command line's start-up with a ``sitecustomize`` and reads the exit code with subprocess (a shell
reports 130 for both)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SITE = """
import smhw.cli

def build_parser(*args, **kwargs):
    exec("raise KeyboardInterrupt")  # as a stop signal during a dataclass's exec would

smhw.cli.build_parser = build_parser
"""


def test_python_m_smhw_interrupted_inside_string_code_exits_130(tmp_path: Path) -> None:
    (tmp_path / "sitecustomize.py").write_text(SITE)
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    r = subprocess.run(
        [sys.executable, "-m", "smhw", "docs"],
        env=env,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert r.stderr.strip().endswith("smhw docs: interrupted")
    assert r.returncode == 130
