"""Two servos at one ID: their replies collide on the wire (smhw.sim.collision)."""

from __future__ import annotations

from smhw.drivers import open_bus
from smhw.protocol import dxl2
from smhw.sim import sim_bus
from smhw.sim.collision import SKEW_BITS, collide


def test_the_wire_is_the_and_of_both_bit_streams() -> None:
    assert collide(b"\x55\xaa", b"\x55\xaa", 0) == b"\x55\xaa"  # in step: indistinguishable
    assert collide(b"\xff", b"\x0f", 0) == b"\x0f"  # a low bit wins
    assert collide(b"\x12\x34", b"", SKEW_BITS) == b"\x12\x34"  # alone on the wire: intact


def test_a_skewed_copy_garbles_the_packet() -> None:
    status = dxl2.encode_status(1, 0, b"\x06\x04\x2e")
    heard = collide(status, status)
    assert heard != status
    assert not [p for p in dxl2.StatusParser().feed(heard) if getattr(p, "reason", None) is None]


def test_two_servos_at_one_id_answer_garbage_and_distinct_ids_stay_clean() -> None:
    sim = sim_bus({1: "xl430-w250", 2: "xl430-w250"}, baudrate=1_000_000)
    bus = open_bus(sim)
    assert bus.count_replies(1) == (1, 0) and bus.count_replies(2) == (1, 0)
    bus.write(2, "id", 1)
    assert bus.count_replies(1) == (0, 1)
    assert bus.count_replies(2) == (0, 0)  # nobody left at ID 2
