"""The packet values every protocol's parsers produce (one definition for all families).

Parameters are always the *logical* bytes: byte stuffing removed (Dynamixel 2.0), checksum and
header stripped. Multi-byte fields inside ``params`` stay in the protocol's byte order; decode them
with :mod:`smhw.protocol.fields` and the servo model's byte order.

The classes have slots: a parser makes one for every packet, and slots make that about a quarter
cheaper.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class InstructionPacket:
    """Host -> servo: ``instruction`` code with its parameters, addressed to ``id``."""

    id: int
    instruction: int
    params: bytes = b""
    end: int = field(default=0, compare=False)
    """Stream offset just past the packet's last byte (bytes fed to the parser so far)."""


@dataclass(frozen=True, slots=True)
class StatusPacket:
    """Servo -> host: the servo's error byte and the returned parameters.

    For a Dynamixel 2.0 fast (combined) reply, ``id`` is the broadcast ID and ``params`` holds the
    per-servo segments unsplit (see :func:`smhw.protocol.dxl2.split_fast_status`).
    """

    id: int
    error: int
    params: bytes = b""
    end: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class CorruptPacket:
    """Bytes framed like a packet whose CRC or checksum does not match.

    ``id`` is the ID byte as received (it may itself be corrupted); a servo uses it to decide
    whether to answer with a checksum/CRC error.
    """

    id: int
    raw: bytes
    reason: str
    end: int = field(default=0, compare=False)
