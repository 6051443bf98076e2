"""smhw.stop_signals: blocks that handle SIGINT, SIGTERM and SIGHUP and put the previous handlers
back. Real signals, sent to this process."""

from __future__ import annotations

import itertools
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any

import pytest

from smhw import stop_signals
from smhw.stop_signals import Noted, handling, raise_interrupt

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")


@pytest.fixture(autouse=True)
def _own_handlers() -> Iterator[dict[int, Any]]:
    """Each test starts from the handlers of a process started normally and leaves pytest's."""
    before = {sig: signal.getsignal(sig) for sig in stop_signals.STOP_SIGNALS}
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    yield before
    for sig, handler in before.items():
        signal.signal(sig, handler)


def _handlers() -> dict[int, Any]:
    return {sig: signal.getsignal(sig) for sig in stop_signals.STOP_SIGNALS}


def test_the_stop_signals_are_sigint_sigterm_and_sighup() -> None:
    assert stop_signals.STOP_SIGNALS == (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    assert stop_signals.HANG_UP is signal.SIGHUP


def test_inside_the_block_the_signals_go_to_its_handler_and_after_it_to_the_previous_ones() -> None:
    before = _handlers()
    with handling(Noted()) as noted:
        for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
            os.kill(os.getpid(), sig)
        assert noted == [signal.SIGTERM, signal.SIGHUP, signal.SIGINT]
    assert _handlers() == before
    with pytest.raises(KeyboardInterrupt):  # SIGINT is Python's own handler again
        os.kill(os.getpid(), signal.SIGINT)


def test_nested_blocks_each_put_back_what_they_found() -> None:
    before = _handlers()
    with handling(Noted()) as outer:
        with handling(Noted()) as inner:
            os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGHUP)
        with handling(raise_interrupt), pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGTERM)
    assert inner == [signal.SIGTERM]
    assert outer == [signal.SIGHUP, signal.SIGTERM]
    assert _handlers() == before


def test_an_exception_in_the_block_puts_the_previous_handlers_back() -> None:
    before = _handlers()
    with pytest.raises(ZeroDivisionError), handling(Noted()):
        assert signal.getsignal(signal.SIGTERM) != before[signal.SIGTERM]
        1 / 0  # noqa: B018
    assert _handlers() == before


def test_a_raising_handler_raises_in_the_block_and_leaves_nothing_behind() -> None:
    before = _handlers()
    with pytest.raises(KeyboardInterrupt), handling(raise_interrupt):
        os.kill(os.getpid(), signal.SIGHUP)
        pytest.fail("SIGHUP did not raise")  # pragma: no cover
    assert _handlers() == before


def test_noted_signals_are_left_to_the_caller_not_sent_on() -> None:
    """note-and-defer (the EEPROM rollback, a servo's baud write): the block's caller reads the
    list and acts; the handler outside never sees them."""
    outside = Noted()
    signal.signal(signal.SIGTERM, outside)
    with handling(Noted()) as noted:
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGTERM)
    assert noted == [signal.SIGTERM, signal.SIGTERM]
    assert outside == []
    os.kill(os.getpid(), signal.SIGTERM)
    assert outside == [signal.SIGTERM]


def test_a_signal_ignored_stays_ignored_unless_the_block_takes_it() -> None:
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # what nohup does
    with handling(Noted()) as noted:
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        os.kill(os.getpid(), signal.SIGHUP)
        os.kill(os.getpid(), signal.SIGTERM)
    assert noted == [signal.SIGTERM]
    assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    with handling(Noted(), even_if_ignored=(signal.SIGHUP,)) as taken:
        os.kill(os.getpid(), signal.SIGHUP)
    assert taken == [signal.SIGHUP]
    assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN


def test_a_signal_that_comes_while_a_held_one_is_handed_on_is_handed_on_next_not_at_the_end() -> None:
    """A first Ctrl-C held at the block's start is handed to the handler as the block starts; a
    second one that comes while that handler runs (its frame's caller is the block's start, so it
    is held too) must follow at once, not wait for the block's end: in a show, the second Ctrl-C
    is the one that turns torque off at once."""
    seen: list[int] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        seen.append(signum)
        if len(seen) == 1:
            os.kill(os.getpid(), signal.SIGTERM)  # runs in here, between two bytecodes

    block = handling(handler)
    block._held.append(signal.SIGINT)  # as if SIGINT had come during the start (see the test below)
    with block:
        assert seen == [signal.SIGINT, signal.SIGTERM]
    assert seen == [signal.SIGINT, signal.SIGTERM]


