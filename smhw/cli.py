"""The ``smhw`` command line.

Each capability owns its subcommands in a module of its own that exposes
``register(subparsers)``; this file only lists those modules, so ``smhw --help`` shows them all
while heavy imports stay inside each command's ``run``.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import importlib
import os
import sys
import threading
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TextIO, cast

import smhw
from smhw import stop_signals
from smhw.arguments import command_line
from smhw.errors import SmhwError

COMMANDS: dict[str, str] = {
    "demo": "smhw.demo",
    "sim": "smhw.sim.cli",
    "scan": "smhw.drivers.cli",
    "doctor": "smhw.drivers.cli",
    "generate": "smhw.model.cli",
    "compile": "smhw.gesture.cli",
    "play": "smhw.runtime.cli",
    "release": "smhw.runtime.cli",
    "validate": "smhw.validation.cli",
    "plot": "smhw.viz.cli",
    "preview": "smhw.viz.cli",
    "extract-targets": "smhw.demonstration",
    "calibrate": "smhw.calibration.cli",
    "setup-motors": "smhw.calibration.cli",
    "walk": "smhw.motor.cli",
    "configs": "smhw.bundled",
    "docs": "smhw.bundled",
}
"""Each subcommand and the module that registers it, in the order ``smhw --help`` lists them.

Why the table: importing every capability (numpy, scipy, numba, the SDKs) costs over a second, so
a command imports only its own module; ``smhw --help`` and unknown commands import them all.
tests/core/test_cli.py checks that each module registers exactly the commands listed here."""

COMMAND_MODULES: tuple[str, ...] = tuple(dict.fromkeys(COMMANDS.values()))
"""Modules that add subcommands, in help order."""


def build_parser(command: str | None = None, *, commands: bool = True) -> argparse.ArgumentParser:
    """The parser with every command, only the module of ``command`` when it is known, or none
    (``commands=False``, for ``smhw --version``)."""
    parser = _Parser(
        prog="smhw",
        description="Drive servo puppets (Dynamixel, Feetech) with a human-like sensory-motor model.",
    )
    parser.add_argument("--version", action=_Version, help="show smhw's version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = (COMMANDS[command],) if command in COMMANDS else COMMAND_MODULES if commands else ()
    for name in modules:
        module = importlib.import_module(name)
        module.register(sub)
    return parser


def _command_word(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line (the first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), None)


class _Version(argparse.Action):
    """``--version``, with the version looked up only when it is asked for: the lookup
    (importlib.metadata) costs about 30 ms, which every other command would pay at start-up."""

    def __init__(self, option_strings: Sequence[str], dest: str, help: str | None = None) -> None:
        super().__init__(
            option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, nargs=0, help=help
        )

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option: str | None = None,
    ) -> None:
        print(f"smhw {smhw.__version__}")
        parser.exit()


class _Parser(argparse.ArgumentParser):
    """An argument parser that reports arguments it does not know itself, with its own usage:
    argparse hands a subcommand's leftovers up to the top-level parser, whose usage
    (``smhw [-h] [--version] COMMAND ...``) says nothing about the subcommand's options.
    Subcommand parsers are of the same class (``add_subparsers`` makes them so)."""

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        parsed, extra = super().parse_known_args(args, namespace)
        if extra:
            self.error(f"unrecognized arguments: {' '.join(extra)}")
        return parsed, extra


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code.

    Ctrl-C anywhere in here (even while a command's modules are still being imported) ends with
    "smhw COMMAND: interrupted" and 130, the shell's code for SIGINT; so do SIGTERM (``kill``, a
    service manager) and SIGHUP (the terminal closed, a dropped SSH session), which would otherwise
    kill the process silently (143, 129) before a command's own handlers (``smhw play``'s, which
    replace these while a show runs) are in place. A signal that arrives once the command has
    returned does not change its exit code (``_late_signals``). A reader that stops early
    (``smhw docs | head``) ends the command quietly with 141, the code of a process killed by
    SIGPIPE, which is what the shell reports for any other filter in that spot (``cat``, ``grep``),
    so ``set -o pipefail`` scripts see the same thing whichever tool it was. Any other failed write
    to stdout (``smhw docs > /dev/full``) ends with "smhw COMMAND: cannot write to standard output:
    REASON" and 2, like the commands' other output errors.
    """
    # first: imports and config loading take a second or more
    stop_signals.answered()  # (a signal of an earlier in-process command is not this one's)
    if argv is not None:  # called in-process (not the console script): its handlers back at the end
        with stop_signals.handling(stop_signals.raise_interrupt):
            return _main(argv)
    stop_signals.install(stop_signals.raise_interrupt)
    return _main(None)


