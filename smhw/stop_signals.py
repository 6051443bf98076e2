"""The stop signals (Ctrl-C, ``kill``, a closed terminal) and the blocks of code that handle them.

Every place in smhw that changes what SIGINT, SIGTERM or SIGHUP do goes through here, so that one
set of rules holds everywhere:

- the stop signals are SIGINT, SIGTERM and SIGHUP, those of them this platform has;
- a signal that is ignored (SIG_IGN: ``nohup`` ignores SIGHUP, a shell's background job SIGINT)
  stays ignored, unless the caller names it in ``even_if_ignored``; a handler set outside Python
  (``signal.getsignal`` gives None) is left alone too, since it could not be put back;
- only the main thread can set handlers: elsewhere nothing changes;
- :class:`handling` puts the previous handlers back when its block ends, however it ends.

The handlers the call sites need: :func:`raise_interrupt` (a stop signal is Ctrl-C),
:class:`Noted` (noted, for the caller to act on once a step that must not be cut in two is done)
and :func:`ignore`.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Collection, Iterable
from types import FrameType, TracebackType
from typing import Any, Generic, NoReturn, TypeVar

Handler = Callable[[int, FrameType | None], Any]
"""A signal handler, as :func:`signal.signal` takes it."""

STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
"""The signals that stop a command as Ctrl-C does (those this platform has)."""

HANG_UP: signal.Signals | None = getattr(signal, "SIGHUP", None)
"""The terminal went away (a closed window, a dropped SSH session); None: no such signal (Windows)."""


def raise_interrupt(signum: int, frame: FrameType | None) -> NoReturn:
    """The handler that makes a stop signal a Ctrl-C: KeyboardInterrupt, as Python's own SIGINT
    handler raises."""
    raise KeyboardInterrupt


class Noted(list[int]):
    """A handler that only notes the signals that arrive: it is the list of them, in order."""

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        self.append(signum)


def _settable(sig: int, even_if_ignored: Collection[int]) -> bool:
    handler = signal.getsignal(sig)
    return handler is not None and (handler is not signal.SIG_IGN or sig in even_if_ignored)


Saved = dict[int, Handler | int | None]
"""The handlers a block replaced, to put back (what :func:`install` returns)."""


def install(
    handler: Handler, signals: Iterable[int] = STOP_SIGNALS, *, even_if_ignored: Collection[int] = ()
) -> Saved:
    """Set ``handler`` for ``signals`` by the rules above, for good (:class:`handling` for a block);
    returns the handlers replaced."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.signal(sig, handler) for sig in signals if _settable(sig, even_if_ignored)}


def ignore(signals: Iterable[int] = STOP_SIGNALS) -> None:
    """Ignore ``signals`` from now on (main thread only)."""
    if threading.current_thread() is threading.main_thread():
        for sig in signals:
            signal.signal(sig, signal.SIG_IGN)


H = TypeVar("H", bound=Handler)


class handling(Generic[H]):
    """``with handling(handler) as h:``: inside the block the stop signals (or ``signals``) go to
    ``handler`` (``h`` is it), by the rules above; when the block ends, by an exception too, the
    previous handlers are back.

    The end is safe against the signals themselves: one that arrives while the block is closing,
    before the previous handlers are back, is held and handed to ``handler`` once they are (so a
    handler that raises cannot cut the putting back short, and its exception comes out of the
    ``with`` statement); one that arrives while they are being set (where the platform can hold
    signals back: POSIX) waits and goes to the handler just put back. Blocks nest."""

    def __init__(
        self, handler: H, signals: Iterable[int] = STOP_SIGNALS, *, even_if_ignored: Collection[int] = ()
    ) -> None:
        self.handler = handler
        self._signals = tuple(signals)
        self._even_if_ignored = even_if_ignored
        self._saved: Saved = {}
        self._held: list[int] = []

    def __enter__(self) -> H:
        self._saved = install(self._dispatch, self._signals, even_if_ignored=self._even_if_ignored)
        return self.handler

    def _dispatch(self, signum: int, frame: FrameType | None) -> None:
        # Python runs a handler between two bytecodes of whatever frame is running: if that is
        # this block's own __exit__ (its first instruction included, which no flag set in it could
        # cover), the signal is held until the previous handlers are back.
        if frame is not None and frame.f_code is _EXIT_CODE and frame.f_locals.get("self") is self:
            self._held.append(signum)
            return
        self.handler(signum, frame)

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if not self._saved:
            return
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, self._saved) if _CAN_HOLD else None
        try:
            for sig, previous in self._saved.items():
                if previous is not None:  # (never: install leaves such a signal alone)
                    signal.signal(sig, previous)
            self._saved = {}
            held, self._held = self._held, []
            for signum in held:  # (a second exception, if any, names the first as its context)
                self.handler(signum, None)
        finally:
            if mask is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # what waited goes to its handler now


_EXIT_CODE = handling.__exit__.__code__
_CAN_HOLD = hasattr(signal, "pthread_sigmask")
