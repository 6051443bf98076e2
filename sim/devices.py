"""The device side of each wire protocol: instruction packets in, status packets out.

A device turns one parsed instruction into calls on the addressed :class:`SimServo` objects and
into the replies they put on the wire, with the protocol's broadcast rules, status-return levels
and error codes. Parsing and encoding are the device halves of :mod:`smhw.protocol`.

Dynamixel group reads chain: in a SYNC_READ / BULK_READ (and their fast forms, and Protocol 1.0
Bulk Read) each listed servo sends after the reply of the servo listed before it, so a servo that
stays silent (unplugged, Status Return Level 0) silences every servo after it: they wait for a
reply that never comes (ROBOTIS-GIT/DynamixelSDK#364, seen on a logic analyser in #331; Protocol
1.0 Bulk Read in the e-manual). A per-reply fault (:mod:`smhw.sim.faults`) does not break the
chain: a ``drop`` is a reply lost on its way to the host, which the servos on the wire heard.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from itertools import repeat
from typing import TYPE_CHECKING, NamedTuple, Protocol

from smhw.protocol import ProtocolError, dxl1, dxl2, feetech
from smhw.protocol.packets import CorruptPacket, InstructionPacket
from smhw.sim.servo import AX_ANGLE, AX_CHECKSUM, AX_INSTRUCTION, AX_RANGE, Refusal, SimServo

if TYPE_CHECKING:
    from smhw.sim.bus import SimBus


class Reply(NamedTuple):
    """Bytes one servo sends, ``delay`` seconds after the previous reply (or the instruction) ends.
    Neighbouring replies with one ID come from different servos sharing it (a group read lists
    each ID once: :func:`_first_places`), so the bus merges them as a collision."""

    servo_id: int
    data: bytes
    delay: float


def _first_places(reads: Iterable[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
    """The reads of a group read with each ID at its first place only.

    The e-manual forbids listing an ID twice, so what a servo does then is unverified. The choice:
    it answers once, at its first place (one instruction, one status packet, as for every other
    instruction), and the later entries of its ID are passed over as if absent."""
    seen: set[int] = set()
    out = []
    for read in reads:
        if read[0] not in seen:
            seen.add(read[0])
            out.append(read)
    return out


class _Later:
    """An action a servo takes after its reply is composed (REBOOT, FACTORY_RESET)."""

    def __init__(self, fn: Callable[[float], None], t: float) -> None:
        self.fn = fn
        self.t = t

    def __call__(self) -> None:
        self.fn(self.t)


class Parser(Protocol):
    @property
    def pending(self) -> int: ...

    @property
    def position(self) -> int: ...

    def reset(self) -> None: ...

    def feed(self, data: bytes) -> Sequence[InstructionPacket | CorruptPacket]: ...


class Device(Protocol):
    protocol: str

    def parser(self) -> Parser: ...

    def handle(self, bus: SimBus, packet: InstructionPacket | CorruptPacket, t: float) -> list[Reply]: ...


def _addressed(bus: SimBus, packet_id: int, t: float, broadcast: int) -> list[SimServo]:
    return [s for s in bus.listeners(t) if packet_id in (broadcast, s.id)]


def _by_id(bus: SimBus, t: float) -> Mapping[int, SimServo]:
    return bus.by_id(t)


def _up_to(servos: Iterable[SimServo], t: float) -> Iterator[SimServo]:
    """Each of ``servos`` brought up to ``t`` just before it is yielded, so that the error byte
    of the status it answers a PING or a corrupt packet with is its state now (an Alert since the
    last packet), not the last packet's. The one home of that step for every protocol; lazy, so
    each servo is advanced right before its own answer, as the firmware would."""
    for s in servos:
        s.advance(t)
        yield s


# -- Dynamixel Protocol 2.0 -----------------------------------------------------------------------

I2 = dxl2.Instruction
E2 = dxl2.ErrorNumber
_REFUSAL_P2 = {
    Refusal.ACCESS: E2.ACCESS,
    Refusal.RANGE: E2.DATA_RANGE,
    Refusal.LENGTH: E2.DATA_LENGTH,
    Refusal.LIMIT: E2.DATA_LIMIT,
    Refusal.FAIL: E2.RESULT_FAIL,
}
_READS_P2 = (I2.READ, I2.SYNC_READ, I2.FAST_SYNC_READ, I2.BULK_READ, I2.FAST_BULK_READ)
_BROADCAST_ONLY_P2 = (
    I2.SYNC_READ,
    I2.FAST_SYNC_READ,
    I2.BULK_READ,
    I2.FAST_BULK_READ,
    I2.SYNC_WRITE,
    I2.BULK_WRITE,
)


class StatusEncoder:
    """Protocol 2.0 status packets, as :func:`dxl2.encode_status` makes them, faster.

    Packets with the same ID, error and parameter count share everything up to the parameters, so
    that part and its CRC are built once; the CRC then runs over the parameters only. A packet that
    needs byte stuffing goes the long way.
    """

    def __init__(self) -> None:
        self._heads: dict[tuple[int, int, int], tuple[bytes, int]] = {}

    def __call__(self, packet_id: int, error: int, params: bytes = b"") -> bytes:
        error &= 0xFF
        key = (packet_id, error, len(params))
        head = self._heads.get(key)
        if head is None:
            length = len(params) + 4  # INST, ERR, params, CRC
            if not 0 <= packet_id <= 0xFF or length > dxl2.MAX_PACKET_LEN:
                return dxl2.encode_status(packet_id, error, params)  # it raises the error
            prefix = dxl2.HEADER + bytes((packet_id, length & 0xFF, length >> 8, dxl2.STATUS, error))
            head = self._heads[key] = (prefix, dxl2.crc16(prefix))
        if b"\xfd" in params and b"\xff\xff\xfd" in bytes((dxl2.STATUS, error)) + params:
            return dxl2.encode_status(packet_id, error, params)
        crc = dxl2.crc16(params, head[1])
        return head[0] + params + bytes((crc & 0xFF, crc >> 8))


class Dxl2Device:
    """Dynamixel Protocol 2.0 firmware front end (servo-protocols.md §1)."""

    protocol = "dxl2"

    def __init__(self) -> None:
        self._encode = StatusEncoder()
        self._fast_heads: dict[tuple[int, ...], tuple[bytes, int]] = {}  # fast reply headers and their CRC

    def parser(self) -> Parser:
        return dxl2.InstructionParser()

    def handle(self, bus: SimBus, packet: InstructionPacket | CorruptPacket, t: float) -> list[Reply]:
        if isinstance(packet, CorruptPacket):
            answering = (s for s in _addressed(bus, packet.id, t, -1) if s.status_return_level == 2)
            return [self._status(s, E2.CRC) for s in _up_to(answering, t)]
        inst, pid, params = packet.instruction, packet.id, packet.params
        broadcast = pid == dxl2.BROADCAST_ID
        if inst in _BROADCAST_ONLY_P2:
            return self._group(bus, inst, params, t) if broadcast else []
        servos = _addressed(bus, pid, t, dxl2.BROADCAST_ID)
        secondary = [] if broadcast else self._secondary(bus, pid, t, servos)
        replies: list[Reply] = []
        if inst == I2.PING:
            for s in _up_to(sorted(servos, key=lambda s: s.id), t):
                params_out = s.model.model_number.to_bytes(2, "little") + bytes((s.model.firmware,))
                replies.append(self._status(s, 0, params_out))
            return replies
        for s in servos + secondary:
            level, sid = s.status_return_level, s.id  # as they were when the packet arrived
            error, data, after = self._unicast(s, inst, params, t, broadcast or s in secondary)
            if broadcast or s in secondary:
                if after is not None:
                    after()
                continue
            if level == 2 or (level == 1 and inst in _READS_P2):
                replies.append(self._status(s, error, data, sid))
            if after is not None:
                after()
        return replies

    def _secondary(self, bus: SimBus, pid: int, t: float, primary: list[SimServo]) -> list[SimServo]:
        """Servos whose Secondary ID is ``pid``: they act on the packet but never answer."""
        if primary:
            return []
        return [s for s in bus.listeners(t) if s.has("secondary_id") and s.get("secondary_id") == pid < 253]

    def _status(self, servo: SimServo, error: int, params: bytes = b"", sid: int | None = None) -> Reply:
        """A status packet from ``servo`` (with the ID it had when the instruction arrived)."""
        sid = servo.id if sid is None else sid
        return Reply(sid, self._encode(sid, error | servo.status_error(), params), servo.return_delay)

    def _unicast(
        self, s: SimServo, inst: int, params: bytes, t: float, silent: bool
    ) -> tuple[int, bytes, _Later | None]:
        """Run one instruction on one servo: (error number, reply params, action after replying)."""
        try:
            if inst == I2.READ:
                address, length = dxl2.parse_read(params)
                data = s.read(address, length, t)
                if isinstance(data, Refusal):
                    return _REFUSAL_P2[data], b"", None
                return 0, data, None
            if inst in (I2.WRITE, I2.REG_WRITE):
                address, data = dxl2.parse_write(params)
                if inst == I2.WRITE:
                    refusal = s.write(address, data, t)
                    return (_REFUSAL_P2[refusal] if refusal else 0), b"", None
                s.advance(t)
                checked = s.check_write(address, data)
                if isinstance(checked, Refusal):
                    return _REFUSAL_P2[checked], b"", None
                s.registered = (address, data)
                s.apply({})
                return 0, b"", None
            if inst == I2.ACTION:
                return self._action(s, t), b"", None
            if inst == I2.REBOOT:
                return 0, b"", _Later(s.reboot, t)
            if inst == I2.FACTORY_RESET:
                option = params[0] if params else 0xFF
                if option not in (0x01, 0x02, 0xFF):
                    return E2.DATA_RANGE, b"", None
                if silent and option == 0xFF:  # firmware 42+: a broadcast reset-all is ignored
                    return 0, b"", None
                return 0, b"", _Later(lambda when: s.factory_reset(option, when), t)
            if inst == I2.CLEAR:
                if params != dxl2.CLEAR_MULTI_TURN:
                    return E2.RESULT_FAIL, b"", None
                s.advance(t)
                s.refresh()
                if s.get("moving"):
                    return E2.RESULT_FAIL, b"", None
                s._reset_turns()
                s.follower.reset(s.actual)
                s.apply({})
                return 0, b"", None
            if inst == I2.CONTROL_TABLE_BACKUP:
                return self._backup(s, params, t), b"", None
        except ProtocolError:
            return E2.DATA_LENGTH, b"", None
        return E2.INSTRUCTION, b"", None

    def _action(self, s: SimServo, t: float) -> int:
        if s.registered is None:
            return E2.INSTRUCTION
        address, data = s.registered
        s.registered = None
        refusal = s.write(address, data, t)
        return _REFUSAL_P2[refusal] if refusal else 0

    def _backup(self, s: SimServo, params: bytes, t: float) -> int:
        if len(params) != 5 or params[1:] != dxl2.BACKUP_MAGIC or params[0] not in (1, 2):
            return E2.DATA_RANGE
        s.advance(t)
        if s.torque_on:
            return E2.ACCESS
        if params[0] == 1:
            s.backup = bytes(s.mem)
        elif s.backup is None:
            return E2.RESULT_FAIL
        else:
            values = {}
            for reg in s.model.registers.values():
                if reg.writable:
                    values[reg.name] = reg.from_raw(
                        int.from_bytes(s.backup[reg.address : reg.address + reg.size], "little")
                    )
            s.apply(values)
        s.apply({})
        return 0

    def _group(self, bus: SimBus, inst: int, params: bytes, t: float) -> list[Reply]:
        servos = _by_id(bus, t)
        try:
            if inst == I2.SYNC_WRITE:
                address, _, items = dxl2.parse_sync_write(params)
                for sid, data in items:
                    s = servos.get(sid)
                    if s is not None:
                        s.write(address, data, t)
                return []
            if inst == I2.BULK_WRITE:
                for sid, address, data in dxl2.parse_bulk_write(params):
                    if sid in servos:
                        servos[sid].write(address, data, t)
                return []
            if inst in (I2.SYNC_READ, I2.FAST_SYNC_READ):
                address, length, ids = dxl2.parse_sync_read(params)
                n = len(ids)
                reads: Iterable[tuple[int, int, int]] = zip(
                    ids, repeat(address, n), repeat(length, n), strict=True
                )
                lengths = (length,) * n
                if len(set(ids)) < n:
                    reads = _first_places(reads)
            else:
                reads = dxl2.parse_bulk_read(params)
                lengths = tuple([length for _, _, length in reads])
                if len({sid for sid, _, _ in reads}) < len(reads):
                    reads = _first_places(reads)
        except ProtocolError:
            return []
        if inst in (I2.FAST_SYNC_READ, I2.FAST_BULK_READ):
            return self._fast_reads(servos, reads, lengths, t)
        replies: list[Reply] = []
        for sid, address, length in reads:
            s = servos.get(sid)
            if s is None or s.status_return_level < 1:
                break  # silent: the servos after it wait for its reply (the module docstring)
            got = s.read(address, length, t)
            if isinstance(got, Refusal):
                replies.append(self._status(s, _REFUSAL_P2[got]))
            else:
                replies.append(self._status(s, 0, got))
        return replies

    def _fast_reads(
        self,
        servos: Mapping[int, SimServo],
        reads: Iterable[tuple[int, int, int]],
        lengths: tuple[int, ...],
        t: float,
    ) -> list[Reply]:
        """One combined status packet; each servo appends its segment with the running CRC.
        ``lengths`` are the reads' lengths, in order."""
        head = self._fast_heads.get(lengths)
        if head is None:
            if len(self._fast_heads) >= 256:  # keep the memory bounded whatever the host asks
                self._fast_heads.clear()
            header = dxl2.fast_status_header(lengths)
            head = self._fast_heads[lengths] = (header, dxl2.crc16(header))
        header, crc = head
        replies: list[Reply] = []
        append = replies.append
        segment_of = dxl2.fast_segment
        get = servos.get
        new = tuple.__new__  # Reply(...) is new(Reply, (...)) without the named tuple's Python __new__
        for sid, address, length in reads:
            s = get(sid)
            if s is None:
                break  # silent: the servos after it cannot append to a segment that never came
            d = s._derived or s._derive()
            if d.status_return_level < 1:
                break
            data = s.read(address, length, t)
            error = s.status_error()
            if isinstance(data, Refusal):
                error |= _REFUSAL_P2[data]
                data = bytes(length)
            segment, crc = segment_of(crc, error, sid, data)
            if replies:
                append(new(Reply, (sid, segment, 0.0)))
            else:
                append(new(Reply, (sid, header + segment, d.return_delay)))
        return replies


