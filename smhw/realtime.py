"""Real-time scheduling for the control loop on Linux: SCHED_FIFO for the loop and its bus threads.

Why: under the normal scheduler any other runnable thread (a browser, a camera, the simulator
serving a pty) can take the core the loop needs at a deadline, and the loop then waits for its
turn. A SCHED_FIFO thread runs as soon as it is runnable and keeps the core until it sleeps.
Measured on the 500 Hz pty benchmark (bench/RESULTS.md): beside two CPU-bound programs,
31.6 % of the deadlines missed with the normal scheduler, 2.6 % with the loop and the server at
priority 50; on a quiet host p99 of the period error 0.32 -> 0.12 ms (a host that pauses the
whole VM is not helped). It is asked for (``runtime.priority``, ``smhw play --priority``), never taken by
default: a busy loop at real-time priority on a one-core board competes with the kernel's own
work. The kernel's real-time throttling (by default 5 % of each second left to other tasks) keeps
a runaway loop from freezing the machine.

Not permitted (not root, and no ``rtprio`` limit) or not Linux: the show runs with the normal
scheduler and :attr:`RealtimeScheduling.refused` says why and what to change.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterable

PRIORITY_MAX = 99
"""The highest SCHED_FIFO priority Linux accepts (1 is the lowest)."""

HOW_TO_ALLOW = (
    "run as root, or give your user a real-time limit: a line '<user> - rtprio 99' in "
    "/etc/security/limits.d/99-smhw.conf, then log in again (docs/runtime.md, 'Real-time priority')"
)


class RealtimeScheduling:
    """SCHED_FIFO at ``priority`` for the given threads between :meth:`begin` and :meth:`end`.

    ``priority`` 0 does nothing. Each thread gets back the policy and priority it had."""

    def __init__(self, priority: int) -> None:
        if not 0 <= priority <= PRIORITY_MAX:
            raise ValueError(f"priority must be 0 (normal scheduling) or 1..{PRIORITY_MAX}, not {priority}")
        self.priority = priority
        self.refused: str | None = None
        """Why the priority could not be set (the show then ran with the normal scheduler)."""
        self._saved: list[tuple[int, int, int]] = []
        """(thread id, policy, priority) before :meth:`begin`, to put back."""

    def begin(self, thread_ids: Iterable[int]) -> None:
        """Raise every thread of ``thread_ids`` (Linux thread ids, 0 for the calling thread)."""
        if self.priority == 0 or self._saved:
            return
        if not hasattr(os, "sched_setscheduler"):
            self.refused = f"real-time priority {self.priority} not set: this OS has no SCHED_FIFO"
            return
        param = os.sched_param(self.priority)
        for tid in dict.fromkeys(thread_ids):
            try:
                old = (tid, os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            except PermissionError:
                self.end()  # all or nothing: no loop thread left ahead of its bus threads
                self.refused = f"real-time priority {self.priority} not permitted: {HOW_TO_ALLOW}"
                return
            except OSError as exc:  # a thread that has just ended, or a priority out of range
                self.end()
                self.refused = f"real-time priority {self.priority} not set: {exc.strerror or exc}"
                return
            self._saved.append(old)

    def end(self) -> None:
        """Give every raised thread its old scheduling back (a thread already gone is skipped)."""
        while self._saved:
            tid, policy, priority = self._saved.pop()
            with contextlib.suppress(OSError):  # the thread ended during the show
                os.sched_setscheduler(tid, policy, os.sched_param(priority))

    @property
    def active(self) -> bool:
        return bool(self._saved)


def not_permitted() -> str | None:
    """Why this process may not use SCHED_FIFO (None: it may). Tried on a short-lived thread at
    the lowest priority, so the caller's own scheduling is never touched."""
    if not hasattr(os, "sched_setscheduler"):
        return "this OS has no SCHED_FIFO"
    why: list[str | None] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            why.append(None)
        except PermissionError:
            why.append(f"not permitted for this user: {HOW_TO_ALLOW}")
        except OSError as exc:
            why.append(str(exc.strerror or exc))

    t = threading.Thread(target=probe, name="smhw-rt-probe")
    t.start()
    t.join()
    return why[0]
