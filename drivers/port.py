"""The PortHandler the drivers hand to the vendor SDKs: :class:`smhw.transport.SdkPort` plus a
read-ahead buffer and smhw's deadline rule.

Why a subclass: the SDKs read a reply in small pieces (``readPort(11)``, then the rest), one
wake-up each. A driver that knows how many bytes a whole group reply takes calls :meth:`fill`
once; the SDK's later ``readPort`` calls are then served from memory. The deadline rule replaces
the SDKs' fixed +34 ms (defects D8, F4) with one sized from the baud rate, the packet length, the
longest return delay a servo may be configured with, and the adapter's latency.
"""

from __future__ import annotations

from smhw.transport import SdkPort, Transport

MAX_RETURN_DELAY_S = 254 * 2e-6
"""The longest Return Delay Time a Dynamixel or Feetech servo can be set to (254 x 2 µs)."""

SCHEDULING_MARGIN_MS = 2.0
"""Slack for the host OS (and the simulator process) being late to wake up."""


class DriverPort(SdkPort):
    """A PortHandler over a Transport with read-ahead and per-reply return-delay allowance.

    ``latency_ms`` is the adapter's latency (an FTDI chip's latency timer); a deadline is
    ``bytes x byte time + replies x 508 µs + 2 x latency + 2 ms`` after the request.
    """

    def __init__(self, transport: Transport, latency_ms: float) -> None:
        super().__init__(transport, latency_ms=latency_ms)
        self._ahead = bytearray()
        self._taps: list[bytearray] = []
        self._arrived = 0  # bytes received from the transport so far
        self._tx_end = 0.0  # ms on the transport clock when the bytes written so far leave the wire

    # -- smhw's own calls ------------------------------------------------------------------------
    def expect(self, nbytes: int, replies: int = 1, extra_ms: float = 0.0) -> None:
        """Start the deadline for ``replies`` status packets totalling ``nbytes`` bytes.

        Replies cannot start before our own request has left the wire, so the clock starts when
        the bytes written so far are sent (at 9600 bps a 44-byte SYNC_WRITE alone takes 46 ms).
        """
        now = self.getCurrentTime()
        self.setPacketTimeoutMillis(
            max(0.0, self._tx_end - now)
            + self.tx_time_per_byte * nbytes
            + replies * MAX_RETURN_DELAY_S * 1000.0
            + 2.0 * self.latency_ms
            + SCHEDULING_MARGIN_MS
            + extra_ms
        )

    @property
    def deadline(self) -> float:
        """The current deadline on the transport clock (seconds)."""
        return self._deadline

    def expired(self) -> bool:
        return self.transport.now() >= self._deadline

    def fill(self, nbytes: int) -> int:
        """Block (once) until ``nbytes`` are buffered or the deadline passes; returns the count."""
        missing = nbytes - len(self._ahead)
        if missing > 0:
            self._ahead += self._received(self.transport.read(missing, self._deadline))
        return len(self._ahead)

    def tap(self) -> None:
        """Keep a copy of every byte received from now on (for :meth:`untap`). Taps nest: a
        group read that keeps its bytes inside a ping that keeps its own."""
        self._taps.append(bytearray())

    def untap(self) -> bytes:
        """The bytes received since the latest :meth:`tap`; stops keeping them."""
        return bytes(self._taps.pop()) if self._taps else b""

    @property
    def consumed(self) -> int:
        """How many received bytes have been taken from the port so far (by the SDKs' reads, or
        :meth:`consume`/:meth:`drain`; :meth:`unread` gives bytes back): the difference over a
        packet read is the bytes it took, the ones its framing skipped included."""
        return self._arrived - len(self._ahead)

    def _received(self, data: bytes) -> bytes:
        self._arrived += len(data)
        for kept in self._taps:
            kept.extend(data)
        return data

    def send(self, packet: bytes) -> None:
        """Send a whole packet as the SDKs' ``txPacket`` does: stale input is dropped first, so
        a late reply to an earlier transaction cannot be taken for this one's."""
        self.clearPort()
        self.writePort(packet)

    def buffered(self) -> bytes:
        """The bytes read ahead so far, left in the buffer."""
        return bytes(self._ahead)

    def consume(self, nbytes: int) -> None:
        """Drop the first ``nbytes`` buffered bytes (a reply train the driver has filed)."""
        del self._ahead[:nbytes]

    def unread(self, data: bytes | list[int]) -> None:
        """Put bytes back in front of the buffer (to re-frame them after a damaged packet)."""
        self._ahead[:0] = bytes(data)

    def drain(self) -> bytes:
        """Everything buffered, emptying the buffer (for parsers that work on raw bytes)."""
        data = bytes(self._ahead)
        self._ahead.clear()
        return data

    # -- the PortHandler surface the SDKs call ---------------------------------------------------
    def writePort(self, packet: list[int] | bytes) -> int:
        n = super().writePort(packet)
        self._tx_end = max(self.getCurrentTime(), self._tx_end) + n * self.tx_time_per_byte
        return n

    def clearPort(self) -> None:
        self._ahead.clear()
        self.transport.reset_input()

    def readPort(self, length: int) -> bytes:
        ahead = self._ahead
        if ahead:
            if len(ahead) >= length:
                data = bytes(ahead[:length])
                del ahead[:length]
                return data
            data = bytes(ahead)
            ahead.clear()
            return data + self._received(self.transport.read(length - len(data), self._deadline))
        return self._received(self.transport.read(max(0, int(length)), self._deadline))

    # setPacketTimeoutMillis and isPacketTimeout are SdkPort's: the deadline in transport seconds.

    def setPacketTimeout(self, packet_length: int) -> None:
        # The SDKs call this for one reply of ``packet_length`` bytes (their group reads are
        # re-timed by the drivers with :meth:`expect`).
        self.expect(int(packet_length), 1)