# -- Dynamixel Protocol 1.0 -----------------------------------------------------------------------

I1 = dxl1.Instruction
_REFUSAL_P1 = {
    Refusal.ACCESS: AX_RANGE,
    Refusal.RANGE: AX_RANGE,
    Refusal.LENGTH: AX_RANGE,
    Refusal.LIMIT: AX_ANGLE,
    Refusal.FAIL: AX_RANGE,
}


class Dxl1Device:
    """Dynamixel Protocol 1.0 front end (servo-protocols.md §2): a broadcast is never answered.

    The real AX-12A has no BULK_READ (an MX-series feature); the simulator answers it as an MX
    servo would, so Protocol 1.0 bulk-read code can be tested.
    """

    protocol = "dxl1"

    def parser(self) -> Parser:
        return dxl1.InstructionParser()

    def _status(
        self, s: SimServo, error: int, params: bytes = b"", delay: float | None = None, sid: int | None = None
    ) -> Reply:
        err = (error | s.status_error()) & 0x7F
        sid = s.id if sid is None else sid
        return Reply(sid, dxl1.encode_status(sid, err, params), s.return_delay if delay is None else delay)

    def handle(self, bus: SimBus, packet: InstructionPacket | CorruptPacket, t: float) -> list[Reply]:
        if isinstance(packet, CorruptPacket):
            answering = (s for s in _addressed(bus, packet.id, t, -1) if s.status_return_level == 2)
            return [self._status(s, AX_CHECKSUM) for s in _up_to(answering, t)]
        inst, pid, params = packet.instruction, packet.id, packet.params
        broadcast = pid == dxl1.BROADCAST_ID
        if inst == I1.SYNC_WRITE:
            if broadcast:
                try:
                    address, _, items = dxl1.parse_sync_write(params)
                except ProtocolError:
                    return []
                servos = _by_id(bus, t)
                for sid, data in items:
                    if sid in servos:
                        servos[sid].write(address, data, t)
            return []
        if inst == I1.BULK_READ:
            return self._bulk_read(bus, params, t) if broadcast else []
        replies = []
        addressed = _addressed(bus, pid, t, dxl1.BROADCAST_ID)
        for s in _up_to(addressed, t) if inst == I1.PING else addressed:
            level, sid = s.status_return_level, s.id
            error, data, after = self._unicast(s, inst, params, t)
            if not broadcast and (inst == I1.PING or level == 2 or (level == 1 and inst == I1.READ)):
                replies.append(self._status(s, error, data, sid=sid))
            if after is not None:
                after()
        return replies

    def _unicast(self, s: SimServo, inst: int, params: bytes, t: float) -> tuple[int, bytes, _Later | None]:
        try:
            if inst == I1.PING:  # handle() brought the servo up to t (_up_to)
                return 0, b"", None
            if inst == I1.READ:
                address, length = dxl1.parse_read(params)
                data = s.read(address, length, t)
                return (_REFUSAL_P1[data], b"", None) if isinstance(data, Refusal) else (0, data, None)
            if inst == I1.WRITE:
                address, data = dxl1.parse_write(params)
                refusal = s.write(address, data, t)
                return (_REFUSAL_P1[refusal] if refusal else 0), b"", None
            if inst == I1.REG_WRITE:
                address, data = dxl1.parse_write(params)
                s.advance(t)
                checked = s.check_write(address, data)
                if isinstance(checked, Refusal):
                    return _REFUSAL_P1[checked], b"", None
                s.registered = (address, data)
                s.apply({})
                return 0, b"", None
            if inst == I1.ACTION:
                if s.registered is None:
                    return AX_INSTRUCTION, b"", None
                address, data = s.registered
                s.registered = None
                refusal = s.write(address, data, t)
                return (_REFUSAL_P1[refusal] if refusal else 0), b"", None
            if inst == I1.FACTORY_RESET:
                return 0, b"", _Later(lambda when: s.factory_reset(0xFF, when), t)
        except ProtocolError:
            return AX_RANGE, b"", None
        return AX_INSTRUCTION, b"", None

    def _bulk_read(self, bus: SimBus, params: bytes, t: float) -> list[Reply]:
        try:
            reads = _first_places(dxl1.parse_bulk_read(params))
        except ProtocolError:
            return []
        servos = _by_id(bus, t)
        replies: list[Reply] = []
        for sid, address, length in reads:
            s = servos.get(sid)
            if s is None:
                break  # servo k sends when servo k-1's reply ends (e-manual): a silent one ends the chain
            data = s.read(address, length, t)
            delay = s.return_delay if not replies else 0.0  # each starts when the previous ends (§1.7)
            if isinstance(data, Refusal):
                replies.append(self._status(s, _REFUSAL_P1[data], b"", delay))
            else:
                replies.append(self._status(s, 0, data, delay))
        return replies


