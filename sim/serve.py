"""The out-of-process way in: the simulated bus behind a pseudo-terminal, in real time.

Any program that opens a serial port (the vendor SDKs' examples, other servo libraries) opens the
pty's slave path as if a USB adapter with servos were plugged in. The bus is the same
:class:`~smhw.sim.bus.SimBus` as in process, on a monotonic clock.

Wire timing in real time (docs/sim.md, "Real time over the pty"):

- A request is on the wire from the moment the server sees its bytes (the pty keeps no time
  stamp of the client's write), so the reply can never come earlier than the physical wire
  allows; the server's wake-up latency (a few µs when idle) counts like an adapter's USB latency.
- Received bytes are passed on when their last byte has arrived; a train of back-to-back replies
  (a group read) goes out in one write when its last byte has arrived, if that is within
  :data:`HOLD` of the first reply's end, as a USB adapter's 1 ms latency timer would pass it on.
- The server sleeps until :data:`SPIN` before a write is due, then watches the clock for the
  rest, with the timer slack of its thread at 1 ns (Linux), so writes are on time to a few µs.

The pty carries no real baud rate, but it stores the one the client configured (termios), so the
server reads it before handling each chunk of bytes: a client at the wrong rate gets no answer,
and after a servo's baud change the client must follow, as with real hardware. (If the rate
cannot be read, the server assumes the client is right.)
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import select
import signal
import struct
import sys
import termios
import tty
from collections.abc import Callable
from typing import Protocol

from smhw import stop_signals
from smhw.sim.clock import Clock, MonotonicClock

SPIN = 100e-6
"""Seconds before a write is due at which the server stops sleeping and watches the clock.

