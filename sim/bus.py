"""The simulated half-duplex bus: one wire, its clock, the servos on it, and the faults.

Timing model (servo-protocols.md §6), on whatever clock the bus is given:

- The host's bytes go out back to back, 10 bits each at the host's baud: a write issued at time t
  starts when the host's previous bytes have left (its UART is a queue) and each packet is
  handled when its last byte has arrived.
- The addressed servo answers after its Return Delay Time, at the same baud. Replies never overlap:
  a reply starts no earlier than the end of the previous one. In SYNC_READ / BULK_READ each listed
  servo answers after the previous listed servo's reply ends plus its *own* Return Delay Time (the
  e-manual does not say; this is the choice). Fast Sync/Bulk Read segments follow each other with
  no gap, only the first waits its Return Delay Time. A listed servo that stays silent ends a
  Dynamixel group read: the servos after it wait for its reply (:mod:`smhw.sim.devices`).
  A reply lost to a ``drop`` fault still takes its time on the wire; the host just never gets it.
- A servo hears the host only while plugged in, powered up, and within 3 % of the host's baud.
- More than 1.5 ms between two bytes drops a partial packet (the inter-byte timeout).
- Two servos at one ID both answer, at once: their replies collide on the wire
  (:mod:`smhw.sim.collision`) and the host receives what its UART makes of them. (In a group
  read only one of them answers its slot, and a servo listed twice answers once.) Collisions of
  the host with a reply are not modelled: if the host talks over a reply, both arrive intact.

Time-driven faults (unplug windows, brown-outs, held shafts, ambient changes) are applied when the
bus next does anything at or after their time, as of that time; per-reply faults when a reply is
put on the wire.
"""

from __future__ import annotations

import itertools
import math
import numbers
import operator
from collections import deque
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from smhw.errors import SmhwError
from smhw.protocol import byte_time
from smhw.protocol.packets import CorruptPacket, InstructionPacket
from smhw.sim.clock import Clock, VirtualClock
from smhw.sim.collision import collide
from smhw.sim.devices import Device, Reply, device_for
from smhw.sim.faults import Fault, FaultPlan, strike
from smhw.sim.servo import SimServo

if TYPE_CHECKING:
    from smhw.sim.transport import SimTransport

_ROSTER_CHANGES = operator.attrgetter("roster_changes")
_Heard = tuple[int, float, float, float, tuple[SimServo, ...], dict[int, SimServo]]
_SERVO_ID = operator.itemgetter(0)  # Reply.servo_id

INTER_BYTE_TIMEOUT = 1.5e-3
BAUD_TOLERANCE = 0.03


class SimBusError(SmhwError):
    """A simulated bus that cannot exist (mixed protocols, duplicate IDs, ...)."""


def _host_baud(baudrate: object) -> float:
    """The host's baud rate as a float, if it is a finite number > 0 (bps); else SimBusError."""
    if isinstance(baudrate, numbers.Real) and not isinstance(baudrate, bool):
        bps = float(baudrate)
        if 0 < bps < math.inf:
            return bps
    raise SimBusError(f"baudrate must be a finite number of bps > 0, not {baudrate!r}")


class _Burst:
    """Bytes a servo put on the wire: byte i has fully arrived at ``start + (i + 1) * bt``."""

    __slots__ = ("bt", "data", "end", "size", "start", "taken")

    def __init__(self, start: float, data: bytes, bt: float) -> None:
        self.start = start
        self.data = data
        self.bt = bt
        self.taken = 0
        self.size = size = len(data)
        self.end = start + size * bt

    def arrived(self, t: float) -> int:
        """How many bytes (from the beginning) have arrived by ``t``."""
        if t >= self.end:
            return self.size
        return max(0, min(self.size, math.floor((t - self.start) / self.bt + 1e-9)))

    def time_of(self, i: int) -> float:
        """Arrival time of byte ``i`` (0-based)."""
        return self.start + (i + 1) * self.bt


@dataclass
class BusStats:
    host_bytes: int = 0
    servo_bytes: int = 0
    packets: int = 0
    corrupt_packets: int = 0
    replies: int = 0
    faults: int = 0


def _collided(replies: Sequence[Reply]) -> Sequence[Reply]:
    """Replies of different servos sharing an ID (next to each other: they answer the same
    instruction) merged into the one burst the wire carries; other replies untouched. (Two replies
    of one servo never come next to each other: a group read lists each ID once.)"""
    ids = list(map(_SERVO_ID, replies))
    if not any(map(operator.eq, ids, itertools.islice(ids, 1, None))):  # no two neighbours share an ID
        return replies
    out: list[Reply] = []
    for reply in replies:
        prev = out[-1] if out else None
        if prev is not None and prev.servo_id == reply.servo_id:
            out[-1] = Reply(prev.servo_id, collide(prev.data, reply.data), min(prev.delay, reply.delay))
        else:
            out.append(reply)
    return out


