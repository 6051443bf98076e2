"""How an error names an argument: the Python parameter (``duration``) for a caller of the API,
the command-line flag (``--duration``) when a command runs the same code (:func:`command_line`).

One check serves both (``play(duration=-1)`` and ``smhw play --duration -1``); only the name it
gives differs, so a Python caller is not told about flags it never typed.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from contextvars import ContextVar

_FLAGS: ContextVar[bool] = ContextVar("smhw_command_line", default=False)


@contextlib.contextmanager
def command_line() -> Iterator[None]:
    """Within it, errors name the command-line flags. ``smhw``'s entry point (smhw.cli.main) runs
    every command inside it; outside, errors name the Python parameters."""
    token = _FLAGS.set(True)
    try:
        yield
    finally:
        _FLAGS.reset(token)


def on_command_line() -> bool:
    """True inside :func:`command_line` (a message may then point at another flag)."""
    return _FLAGS.get()


def argument(name: str) -> str:
    """The Python parameter ``name`` as an error names it: ``--name`` (``_`` as ``-``) inside
    :func:`command_line`, else ``name``."""
    return "--" + name.replace("_", "-") if _FLAGS.get() else name