A timed wait on a loaded 2-core VM overshoots by 40-100 µs even with 1 ns timer slack; watching
the clock for the last 100 µs costs at most that much CPU per write (one write per group read)."""

HOLD = 1e-3
"""Longest a train of back-to-back replies is held so that it goes out in one write (s)."""

IDLE_WAIT = 0.5
"""Seconds between wake-ups when nothing is due (signals also wake the server)."""

_TCGETS2 = 0x802C542A  # Linux: read struct termios2 (its c_ospeed holds any rate, BOTHER or not)
_PR_SET_TIMERSLACK, _PR_GET_TIMERSLACK = 29, 30
_SPEEDS = {
    getattr(termios, f"B{rate}"): rate
    for rate in (
        9600,
        19200,
        38400,
        57600,
        115200,
        230400,
        460800,
        500000,
        576000,
        921600,
        1000000,
        1152000,
        1500000,
        2000000,
        2500000,
        3000000,
        3500000,
        4000000,
    )
    if hasattr(termios, f"B{rate}")
}
_LINUX = sys.platform.startswith("linux")


def client_baudrate(fd: int, buf: bytearray | None = None) -> int | None:
    """The baud rate the client set on the pty, or None if it cannot be read.

    On Linux one ``TCGETS2`` ioctl (into ``buf``, 44 bytes, if given) answers for any rate;
    elsewhere the termios speed constant is looked up.
    """
    if _LINUX:
        buf = bytearray(44) if buf is None else buf
        try:
            fcntl.ioctl(fd, _TCGETS2, buf)
        except OSError:
            pass
        else:
            ospeed = struct.unpack_from("I", buf, 40)[0]
            if ospeed:
                return int(ospeed)
    try:
        speed = termios.tcgetattr(fd)[5]
    except termios.error:
        return None
    return _SPEEDS.get(speed)


def precise_timers() -> Callable[[], None]:
    """Set this thread's timer slack to 1 ns (Linux; the default 50 µs makes every timed wait end
    up to 50 µs late). Returns the function that restores the previous slack."""
    if not _LINUX:
        return lambda: None
    try:
        import ctypes

        prctl = ctypes.CDLL(None, use_errno=True).prctl
        prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
        prctl.restype = ctypes.c_int
        old = prctl(_PR_GET_TIMERSLACK, 0, 0, 0, 0)
        if old <= 0 or prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) != 0:
            return lambda: None
    except (OSError, AttributeError):  # no libc symbol: keep the default slack
        return lambda: None

    def restore() -> None:
        prctl(_PR_SET_TIMERSLACK, old, 0, 0, 0)

    return restore


class Lateness:
    """How long after its wire time each write went out: a histogram in 10 µs bins up to 5 ms."""

    BIN = 10e-6
    BINS = 500

    def __init__(self) -> None:
        self.counts = [0] * (self.BINS + 1)
        self.count = 0
        self.max = 0.0
        self.watched = 0.0
        """Seconds spent watching the clock before writes (CPU the precise timing costs)."""

    def add(self, late: float) -> None:
        late = max(0.0, late)
        self.counts[min(self.BINS, int(late / self.BIN))] += 1
        self.count += 1
        if late > self.max:
            self.max = late

    def quantile(self, q: float) -> float:
        """Upper edge of the bin holding the ``q`` quantile (the max beyond the last bin)."""
        if not self.count:
            return 0.0
        seen, rank = 0, q * self.count
        for i, n in enumerate(self.counts):
            seen += n
            if seen >= rank and n:
                return self.max if i == self.BINS else min(self.max, (i + 1) * self.BIN)
        return self.max

    def summary(self) -> str:
        if not self.count:
            return "no writes"
        us = [1e6 * self.quantile(q) for q in (0.5, 0.99)]
        return (
            f"{self.count} writes at most {us[0]:.0f} µs after their wire time (median), "
            f"{us[1]:.0f} µs (p99), {1e6 * self.max:.0f} µs (max); "
            f"{1e6 * self.watched / self.count:.0f} µs per write watching the clock"
        )


class Wire(Protocol):
    """What the server needs of a bus (:class:`~smhw.sim.bus.SimBus` has it)."""

    @property
    def clock(self) -> Clock: ...

    def set_baudrate(self, baudrate: float) -> None: ...

    def transmit(self, data: bytes, t: float) -> None: ...

    def next_delivery(self, hold: float = 0.0) -> float | None: ...

    def take(self, t: float, limit: int | None = None) -> bytes: ...


class PtyServer:
    """Serve ``bus`` (a :class:`~smhw.sim.bus.SimBus` on a :class:`MonotonicClock`) on a fresh
    pseudo-terminal.

    ``hold`` and ``spin`` (seconds) default to :data:`HOLD` and :data:`SPIN`; 0 writes every reply
    on its own, or never watches the clock.
    """

    def __init__(self, bus: Wire, *, hold: float = HOLD, spin: float = SPIN) -> None:
        if not isinstance(bus.clock, MonotonicClock):
            raise TypeError("PtyServer needs a bus on a MonotonicClock")
        self.bus = bus
        self.hold = hold
        self.spin = spin
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo, no line editing: bytes pass through untouched
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self._stop = False
        self._termios = bytearray(44)
        self.errors = 0
        self.overflowed = 0
        self.lateness = Lateness()

    def stop(self, *_: object) -> None:
        self._stop = True

    def serve(self) -> None:
        """Run until :meth:`stop` (or SIGINT/SIGTERM via :meth:`serve_until_signalled`)."""
        wake_r, wake_w = os.pipe()
        os.set_blocking(wake_r, False)
        os.set_blocking(wake_w, False)
        old_wakeup = signal.set_wakeup_fd(wake_w)
        restore_timers = precise_timers()
        try:
            while not self._stop:
                try:
                    self._step(wake_r)
                except Exception as exc:  # never let one bad moment end the server
                    self.errors += 1
                    print(f"smhw sim serve: {exc!r}", file=sys.stderr)
        finally:
            restore_timers()
            signal.set_wakeup_fd(old_wakeup)
            os.close(wake_r)
            os.close(wake_w)

    def serve_until_signalled(self) -> None:
        stopping = (signal.SIGINT, signal.SIGTERM)
        with stop_signals.handling(self.stop, stopping, even_if_ignored=stopping):
            self.serve()

    def _step(self, wake_r: int) -> None:
        """Wait for the client's bytes or the next write, whichever comes first; handle it."""
        now = self.bus.clock.now
        due = self.bus.next_delivery(self.hold)
        timeout = IDLE_WAIT
        if due is not None:
            timeout = due - now() - self.spin
            if timeout <= 0:
                self._deliver(due)
                return
        readable, _, _ = select.select([self.master, wake_r], [], [], timeout)
        arrived = now()  # the bytes are in the pty by now: their wire time starts here
        if wake_r in readable:
            with contextlib.suppress(BlockingIOError):
                os.read(wake_r, 512)
        if self.master in readable:
            self._receive(arrived)

    def _receive(self, arrived: float) -> None:
        try:
            data = os.read(self.master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        if data:
            rate = client_baudrate(self.slave, self._termios)
            if rate is not None:
                self.bus.set_baudrate(rate)
            self.bus.transmit(data, arrived)

    def _deliver(self, due: float) -> float:
        """Write what has arrived by ``due``, watching the clock for the last moments; returns
        the time of the write."""
        now = self.bus.clock.now
        t = start = now()
        while t < due:  # at most ``spin`` seconds
            t = now()
        out = self.bus.take(t)
        self.lateness.add(t - due)
        self.lateness.watched += t - start
        while out:
            try:
                n = os.write(self.master, out)
            except BlockingIOError:  # nobody is reading: the bytes are lost, as on a real adapter
                self.overflowed += len(out)
                break
            out = out[n:]
        return t

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)
