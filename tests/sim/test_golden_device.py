"""The simulated servos answer the e-manual's example instructions with the e-manual's bytes.

This pins the device side end to end (parser, control-table addresses, byte order, encoder)
to bytes ROBOTIS published, independently of our own encoder.
"""

from __future__ import annotations

from smhw.servos import get_model
from smhw.sim import SimBus, SimServo, make_servo


def h(text: str) -> bytes:
    return bytes.fromhex(text.replace(" ", ""))


def exchange(bus: SimBus, instruction: str, expect: int) -> bytes:
    t = bus.transport()
    t.write(h(instruction))
    return t.read(expect, t.now() + 0.01)


def servo(model: str, sid: int, **kwargs: object) -> SimServo:
    return make_servo(get_model(model), sid, registers={"return_delay_time": 0, "baud_rate": 3}, **kwargs)


def test_sync_read_example() -> None:
    """e-manual Sync Read: ID1 Present Position 166, ID2 2079."""
    bus = SimBus(
        [servo("xm430-w350", 1, position_ticks=166), servo("xm430-w350", 2, position_ticks=2079)],
        baudrate=1_000_000,
    )
    got = exchange(bus, "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA", 30)
    assert got == h("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0") + h(
        "FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"
    )


def test_bulk_read_example() -> None:
    """e-manual Bulk Read: ID1 Present Input Voltage 119 (11.9 V), ID2 Present Temperature 36 °C."""
    one = servo("xm430-w350", 1, voltage=11.9)
    two = servo("xm430-w350", 2, ambient=36.0)
    bus = SimBus([one, two], baudrate=1_000_000)
    got = exchange(bus, "FF FF FD 00 FE 0D 00 92 01 90 00 02 00 02 92 00 01 00 1A 05", 25)
    assert got == h("FF FF FD 00 01 06 00 55 00 77 00 C3 69") + h("FF FF FD 00 02 05 00 55 00 24 8B A9")


def test_fast_sync_read_example() -> None:
    """e-manual Fast Sync Read: IDs 3, 7, 4 at 166, 2079, 1023; segment CRCs 84 08, 16 CA, D1 9E."""
    servos = [
        servo("xl330-m288", 3, position_ticks=166),
        servo("xl330-m288", 7, position_ticks=2079),
        servo("xl330-m288", 4, position_ticks=1023),
    ]
    bus = SimBus(servos, baudrate=1_000_000)
    got = exchange(bus, "FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2", 32)
    assert got == h(
        "FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E"
    )


def test_write_and_clear_examples_get_the_manuals_status() -> None:
    bus = SimBus([servo("xm430-w350", 1)], baudrate=1_000_000)
    ok = h("FF FF FD 00 01 04 00 55 00 A1 0C")
    assert exchange(bus, "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89", 11) == ok  # Goal Position 512
    assert exchange(bus, "FF FF FD 00 01 08 00 10 01 44 58 4C 22 B1 DC", 11) == ok  # clear multi-turn
    # §9: the status for ID 1 reading value 2048
    assert exchange(bus, "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15", 15) == h(
        "ff ff fd 00 01 08 00 55 00 00 08 00 00 1c 38"
    )
