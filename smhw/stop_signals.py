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


_unanswered: list[int] = []
"""The stop signals :func:`raise_interrupt` turned into KeyboardInterrupt since :func:`answered`."""


def raise_interrupt(signum: int, frame: FrameType | None) -> NoReturn:
    """The handler that makes a stop signal a Ctrl-C: KeyboardInterrupt, as Python's own SIGINT
    handler raises (and notes the signal: :func:`raise_if_swallowed`)."""
    _unanswered.append(signum)
    raise KeyboardInterrupt


def answered() -> None:
    """The KeyboardInterrupt of the stop signals so far was caught and acted on (or a new command
    starts in this process): they are no longer unanswered."""
    _unanswered.clear()


def raise_if_swallowed() -> None:
    """KeyboardInterrupt again if a stop signal's KeyboardInterrupt was swallowed.

    Python drops an exception raised in a finalizer or a weakref callback ("Exception ignored
    in ..."), and a handler runs wherever the main thread is: the import system's module locks
    have such callbacks, so a SIGTERM during a command's imports could be lost, and a show would
    then play to its end. Call this before a step that a stop must prevent (a show's torque on),
    where no KeyboardInterrupt can be on its way up."""
    if _unanswered:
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
    previous handlers are back. Blocks nest.

    Both ends are safe against the signals themselves, whichever thread the system hands them
    to (so no signal mask is used: it holds back nothing another thread takes). One that comes
    while the block starts or ends is held, and handed to ``handler`` once its handlers are set,
    or once the previous ones are back (so a handler that raises cannot cut the start or the
    putting back short; its exception comes out of the ``with`` statement). A previous handler,
    put back, may run at once and raise (a Ctrl-C as the block ends): the others are put back all
    the same, then its exception comes out of the ``with`` statement. (What Python cannot offer:
    a second such raise within microseconds of the first can still cut the putting back short.)"""

    def __init__(
        self, handler: H, signals: Iterable[int] = STOP_SIGNALS, *, even_if_ignored: Collection[int] = ()
    ) -> None:
        self.handler = handler
        self._signals = tuple(signals)
        self._even_if_ignored = even_if_ignored
        self._saved: Saved = {}
        self._held: list[int] = []

    def __enter__(self) -> H:
        if threading.current_thread() is not threading.main_thread():
            return self.handler
        try:
            for sig in self._signals:
                if _settable(sig, self._even_if_ignored):
                    self._saved[sig] = signal.getsignal(sig)  # (first: a handler set is one to put back)
                    signal.signal(sig, self._dispatch)
            while self._held:  # (one that comes while the handler runs here is held too: it is next)
                self.handler(self._held.pop(0), None)
        except BaseException:  # the previous handler of a signal that came just then, or this block's
            self.__exit__(None, None, None)
            raise
        return self.handler

    def _dispatch(self, signum: int, frame: FrameType | None) -> None:
        # Python runs a handler between two bytecodes of whatever frame is running: if that is
        # this block's own start or end, or a call made from them (the first instruction of its
        # end included, which no flag set in it could cover), the signal is held.
        running = frame
        while running is not None:
            if running.f_code in _ENDS and running.f_locals.get("self") is self:
                self._held.append(signum)
                return
            running = running.f_back
        self.handler(signum, frame)

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        raised = _put_back(self._saved)
        while self._held:
            self.handler(self._held.pop(0), None)
        if raised is not None:
            raise raised


_ENDS = frozenset(f.__code__ for f in (handling.__enter__, handling.__exit__))
"""The code of a block's start and end."""


def _put_back(saved: Saved, raised: BaseException | None = None) -> BaseException | None:
    """Set the handlers ``saved`` again, emptying it. A handler put back may run at once (a signal
    that came meanwhile) and raise: the others are put back all the same, and its exception (the
    first) is returned."""
    try:
        while saved:
            sig, previous = next(iter(saved.items()))
            if previous is not None:  # (never: install leaves such a signal alone)
                signal.signal(sig, previous)
            del saved[sig]
        return raised
    except BaseException as exc:  # (setting one twice is harmless)
        return _put_back(saved, raised or exc)
