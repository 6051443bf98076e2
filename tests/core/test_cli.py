from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from smhw import __version__
from smhw.cli import main

SMHW = Path(sys.executable).with_name("smhw")
"""The console script of the venv running the tests."""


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


def _main_catching_ctrl_c(argv: list[str]) -> int:
    """main(argv), with a KeyboardInterrupt that escapes it a test failure (not the end of pytest)."""
    try:
        return main(argv)
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped main")


def _interrupting_import(name: str) -> object:
    """An import that Ctrl-C cuts short: a real SIGINT, which Python's handler turns into
    KeyboardInterrupt right here."""
    signal.raise_signal(signal.SIGINT)
    raise AssertionError("SIGINT did not interrupt")  # pragma: no cover


@pytest.mark.parametrize(
    ("argv", "name"), [(["docs"], "smhw docs"), (["play", "x.toml"], "smhw play"), (["--help"], "smhw")]
)
def test_ctrl_c_while_a_command_is_imported_ends_with_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], argv: list[str], name: str
) -> None:
    import smhw.cli

    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    monkeypatch.setattr(smhw.cli.importlib, "import_module", _interrupting_import)
    assert _main_catching_ctrl_c(argv) == 130
    assert capsys.readouterr().err == f"{name}: interrupted\n"


def test_ctrl_c_while_parsing_arguments_ends_with_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import argparse

    def interrupted(*args: object, **kwargs: object) -> None:
        signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", interrupted)
    assert _main_catching_ctrl_c(["configs"]) == 130
    assert capsys.readouterr().err == "smhw configs: interrupted\n"


@pytest.mark.parametrize("argv", [["docs"], ["docs", "ARCHITECTURE"], ["configs"]])
def test_a_reader_that_stops_early_ends_the_command_quietly(tmp_path: Path, argv: list[str]) -> None:
    """`smhw docs | head` printed a BrokenPipeError traceback. Here the reader is gone before the
    first byte, so every write fails: the exit code is SIGPIPE's 141 and stderr stays empty."""
    read, write = os.pipe()
    os.close(read)
    try:
        res = subprocess.run(
            [str(SMHW), *argv],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            env={**os.environ, "SMHW_CONFIG_DIR": str(tmp_path)},
            timeout=60,
        )
    finally:
        os.close(write)
    assert (res.returncode, res.stderr) == (141, "")


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize("argv", [["docs"], ["docs", "runtime"], ["configs"]])
def test_a_full_disk_on_stdout_is_one_error_line(tmp_path: Path, argv: list[str]) -> None:
    """`smhw docs > /dev/full` ended in an OSError traceback (ENOSPC): it is one line naming
    standard output and the reason, exit 2 like the other output errors, nothing after it."""
    with open("/dev/full", "w") as full:
        res = subprocess.run(
            [str(SMHW), *argv],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            env={**os.environ, "SMHW_CONFIG_DIR": str(tmp_path)},
            timeout=60,
        )
    expected = f"smhw {argv[0]}: cannot write to standard output: No space left on device\n"
    assert (res.returncode, res.stderr) == (2, expected)


class _FullStream:
    """A stdout whose every write fails as a full disk does."""

    def write(self, text: str) -> int:
        raise OSError(28, "No space left on device")

    def flush(self) -> None:
        pass


def test_an_oserror_that_is_not_stdout_is_not_blamed_on_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The same errno from anything else a command writes (a serial port, a file) is not a
    stdout failure: it propagates, and stdout is the caller's stream again afterwards."""
    import smhw.bundled

    def failing(args: object) -> int:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(smhw.bundled, "run_docs", failing)
    stdout = sys.stdout
    with pytest.raises(OSError, match="No space left"):
        main(["docs"])
    assert sys.stdout is stdout
    assert capsys.readouterr().err == ""


def test_a_stdout_failure_in_process(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    full = _FullStream()
    monkeypatch.setattr(sys, "stdout", full)
    assert main(["docs", "--path", "runtime"]) == 2
    assert sys.stdout is full
    assert capsys.readouterr().err == "smhw docs: cannot write to standard output: No space left on device\n"