class SimBus:
    """Servos sharing one wire. In process, talk to it through :meth:`transport`.

    ``baudrate`` is the rate the host starts at (default: the servos' own rate). ``faults`` is a
    :class:`FaultPlan` or a SPEC string (see :mod:`smhw.sim.faults`), drawn from ``seed``.
    """

    def __init__(
        self,
        servos: Iterable[SimServo],
        *,
        baudrate: float | None = None,
        faults: FaultPlan | str | None = None,
        seed: int = 0,
        clock: Clock | None = None,
        name: str = "sim",
    ) -> None:
        self.servos: list[SimServo] = list(servos)
        if not self.servos:
            raise SimBusError("a simulated bus needs at least one servo")
        self.device: Device = device_for(self.servos)
        ids = [s.id for s in self.servos]
        dupes = sorted({i for i in ids if ids.count(i) > 1})
        if dupes:
            raise SimBusError(f"duplicate servo IDs on one bus: {dupes}")
        self.clock: Clock = clock if clock is not None else VirtualClock()
        self.name = name
        self._baudrate = _host_baud(baudrate if baudrate is not None else self.servos[0].baudrate)
        self._byte_time = self._byte_time_at(self._baudrate)
        if isinstance(faults, FaultPlan):
            self.faults = faults
        else:
            self.faults = FaultPlan.parse(faults, seed, where="faults")
        self.faults.check_servo_ids({name: ids})  # a fault on a missing ID would never fire
        self.faults.bus_ids = lambda: {self.name: [s.id for s in self.servos]}
        self._events: list[Fault] = self.faults.events()
        self._held: dict[int, list[SimServo]] = {}
        """The servos each timed hold blocked (by the hold's id()), for its release."""
        self._pending_plugs: list[tuple[float, list[SimServo]]] = []
        self._parser = self.device.parser()
        self._parsed_to = 0  # parser stream position at the start of the current write
        self._host_free = 0.0
        self._last_host_byte = -math.inf
        self._wire_free = 0.0
        self._rx: deque[_Burst] = deque()
        self._untaken = 0  # bytes in _rx not taken yet
        self._heard: _Heard | None = None
        self.stats = BusStats()
        now = self.clock.now()
        for s in self.servos:
            s.t = max(s.t, now)

    # -- configuration ------------------------------------------------------------------------
    @property
    def protocol(self) -> str:
        return self.device.protocol

    @property
    def baudrate(self) -> float:
        """The host's baud rate."""
        return self._baudrate

    def set_baudrate(self, baudrate: float) -> None:
        if baudrate != self._baudrate:
            self._baudrate = _host_baud(baudrate)
            self._byte_time = self._byte_time_at(self._baudrate)
            self._parser.reset()

    @property
    def byte_time(self) -> float:
        """Seconds one byte takes at the host's baud rate."""
        return self._byte_time

    @staticmethod
    def _byte_time_at(baudrate: float) -> float:
        return byte_time(int(baudrate)) if baudrate.is_integer() else 10.0 / baudrate

    def transport(self) -> SimTransport:
        """A :class:`~smhw.transport.Transport` to this bus (pass it to ``SdkPort``)."""
        from smhw.sim.transport import SimTransport

        return SimTransport(self)

    # -- servos -------------------------------------------------------------------------------
    def __iter__(self) -> Iterator[SimServo]:
        return iter(self.servos)

    def servo(self, servo_id: int) -> SimServo:
        """The servo whose ID is ``servo_id`` now, brought up to the bus time."""
        self.sync()
        for s in self.servos:
            if s.id == servo_id:
                return s
        raise KeyError(f"no servo with ID {servo_id} on this bus (IDs: {sorted(s.id for s in self.servos)})")

    def sync(self) -> None:
        """Apply due events and bring every servo to the bus clock's time."""
        t = self.clock.now()
        self._apply_events(t)
        for s in self.servos:
            s.advance(t)
            s.refresh()

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds pass (virtual clock only; ``dt`` finite and >= 0, else a
        :class:`~smhw.sim.clock.ClockError` and the bus is as it was)."""
        clock = self.clock
        if not isinstance(clock, VirtualClock):
            raise SimBusError("advance() needs the virtual clock; a real-time bus runs on its own")
        clock.advance(dt)
        self.sync()

    def unplug(self, servo_id: int) -> None:
        """Pull the servo whose ID is ``servo_id`` off the wire now: it loses power and stays
        silent until :meth:`plug` (KeyError if the bus has no such servo)."""
        t = self.clock.now()
        self.servo(servo_id).unplug(t)

    def plug(self, servo_id: int) -> None:
        """Put an unplugged servo back on the wire now: it powers up and boots, answering after
        its boot time with its saved (EEPROM) settings (KeyError if the bus has no such servo)."""
        t = self.clock.now()
        for s in self.servos:
            if s.id == servo_id or (not s.plugged and s.get("id") == servo_id):
                s.plug(t)
                return
        raise KeyError(f"no servo with ID {servo_id}")

    def brown_out(self, duration: float = 0.1) -> None:
        """The supply sags now for ``duration`` s (finite, >= 0): every servo loses power and resets."""
        number = isinstance(duration, numbers.Real) and not isinstance(duration, bool)
        if not (number and 0 <= duration < math.inf):
            raise SimBusError(f"brown_out duration must be a finite number of seconds >= 0, not {duration!r}")
        t = self.clock.now()
        self._brown_out(t, duration)

    def _brown_out(self, t: float, duration: float) -> None:
        hit = [s for s in self.servos if s.plugged]
        for s in hit:
            s.unplug(t)
        self._pending_plugs.append((t + duration, hit))
        self._pending_plugs.sort(key=lambda p: p[0])

    def _apply_events(self, t: float) -> None:
        while True:
            next_event = self._events[0].start if self._events else math.inf
            next_plug = self._pending_plugs[0][0] if self._pending_plugs else math.inf
            if min(next_event, next_plug) > t:
                return
            if next_plug <= next_event:
                when, group = self._pending_plugs.pop(0)
                for s in group:
                    s.plug(when)
                continue
            f = self._events.pop(0)
            if f.kind == "brownout":
                self._brown_out(f.start, (f.end or f.start) - f.start)
            elif f.kind == "unplug":
                group = [s for s in self.servos if f.ids is not None and s.id in f.ids and s.plugged]
                for s in group:
                    s.unplug(f.start)
                if f.end is not None:
                    self._pending_plugs.append((f.end, group))
                    self._pending_plugs.sort(key=lambda p: p[0])
            elif f.kind == "release":  # the servos its hold blocked, even if an ID changed since
                strike(f, self._held.pop(id(f.ends), []))
            else:  # hold, heat: on the servos themselves
                group = [s for s in self.servos if f.applies_to(s.id)]
                if f.kind == "hold" and f.end is not None:
                    self._held[id(f)] = group
                strike(f, group)

    def listeners(self, t: float) -> list[SimServo]:
        """Servos that hear the host at time ``t`` (plugged, booted, at the host's baud)."""
        return list(self._hearing(t)[4])

    def by_id(self, t: float) -> Mapping[int, SimServo]:
        """:meth:`listeners` by their ID (shared: do not change it)."""
        return self._hearing(t)[5]

    def _hearing(self, t: float) -> _Heard:
        """(roster changes, host baud, since, until, the listeners at ``t``, the same by ID), kept
        while no servo's ID, baud rate, power or plug changes (``SimServo.roster_changes``, which
        only grow), the host's baud stays and ``t`` stays in [since, until), where no servo's boot
        ends. Handed back whole: no new tuple per packet."""
        cached = self._heard
        changes = sum(map(_ROSTER_CHANGES, self.servos))
        if (
            cached is not None
            and cached[0] == changes
            and cached[1] == self._baudrate
            and cached[2] <= t < cached[3]
        ):
            return cached
        host = self._baudrate
        tolerance = BAUD_TOLERANCE * host
        heard: list[SimServo] = []
        since, until = -math.inf, math.inf  # the span of t with the same servos booted
        for s in self.servos:
            if s.plugged and abs(s.baudrate - host) <= tolerance:
                if t >= s.ready_at:
                    heard.append(s)
                    since = max(since, s.ready_at)
                else:
                    until = min(until, s.ready_at)
        found = tuple(heard)
        ids = {s.id: s for s in found}
        made = self._heard = (changes, host, since, until, found, ids)
        return made

    # -- the host's side of the wire ----------------------------------------------------------
    def transmit(self, data: bytes, t: float) -> None:
        """The host puts ``data`` on the wire at time ``t`` (or when its UART is free)."""
        if not data:
            return
        bt = self._byte_time
        start = max(t, self._host_free)
        if self._parser.pending and start - self._last_host_byte > INTER_BYTE_TIMEOUT:
            self._parser.reset()
        base = self._parser.position
        self._host_free = self._last_host_byte = start + len(data) * bt
        self.stats.host_bytes += len(data)
        for packet in self._parser.feed(bytes(data)):
            done = start + (packet.end - base) * bt
            self._apply_events(done)
            self._handle(packet, done)

    def _handle(self, packet: InstructionPacket | CorruptPacket, t: float) -> None:
        self.stats.packets += 1
        if isinstance(packet, CorruptPacket):
            self.stats.corrupt_packets += 1
        try:
            replies = self.device.handle(self, packet, t)
        except Exception as exc:  # a simulator bug must not take the byte loop down
            import sys

            print(f"smhw.sim: error handling {packet!r}: {exc!r}", file=sys.stderr)
            return
        self._schedule(replies, t)

    def _schedule(self, replies: Sequence[Reply], t: float) -> None:
        if not replies:
            return
        if len(replies) > 1:
            replies = _collided(replies)
        bt = self._byte_time
        prev = t
        stats = self.stats
        if not self.faults:  # the usual case; nothing below can add a fault
            rx = self._rx
            wire_free = self._wire_free
            sent = 0
            for _, data, delay in replies:
                start = prev + delay  # max(prev + delay, wire_free), written out
                if start < wire_free:
                    start = wire_free
                burst = _Burst(start, data, bt)
                rx.append(burst)
                prev = burst.end
                if prev > wire_free:
                    wire_free = prev
                sent += burst.size
            self._wire_free = wire_free
            self._untaken += sent
            stats.servo_bytes += sent
            stats.replies += len(replies)
            return
        for reply in replies:
            start = max(prev + reply.delay, self._wire_free)
            data = reply.data
            if self.faults:
                m = self.faults.mangle(reply.servo_id, data)
                if m.applied:
                    stats.faults += 1
                if m.dropped:  # lost on its way to the host: the wire still carried it
                    prev = start + len(data) * bt
                    if prev > self._wire_free:
                        self._wire_free = prev
                    continue
                start += m.delay
                if m.noise:
                    self._push(_Burst(start, m.noise, bt))
                    start += len(m.noise) * bt
                data = m.data
            burst = _Burst(start, data, bt)  # _push, inline
            self._rx.append(burst)
            prev = burst.end
            if prev > self._wire_free:
                self._wire_free = prev
            self._untaken += burst.size
            stats.servo_bytes += burst.size
            stats.replies += 1

    def _push(self, burst: _Burst) -> None:
        self._rx.append(burst)
        self._wire_free = max(self._wire_free, burst.end)
        self._untaken += burst.size
        self.stats.servo_bytes += burst.size

    # -- what the host receives ---------------------------------------------------------------
    def arrival_of(self, n: int) -> float | None:
        """The time at which ``n`` untaken bytes will have arrived (None: they never will)."""
        if n <= 0:
            return -math.inf
        untaken = self._untaken
        if n >= untaken:  # all that is on the wire (the host's usual wait), or more
            last = self._rx[-1] if n == untaken else None
            if last is None or not last.size:
                return None if n > untaken else self._arrival_of(n)
            return last.time_of(last.size - 1)
        return self._arrival_of(n)

    def _arrival_of(self, n: int) -> float | None:
        left = n
        for b in self._rx:
            have = b.size - b.taken
            if left <= have:
                return b.time_of(b.taken + left - 1)
            left -= have
        return None

    def next_delivery(self, hold: float = 0.0) -> float | None:
        """When the real-time server should pass on what has arrived (None: nothing is coming).

        That is when the first untaken burst has completely arrived or, with ``hold`` > 0, when
        the train of bursts that follow it back to back (a group read's replies) has, as long as
        it ends within ``hold`` seconds of the first one's end.
        """
        due: float | None = None
        limit = math.inf
        for b in self._rx:
            if due is None:
                if b.taken < len(b.data):
                    due = b.end
                    limit = due + hold
            elif b.start <= due + 1e-9 and b.end <= limit:
                due = b.end
            else:
                break
        return due

    def take(self, t: float, limit: int | None = None) -> bytes:
        """Remove and return up to ``limit`` bytes that have arrived by ``t``."""
        rx = self._rx
        if not rx:
            return b""
        untaken = self._untaken
        if untaken and t >= rx[-1].end and (limit is None or limit >= untaken) and not rx[0].taken:
            # everything on the wire has arrived and is wanted (the usual take): in one piece
            out_all = b"".join([b.data for b in rx])
            rx.clear()
            self._untaken = 0
            return out_all
        out = bytearray()
        room = limit  # limit - len(out), or None: no limit
        while rx and (room is None or room > 0):
            b = rx[0]
            taken, size = b.taken, b.size
            got = size if t >= b.end else b.arrived(t)
            want = got - taken
            if room is not None and want > room:
                want = room
            if want > 0:
                out += b.data if want == size else b.data[taken : taken + want]  # (taken is 0 then)
                b.taken = taken = taken + want
                self._untaken -= want
                if room is not None:
                    room -= want
            if taken >= size:
                rx.popleft()
                continue
            break
        return bytes(out)

    def discard(self, t: float) -> None:
        """Drop the bytes that have arrived by ``t`` (``reset_input_buffer``)."""
        self.take(t)
