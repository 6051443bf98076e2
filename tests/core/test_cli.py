from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from smhw import __version__
from smhw.cli import main


def test_help_lists_subcommands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "demo" in out and "sim" in out


def test_version_via_console_script(tmp_path: Path) -> None:
    # run outside the source tree: from the repository root, ./smhw would shadow the installed package
    res = subprocess.run(
        [sys.executable, "-m", "smhw", "--version"], capture_output=True, text=True, check=True, cwd=tmp_path
    )
    assert res.stdout.strip() == f"smhw {__version__}"


def test_the_command_table_matches_what_each_module_registers() -> None:
    import argparse
    import importlib

    from smhw.cli import COMMAND_MODULES, COMMANDS

    for name in COMMAND_MODULES:
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(name).register(sub)
        assert sorted(sub.choices) == sorted(c for c, m in COMMANDS.items() if m == name), name


def test_help_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    from smhw.cli import COMMANDS

    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert all(c in out for c in COMMANDS)


def test_a_command_imports_only_its_own_module(tmp_path: Path) -> None:
    """`smhw sim --help` must not pay for numba, scipy or the runtime (a fresh interpreter)."""
    code = (
        "import sys\n"
        "from smhw.cli import main\n"
        "try:\n    main(['sim', '--help'])\nexcept SystemExit:\n    pass\n"
        "heavy = ('smhw.runtime', 'smhw.validation', 'scipy', 'numba')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path
    )
    assert res.stdout.strip().splitlines()[-1] == "[]"
    assert "serve" in res.stdout


def test_an_unknown_command_lists_the_real_ones(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["sim-serve"])
    assert exc.value.code == 2
    assert "invalid choice: 'sim-serve'" in capsys.readouterr().err