def test_install_and_ignore() -> None:
    replaced = stop_signals.install(raise_interrupt, [signal.SIGTERM])
    assert replaced == {signal.SIGTERM: signal.SIG_DFL}
    assert signal.getsignal(signal.SIGTERM) is raise_interrupt
    stop_signals.ignore()
    assert all(h is signal.SIG_IGN for h in _handlers().values())
    assert stop_signals.install(raise_interrupt) == {}  # all ignored: all stay so


def test_off_the_main_thread_nothing_changes() -> None:
    before = _handlers()
    seen: list[object] = []

    def work() -> None:
        try:
            with handling(raise_interrupt) as h:
                seen.append(_handlers() == before)
            seen.append(h is raise_interrupt)
            seen.append(stop_signals.install(raise_interrupt) == {})
        except BaseException as exc:  # pragma: no cover (reported below)
            seen.append(exc)

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert seen == [True, True, True]
    assert _handlers() == before


def _codes(*functions: Callable[..., Any]) -> frozenset[Any]:
    """The code of ``functions`` and of what is defined in them (comprehensions)."""
    todo = [f.__code__ for f in functions]
    codes = set()
    while todo:
        code = todo.pop()
        codes.add(code)
        todo.extend(c for c in code.co_consts if hasattr(c, "co_code"))
    return frozenset(codes)


START = _codes(handling.__enter__, stop_signals._settable)
"""A block's start: what runs between ``with`` and its body."""
END = _codes(handling.__exit__, stop_signals._put_back)
"""A block's end."""


def _signal_at_instruction(n: int, sig: int, sent: list[int], where: frozenset[Any]) -> Callable[..., Any]:
    """A trace function: at the n-th instruction run in the code ``where``, ``sig`` arrives.
    Python runs a signal's handler between two instructions of the main thread's running frame,
    so the handler set at that moment is called with that frame; an exception from the handler
    comes out at that instruction."""
    count = itertools.count()

    def instruction(frame: FrameType, event: str, arg: object) -> Any:
        if event == "opcode" and next(count) == n:
            sent.append(sig)
            handler = signal.getsignal(sig)
            assert callable(handler)
            handler(sig, frame)
        return instruction

    def call(frame: FrameType, event: str, arg: object) -> Any:
        if frame.f_code not in where:
            return None
        frame.f_trace_lines = False
        frame.f_trace_opcodes = True
        return instruction

    return call


class _Outside(Noted):
    """The handler outside the block: notes the signal and raises, as smhw.cli.main's does."""

    class Raised(Exception):
        pass

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        super().__call__(signum, frame)
        raise self.Raised


@pytest.mark.parametrize("end", ["start", "end"])
@pytest.mark.parametrize("kind", ["raise", "note"])
def test_a_signal_at_any_instruction_of_either_end_of_a_block_is_handled_once_and_the_handlers_are_back(
    kind: str, end: str
) -> None:
    """A stop signal can land anywhere in the block's start or end, their first instructions
    included. Wherever it does, the previous handlers are back after the with statement, and the
    signal went to exactly one handler: the block's (a KeyboardInterrupt out of the with
    statement, or noted) or the previous one (it came before the block, or once the previous
    handlers were back; it raises too)."""
    outside = _Outside()
    signal.signal(signal.SIGTERM, outside)
    before = _handlers()
    instructions = 0
    for n in itertools.count():
        sent: list[int] = []
        block = handling(raise_interrupt if kind == "raise" else Noted())
        raised: type[BaseException] | None = None
        tracer = _signal_at_instruction(n, signal.SIGTERM, sent, START if end == "start" else END)
        try:
            if end == "start":
                sys.settrace(tracer)
                with block:
                    sys.settrace(None)
            else:
                with block:
                    sys.settrace(tracer)
        except (KeyboardInterrupt, _Outside.Raised) as exc:
            raised = type(exc)
        finally:
            sys.settrace(None)
        if not sent:  # n is past the end
            break
        instructions += 1
        assert all(signal.getsignal(s) is before[s] for s in before), (n, _handlers(), before)
        if kind == "raise":
            assert (raised is KeyboardInterrupt) + len(outside) == 1, (n, raised, outside)
        else:
            assert len(block.handler) + len(outside) == 1, (n, raised, block.handler, outside)  # type: ignore[arg-type]
        assert (raised is _Outside.Raised) == bool(outside), n
        outside.clear()
    assert instructions > 20  # the end was walked through, instruction by instruction
