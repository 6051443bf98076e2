"""Which failure a group read's try is charged with: ``timeout`` (no reply) or ``corrupt`` (a
damaged one), as the bytes on the wire show, on Protocol 1.0 (AX-12A's BULK_READ), Feetech
(STS3215's SYNC_READ) and Protocol 2.0 (XL430's plain SYNC_READ).

A reply whose header or ID was damaged does not frame: the SDKs' header search skips its bytes
without a word, and it used to be charged as no reply at all. Here the simulator damages chosen
bytes of chosen servos' replies (a fault plan that says exactly where), so each test knows what
went over the wire.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from smhw.drivers import CorruptReplyError, NoReplyError, ServoBus
from smhw.sim import SimBus
from smhw.sim.faults import FaultPlan, Mangled

MakeBus = Callable[..., tuple[SimBus, ServoBus]]
MODELS = ["ax-12a", "sts3215", "xl430-w250"]
IDS = [1, 2, 3, 4, 5]


class Exactly(FaultPlan):
    """Every reply of the servos in ``edits`` is dropped (None) or has byte ``at`` set to ``value``."""

    def __init__(self, edits: dict[int, tuple[int, int] | None]) -> None:
        super().__init__()
        self.edits = edits

    def __bool__(self) -> bool:
        return True

    def mangle(self, servo_id: int, data: bytes) -> Mangled:
        out = Mangled(data)
        if servo_id not in self.edits:
            return out
        edit = self.edits[servo_id]
        if edit is None:
            out.dropped = True
            out.applied.append("drop")
            return out
        at, value = edit
        damaged = bytearray(data)
        damaged[at] = value
        out.data = bytes(damaged)
        out.applied.append("corrupt")
        return out


def _bus(make: MakeBus, model: str) -> tuple[SimBus, ServoBus]:
    sim, bus = (
        make(dict.fromkeys(IDS, model), fast_sync_read="off")
        if model.startswith("xl")
        else make(dict.fromkeys(IDS, model))
    )
    for servo in IDS:
        bus.ping(servo)
    return sim, bus


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("at", [0, 1], ids=["first header byte", "second header byte"])
def test_a_damaged_header_is_a_corrupt_reply_on_every_try(make: MakeBus, model: str, at: int) -> None:
    """Servo 3's header is damaged on the group read and on both retries (each asks servo 3
    alone): three corrupt replies, not three timeouts, and the error says so."""
    sim, bus = _bus(make, model)
    sim.faults = Exactly({3: (at, 0x7F)})
    got = bus.sync_read("present_position", IDS)
    assert sorted(got) == [1, 2, 4, 5]
    assert isinstance(got.failures[3], CorruptReplyError)
    h = bus.health()[3]
    assert (h.timeouts, h.crc_errors, h.retries) == (0, 3, 2)
    assert h.last_error is not None and h.last_error.startswith("corrupt on SYNC_READ")
    assert all(bus.health()[i].crc_errors + bus.health()[i].timeouts == 0 for i in (1, 2, 4, 5))


@pytest.mark.parametrize("model", MODELS)
def test_a_lost_reply_next_to_a_damaged_header_is_each_its_own(make: MakeBus, model: str) -> None:
    """Servo 2 is unplugged (its replies never come), servo 3's header is damaged: every try
    asks both together, with nothing filed between them, and each is charged with what it did."""
    sim, bus = _bus(make, model)
    sim.faults = Exactly({2: None, 3: (0, 0x00)})
    got = bus.sync_read("present_position", IDS)
    assert sorted(got) == [1, 4, 5]
    assert isinstance(got.failures[2], NoReplyError) and isinstance(got.failures[3], CorruptReplyError)
    h2, h3 = bus.health()[2], bus.health()[3]
    assert (h2.timeouts, h2.crc_errors) == (3, 0)
    assert (h3.timeouts, h3.crc_errors) == (0, 3)


@pytest.mark.parametrize("model", MODELS)
def test_a_damaged_id_naming_another_servo_is_not_charged_to_it(make: MakeBus, model: str) -> None:
    """Servo 2's ID byte reads 4: the packet fails its checksum and names servo 4, whose own
    reply then comes and checks. Servo 4 is read with no failure; servo 2's reply was damaged."""
    sim, bus = _bus(make, model)
    id_at = 2 if model != "xl430-w250" else 4
    sim.faults = Exactly({2: (id_at, 4)})
    got = bus.sync_read("present_position", IDS)
    assert sorted(got) == [1, 3, 4, 5]
    h2, h4 = bus.health()[2], bus.health()[4]
    assert (h2.timeouts, h2.crc_errors) == (0, 3)
    assert (h4.timeouts, h4.crc_errors, h4.retries) == (0, 0, 0)


@pytest.mark.parametrize("model", MODELS)
def test_every_reply_damaged_is_never_counted_as_no_reply(make: MakeBus, model: str) -> None:
    """``corrupt:1`` flips one random byte of every reply (header, ID, length, data or checksum):
    every failed try of every servo is a corrupt reply."""
    sim, bus = _bus(make, model)
    sim.faults = FaultPlan.parse("corrupt:1.0", seed=3)
    for _ in range(10):
        assert not bus.sync_read("present_position", IDS).ok
    health = bus.health()
    assert sum(health[i].crc_errors for i in IDS) == 10 * 3 * len(IDS)
    assert sum(health[i].timeouts for i in IDS) == 0
