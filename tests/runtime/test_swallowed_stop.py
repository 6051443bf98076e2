"""A stop signal whose KeyboardInterrupt Python swallowed still stops ``smhw play`` before torque.

Python drops an exception raised in a finalizer or a weakref callback ("Exception ignored in
..."), and a signal handler runs wherever the main thread is. The import system's module locks
have weakref callbacks: a reviewer's SIGTERM during ``smhw play``'s start-up was lost that way
(1 run in 30, at 0.38 s), and the show played to its end with exit 0. ``smhw.stop_signals`` notes
each stop signal it turns into KeyboardInterrupt, and the command line (before the command) and
``play`` (before torque on) raise it again if nobody caught it."""

from __future__ import annotations

import gc
import os
import signal
import weakref
from pathlib import Path

import pytest

from smhw import stop_signals
from smhw.cli import main

from .conftest import ARM, REACH

pytestmark = pytest.mark.filterwarnings(
    "ignore::pytest.PytestUnraisableExceptionWarning"
)  # the point of the test


def _swallow_a_sigterm() -> None:
    """SIGTERM, with its handler run inside a weakref callback, where Python drops what it raises."""

    class Thing:
        pass

    def callback(ref: object) -> None:
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(100):  # the handler runs between two of these bytecodes
            pass

    thing = Thing()
    ref = weakref.ref(thing, callback)
    del thing
    gc.collect()
    assert ref() is None


def test_a_swallowed_stop_signal_is_raised_again_where_it_is_checked() -> None:
    with stop_signals.handling(stop_signals.raise_interrupt):
        stop_signals.answered()
        _swallow_a_sigterm()  # no KeyboardInterrupt comes out: Python dropped it
        with pytest.raises(KeyboardInterrupt):
            stop_signals.raise_if_swallowed()
        stop_signals.answered()
        stop_signals.raise_if_swallowed()  # answered: nothing left


def test_smhw_play_stopped_during_start_up_does_not_start_the_show(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from smhw.runtime import session

    real = session.check_duration

    calls: list[object] = []

    def check_and_be_stopped(*args: object, **kwargs: object) -> None:
        if not calls:
            _swallow_a_sigterm()  # as if it had come while a module was imported
        calls.append(args)
        real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(session, "check_duration", check_and_be_stopped)
    monkeypatch.chdir(tmp_path)
    code = main(["play", str(REACH), "--config", str(ARM), "--bus", "sim", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 130
    assert err.strip().endswith("smhw play: interrupted")
    assert calls and "stop:" not in out and "servo" not in out  # no show, no summary (the old code: both)