# -- Feetech SCS/STS ----------------------------------------------------------------------------

IF = feetech.Instruction
_NO_GROUP_REPLIES = ("scs",)
"""Feetech series that answer neither SYNC_READ nor a broadcast PING (SCS, "protocol 1" in
LeRobot, which refuses both for them: servo-protocols.md §4.2). They stay silent, as a servo
does for an instruction it lacks; a unicast PING and READ still work."""


class FeetechDevice:
    """Feetech SCS/STS front end (servo-protocols.md §4): a packet with a bad checksum is ignored,
    a broadcast PING is answered by every STS servo in ID order, other broadcasts are not
    answered. Response level 0 answers only PING and READ. SCS servos answer no SYNC_READ and no
    broadcast PING (:data:`_NO_GROUP_REPLIES`).

    In a SYNC_READ each listed servo answers after the previous reply; whether the servos after a
    silent one still answer (as here) or wait for it, as Dynamixel servos do, is unverified: no
    source says."""

    protocol = "feetech"

    def parser(self) -> Parser:
        return feetech.InstructionParser()

    def _status(self, s: SimServo, params: bytes = b"", sid: int | None = None) -> Reply:
        sid = s.id if sid is None else sid
        return Reply(sid, feetech.encode_status(sid, s.status_error(), params), s.return_delay)

    def _read(self, s: SimServo, address: int, length: int, t: float) -> bytes:
        data = s.read(address, length, t) if address + length <= len(s.mem) else Refusal.ACCESS
        if isinstance(data, Refusal):  # Feetech answers every read; unknown bytes read as 0
            s.advance(t)
            s.refresh()
            return bytes(s.mem[a] if a < len(s.mem) else 0 for a in range(address, address + length))
        return data

    def handle(self, bus: SimBus, packet: InstructionPacket | CorruptPacket, t: float) -> list[Reply]:
        if isinstance(packet, CorruptPacket):
            return []
        inst, pid, params = packet.instruction, packet.id, packet.params
        broadcast = pid == feetech.BROADCAST_ID
        try:
            if inst == IF.SYNC_WRITE:
                if broadcast:
                    address, _, items = feetech.parse_sync_write(params)
                    servos = _by_id(bus, t)
                    for sid, data in items:
                        if sid in servos:
                            servos[sid].write(address, data, t)
                return []
            if inst == IF.SYNC_READ:
                if not broadcast:
                    return []
                address, length, ids = feetech.parse_sync_read(params)
                servos = _by_id(bus, t)
                return [
                    self._status(s, self._read(s, address, length, t))
                    for s in map(servos.get, dict.fromkeys(ids))  # an ID listed twice answers once
                    if s is not None and s.model.protocol not in _NO_GROUP_REPLIES
                ]
            targets = sorted(_addressed(bus, pid, t, feetech.BROADCAST_ID), key=lambda s: s.id)
            if inst == IF.PING:
                if broadcast:
                    targets = [s for s in targets if s.model.protocol not in _NO_GROUP_REPLIES]
                return [self._status(s) for s in _up_to(targets, t)]
            replies = []
            for s in targets:
                level, sid = s.status_return_level, s.id
                answer = self._unicast(s, inst, params, t)
                if answer is None:
                    continue
                if not broadcast and (inst == IF.READ or level >= 1):
                    replies.append(self._status(s, answer, sid))
            return replies
        except ProtocolError:
            return []

    def _unicast(self, s: SimServo, inst: int, params: bytes, t: float) -> bytes | None:
        """Run one instruction; the reply params, or None for an instruction it ignores."""
        if inst == IF.READ:
            address, length = feetech.parse_read(params)
            return self._read(s, address, length, t)
        if inst == IF.WRITE:
            address, data = feetech.parse_write(params)
            s.write(address, data, t)
            return b""
        if inst == IF.REG_WRITE:
            address, data = feetech.parse_write(params)
            s.advance(t)
            s.registered = (address, data)
            s.apply({})
            return b""
        if inst == IF.ACTION:
            if s.registered is not None:
                address, data = s.registered
                s.registered = None
                s.write(address, data, t)
            return b""
        return None


def device_for(servos: Sequence[SimServo]) -> Device:
    """The wire protocol the servos speak; servos that speak different ones cannot share a bus."""
    families = {"dxl2": "dxl2", "dxl1": "dxl1", "sts": "feetech", "scs": "feetech"}
    found = {families[s.model.protocol] for s in servos}
    if len(found) > 1:
        from smhw.sim.bus import SimBusError

        detail = ", ".join(f"{s.model.name} ({s.model.protocol})" for s in servos)
        raise SimBusError(
            f"servos on one bus must speak one protocol; got {detail}. "
            "Dynamixel 2.0, Dynamixel 1.0 and Feetech need separate buses."
        )
    (family,) = found
    if family == "dxl2":
        return Dxl2Device()
    if family == "dxl1":
        return Dxl1Device()
    return FeetechDevice()
