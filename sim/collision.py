"""Two servos talking at once: what the host's UART makes of two overlapping replies.

Why: the classic wiring mistake is two servos left at one ID. Both answer every instruction
sent to that ID after their Return Delay Time, on the same half-duplex line, and the host reads
garbage — which is how `smhw doctor` and the drivers' CRC counters recognise it. The line idles
high and either transmitter pulling it low wins, so the wire carries the AND of the two bit
streams (start bit 0, eight data bits LSB first, stop bit 1, idle 1). Two servos never start in
the same microsecond (each firmware takes its own time to turn the bus around), so the second
reply is modelled :data:`SKEW_BITS` bit times after the first. The host's UART then frames what
it sees: a falling edge starts a byte, a low stop bit is a framing error, and Linux hands such a
byte on as 0x00 (no IGNPAR/PARMRK, the serial defaults).
"""

from __future__ import annotations

SKEW_BITS = 3
"""How much later (bit times) the second of two colliding replies starts."""

_BITS = 10


def _bits(data: bytes, offset: int) -> list[int]:
    """The line level, one entry per bit time, of ``data`` sent starting ``offset`` bits late."""
    out = [1] * offset
    for byte in data:
        out.append(0)
        out.extend((byte >> i) & 1 for i in range(8))
        out.append(1)
    return out


def collide(first: bytes, second: bytes, skew_bits: int = SKEW_BITS) -> bytes:
    """The bytes a UART receives when ``second`` starts ``skew_bits`` bit times after ``first``
    on the same wire."""
    a, b = _bits(first, 0), _bits(second, skew_bits)
    n = max(len(a), len(b))
    line = [(a[i] if i < len(a) else 1) & (b[i] if i < len(b) else 1) for i in range(n)]
    out = bytearray()
    i = 0
    while i < n:
        if line[i]:  # idle: wait for a start bit
            i += 1
            continue
        frame = line[i + 1 : i + _BITS]
        frame += [1] * (_BITS - 1 - len(frame))
        value = sum(bit << k for k, bit in enumerate(frame[:8]))
        out.append(value if frame[8] else 0x00)  # a low stop bit: framing error, read as 0
        i += _BITS if frame[8] else _BITS - 1  # after a framing error, resync on the next edge
        while not frame[8] and i < n and not line[i]:
            i += 1
    return bytes(out)
