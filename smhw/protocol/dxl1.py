"""Dynamixel Protocol 1.0 framing and checksum, shared with Feetech SCS/STS.

Layout (servo-protocols.md §2, §4.1): ``FF FF | ID | LEN | INST or ERR | params | CHK`` with
LEN = params + 2 and CHK = ~(ID + LEN + INST/ERR + params) & 0xFF. No stuffing, 1-byte addresses
and lengths. Feetech's framing is byte for byte the same, so :mod:`smhw.protocol.feetech` reuses
:func:`checksum`, :class:`PacketFramer` and the parsers from here.

Halves: shared (:func:`checksum`, :func:`encode_packet`, :class:`PacketFramer`, parameter
layouts); host side (:func:`encode_instruction`, :class:`StatusParser`); device side
(:class:`InstructionParser`, :func:`encode_status`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntEnum, IntFlag

from smhw.protocol import ProtocolError
from smhw.protocol.packets import CorruptPacket, InstructionPacket, StatusPacket

BROADCAST_ID = 0xFE
MAX_ID = 0xFD
"""Protocol 1.0 IDs run 0..253."""


class Instruction(IntEnum):
    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    SYNC_WRITE = 0x83
    BULK_READ = 0x92


class ErrorBit(IntFlag):
    """Status error byte bits (§2); bit 7 is always 0."""

    INPUT_VOLTAGE = 0x01
    ANGLE_LIMIT = 0x02
    OVERHEATING = 0x04
    RANGE = 0x08
    CHECKSUM = 0x10
    OVERLOAD = 0x20
    INSTRUCTION = 0x40


# -- shared ---------------------------------------------------------------------------------------


def checksum(body: bytes | bytearray) -> int:
    """``~(ID + LEN + INST/ERR + params) & 0xFF``; ``body`` runs from the ID to the last param."""
    return ~sum(body) & 0xFF


def encode_packet(packet_id: int, code: int, params: bytes = b"") -> bytes:
    """``FF FF ID LEN code params CHK``; ``code`` is the instruction or the error byte."""
    if not 0 <= packet_id <= 0xFE:
        raise ProtocolError(f"packet ID must be 0..254, not {packet_id}")
    length = len(params) + 2
    if length > 0xFF:
        raise ProtocolError(f"packet too long: {len(params)} parameter bytes (at most 253)")
    body = bytes((packet_id, length, code & 0xFF)) + bytes(params)
    return b"\xff\xff" + body + bytes((checksum(body),))


@dataclass(frozen=True)
class Frame:
    raw: bytes
    checksum_ok: bool
    end: int = 0

    @property
    def id(self) -> int:
        return self.raw[2]

    @property
    def code(self) -> int:
        return self.raw[4]

    @property
    def params(self) -> bytes:
        return self.raw[5:-1]


class PacketFramer:
    """Incremental framer for ``FF FF ID LEN ...`` packets.

    A run of ``FF`` bytes is treated as preamble (an ID of 0xFF is impossible), junk before a
    header is dropped, and a bad checksum drops only the first header byte so that scanning resumes
    inside the false packet. :meth:`reset` drops a partial packet.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.dropped = 0
        self.position = 0

    @property
    def pending(self) -> int:
        return len(self._buf)

    def reset(self) -> None:
        self.dropped += len(self._buf)
        self._buf.clear()

    def feed(self, data: bytes) -> list[Frame]:
        buf = self._buf
        buf += data
        self.position += len(data)
        frames: list[Frame] = []
        while True:
            start = buf.find(b"\xff\xff")
            if start < 0:
                self._drop(len(buf) - (1 if buf.endswith(b"\xff") else 0))
                break
            self._drop(start)
            if len(buf) < 4:
                break
            if buf[2] == 0xFF or buf[3] < 2:
                self._drop(1)
                continue
            total = buf[3] + 4
            if len(buf) < total:
                break
            raw = bytes(buf[:total])
            ok = checksum(raw[2:-1]) == raw[-1]
            frames.append(Frame(raw, ok, self.position - len(buf) + total))
            if ok:
                del buf[:total]
            else:
                self._drop(1)
        return frames

    def _drop(self, n: int) -> None:
        if n > 0:
            del self._buf[:n]
            self.dropped += n


def read_params(address: int, length: int) -> bytes:
    _byte(address, "address")
    _byte(length, "length")
    return bytes((address, length))


def parse_read(params: bytes) -> tuple[int, int]:
    if len(params) != 2:
        raise ProtocolError(f"READ takes 2 parameter bytes, got {len(params)}")
    return params[0], params[1]