def _main(argv: Sequence[str] | None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    command = _command_word(words)
    name = f"smhw {command}" if command in COMMANDS else "smhw"
    stdout = sys.stdout
    sys.stdout = cast(TextIO, _GuardedStdout(stdout))
    try:
        version_only = command is None and "--version" in words and not {"-h", "--help"} & set(words)
        parser = build_parser(command, commands=not version_only)
        args = parser.parse_args(words)
        func: Callable[[argparse.Namespace], int | None] | None = getattr(args, "func", None)
        if func is None:
            parser.print_help()
            sys.stdout.flush()
            return 2
        error = None
        try:
            stop_signals.raise_if_swallowed()  # one that came while the command's modules loaded
            with command_line():  # errors name the command's flags, not the Python parameters
                code = int(func(args) or 0)
        except SmhwError as exc:
            error, code = f"smhw {args.command}: error: {exc}", 2
        _late_signals(exiting=argv is None)  # the command is done: a Ctrl-C must not make its result 130
        if error is not None:
            print(error, file=sys.stderr)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's last flush
        return code
    except KeyboardInterrupt:
        stop_signals.answered()
        _late_signals(exiting=argv is None)
        with contextlib.suppress(OSError):  # a hang-up: the terminal may be gone
            print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except _StdoutFailed as exc:
        _stdout_to_devnull()
        if isinstance(exc.cause, BrokenPipeError):
            return 141
        print(f"{name}: cannot write to standard output: {exc.cause.strerror or exc.cause}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _stdout_to_devnull()
        return 141
    finally:
        sys.stdout = stdout


def _late_signals(*, exiting: bool = False) -> None:
    """From here on one stop signal is ignored: the command has finished (its output and exit code
    stand) and the process is about to exit; dying of the signal now would only hide that result
    (a calibration written, then reported by the shell as killed by SIGINT). A second one ends the
    process at once with 130, should its exit hang (a thread that does not end).

    ``exiting`` (the console script): the interpreter's own shutdown, which takes a few hundred ms
    with numpy and numba loaded, resets Python-level handlers to the default (death by the
    signal) after the exit functions have run; an exit function (the first to run, after the
    threads have been joined) sets the stop signals to be ignored instead, which the shutdown
    leaves as it is."""
    if threading.current_thread() is not threading.main_thread():
        return
    _late_seen.clear()
    stop_signals.install(_late_handler)
    if exiting:
        atexit.unregister(stop_signals.ignore)  # (once)
        atexit.register(stop_signals.ignore)


_late_seen: list[int] = []


def _late_handler(signum: int, frame: object) -> None:
    if _late_seen:
        os._exit(130)
    _late_seen.append(signum)


class _StdoutFailed(OSError):
    """A write to stdout failed (the reader is gone, the disk is full ...). Raised in place of the
    OSError so that main() can tell it from the OSError of anything else a command touches (a
    serial port, a file) and name standard output only when it was standard output. It is an
    OSError with the cause's errno, so a command that rides out a lost terminal (``smhw play``
    after a hang-up: the show still ends by its policy) catches it as before."""

    def __init__(self, cause: OSError) -> None:
        super().__init__(cause.errno, cause.strerror or str(cause))
        self.cause = cause


class _GuardedStdout:
    """sys.stdout while a command runs: the same stream (every attribute is the stream's), except
    that a failed write or flush raises _StdoutFailed."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except OSError as exc:
            raise _StdoutFailed(exc) from exc

    def writelines(self, lines: Iterable[str]) -> None:
        try:
            self._stream.writelines(lines)
        except OSError as exc:
            raise _StdoutFailed(exc) from exc

    def flush(self) -> None:
        try:
            self._stream.flush()
        except OSError as exc:
            raise _StdoutFailed(exc) from exc

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _stdout_to_devnull() -> None:
    """Point the stdout file descriptor at /dev/null, so that the interpreter's flush of what is
    still buffered at exit does not fail a second time (and print "Exception ignored ...")."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # replaced by an object without a descriptor
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
    finally:
        os.close(devnull)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
