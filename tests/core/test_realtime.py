"""Real-time scheduling (smhw.realtime): raised on the threads asked, put back, refused cleanly."""

from __future__ import annotations

import os
import threading
import traceback
from collections.abc import Callable, Iterator

import pytest

from smhw.realtime import RealtimeScheduling

linux_only = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no SCHED_FIFO on this OS")


def permitted() -> bool:
    """Whether this process may use SCHED_FIFO (root, or an rtprio limit): tried on a thread."""
    if not hasattr(os, "sched_setscheduler"):
        return False
    ok: list[bool] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            ok.append(True)
        except PermissionError:
            ok.append(False)

    t = threading.Thread(target=probe)
    t.start()
    t.join()
    return ok[0]


needs_rt = pytest.mark.skipif(
    not permitted(), reason="SCHED_FIFO not permitted here (not root, no rtprio limit)"
)


def policy(tid: int) -> tuple[int, int]:
    return os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority


@pytest.fixture
def worker() -> Iterator[int]:
    """A thread that lives for the test: its Linux thread id."""
    stop = threading.Event()
    t = threading.Thread(target=stop.wait, daemon=True)
    t.start()
    assert t.native_id is not None
    yield t.native_id
    stop.set()
    t.join()


def test_priority_zero_changes_nothing(worker: int) -> None:
    before = [policy(0), policy(worker)] if hasattr(os, "sched_getscheduler") else []
    rt = RealtimeScheduling(0)
    rt.begin([threading.get_native_id(), worker])
    assert not rt.active and rt.refused is None
    if before:
        assert [policy(0), policy(worker)] == before


def test_a_priority_outside_1_to_99_is_refused() -> None:
    for bad in (-1, 100):
        with pytest.raises(ValueError, match=r"1\.\.99"):
            RealtimeScheduling(bad)


@linux_only
@needs_rt
def test_every_thread_asked_runs_fifo_until_end_then_gets_its_old_scheduling_back(worker: int) -> None:
    me = threading.get_native_id()
    before = {me: policy(me), worker: policy(worker)}
    rt = RealtimeScheduling(12)
    try:
        rt.begin([me, worker, me])  # a thread named twice is raised (and put back) once
        assert rt.refused is None and rt.active
        assert policy(me) == (os.SCHED_FIFO, 12)
        assert policy(worker) == (os.SCHED_FIFO, 12)
        t = threading.Thread(target=lambda: None)  # a thread started now inherits it (Linux)
        t.start()
        t.join()
    finally:
        rt.end()
    assert {me: policy(me), worker: policy(worker)} == before
    assert not rt.active


@linux_only
@needs_rt
def test_a_thread_that_cannot_be_raised_leaves_none_raised(worker: int) -> None:
    with open("/proc/sys/kernel/pid_max") as f:
        no_such_thread = int(f.read()) + 1  # above every id the kernel hands out
    me = threading.get_native_id()
    before = policy(me), policy(worker)
    rt = RealtimeScheduling(12)
    rt.begin([me, worker, no_such_thread])
    assert rt.refused == "real-time priority 12 not set: No such process"
    assert not rt.active
    assert (policy(me), policy(worker)) == before  # all or nothing


def unprivileged(work: Callable[[], str]) -> str:
    """What ``work()`` returns, run in a forked child as a user without an rtprio limit (nobody,
    when the tests run as root; else this user): the kernel's own refusal of SCHED_FIFO, not a
    stand-in. Skips where this user may use SCHED_FIFO."""
    if os.geteuid() != 0 and permitted():
        pytest.skip("this user may use SCHED_FIFO (an rtprio limit), so it cannot be refused")
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: drop root, work, report through the pipe, exit without cleanup
        code = 1
        try:
            os.close(r)
            if os.geteuid() == 0:
                os.setgroups([])
                os.setgid(65534)
                os.setuid(65534)
            os.write(w, work().encode())
            code = 0
        except BaseException:
            os.write(w, traceback.format_exc().encode())
        finally:
            os._exit(code)
    os.close(w)
    with os.fdopen(r) as f:
        out = f.read()
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0, out
    return out


@linux_only
def test_not_permitted_says_why_and_how_to_allow_it_and_changes_nothing() -> None:
    def work() -> str:
        rt = RealtimeScheduling(20)
        rt.begin([threading.get_native_id()])
        return f"{rt.refused}\n{os.sched_getscheduler(0) == os.SCHED_OTHER} {rt.active}\n"

    refused, state = unprivileged(work).strip().splitlines()
    assert refused.startswith("real-time priority 20 not permitted: ")
    assert "rtprio" in refused and "/etc/security/limits.d/" in refused and "docs/runtime.md" in refused
    assert state == "True False"