def write_params(address: int, data: bytes) -> bytes:
    _byte(address, "address")
    return bytes((address,)) + bytes(data)


def parse_write(params: bytes) -> tuple[int, bytes]:
    if len(params) < 2:
        raise ProtocolError(f"WRITE takes an address and data, got {len(params)} parameter bytes")
    return params[0], bytes(params[1:])


def sync_write_params(address: int, length: int, items: Iterable[tuple[int, bytes]]) -> bytes:
    out = bytearray(read_params(address, length))
    for servo_id, data in items:
        if len(data) != length:
            raise ProtocolError(f"SYNC_WRITE data for ID {servo_id} is {len(data)} bytes, not {length}")
        out.append(servo_id)
        out += data
    return bytes(out)


def parse_sync_write(params: bytes) -> tuple[int, int, list[tuple[int, bytes]]]:
    if len(params) < 2:
        raise ProtocolError("SYNC_WRITE without address and length")
    address, length = params[0], params[1]
    rest = params[2:]
    step = length + 1
    if length == 0 or not rest or len(rest) % step:
        raise ProtocolError(f"SYNC_WRITE: {len(rest)} bytes after the head is not a multiple of {step}")
    return address, length, [(rest[i], bytes(rest[i + 1 : i + step])) for i in range(0, len(rest), step)]


def bulk_read_params(items: Iterable[tuple[int, int, int]]) -> bytes:
    """Protocol 1.0 BULK_READ from (id, address, length): ``00`` then ``len id addr`` per servo."""
    out = bytearray(b"\x00")
    for servo_id, address, length in items:
        out += bytes((_byte(length, "length"), _byte(servo_id, "ID"), _byte(address, "address")))
    return bytes(out)


def parse_bulk_read(params: bytes) -> list[tuple[int, int, int]]:
    """(id, address, length) triples of a Protocol 1.0 BULK_READ."""
    if len(params) < 4 or (len(params) - 1) % 3:
        raise ProtocolError(f"BULK_READ: {len(params)} parameter bytes is not 1 + 3n")
    return [(params[i + 1], params[i + 2], params[i]) for i in range(1, len(params), 3)]


def _byte(value: int, what: str) -> int:
    if not 0 <= value <= 0xFF:
        raise ProtocolError(f"{what} must be 0..255, not {value}")
    return value


# -- host side ------------------------------------------------------------------------------------


def encode_instruction(packet_id: int, instruction: int, params: bytes = b"") -> bytes:
    return encode_packet(packet_id, instruction, params)


class StatusParser:
    """Host side: bytes from the bus -> status packets (bad checksum -> :class:`CorruptPacket`).

    The framing cannot tell a status from an instruction packet; on a half-duplex bus the host
    only hears servos, so everything framed is taken as a status.
    """

    def __init__(self) -> None:
        self._framer = PacketFramer()

    def reset(self) -> None:
        self._framer.reset()

    @property
    def junk(self) -> int:
        """Bytes so far that belonged to no packet: dropped while looking for a header, held as an
        unfinished one, or a false header's first byte. Two servos answering at once leave this."""
        return self._framer.dropped + self._framer.pending

    @property
    def pending(self) -> int:
        return self._framer.pending

    @property
    def position(self) -> int:
        return self._framer.position

    def feed(self, data: bytes) -> list[StatusPacket | CorruptPacket]:
        return [
            StatusPacket(f.id, f.code, f.params, f.end)
            if f.checksum_ok
            else CorruptPacket(f.id, f.raw, "bad checksum", f.end)
            for f in self._framer.feed(data)
        ]


# -- device side ----------------------------------------------------------------------------------


class InstructionParser:
    """Device side: bytes from the host -> instruction packets (bad checksum -> CorruptPacket)."""

    def __init__(self) -> None:
        self._framer = PacketFramer()

    def reset(self) -> None:
        self._framer.reset()

    @property
    def pending(self) -> int:
        return self._framer.pending

    @property
    def position(self) -> int:
        return self._framer.position

    def feed(self, data: bytes) -> list[InstructionPacket | CorruptPacket]:
        return [
            InstructionPacket(f.id, f.code, f.params, f.end)
            if f.checksum_ok
            else CorruptPacket(f.id, f.raw, "bad checksum", f.end)
            for f in self._framer.feed(data)
        ]


def encode_status(packet_id: int, error: int, params: bytes = b"") -> bytes:
    return encode_packet(packet_id, error, params)
