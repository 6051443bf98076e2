"""Fault injection: lost, damaged, truncated and noisy replies, unplugged servos.

Shows the retries, the partial results of group reads, the error messages, and that every
operation ends within its deadlines (virtual time here; the pty suite shows it in real time).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import pytest

from smhw.drivers import BusError, CorruptReplyError, NoReplyError, ServoBus, open_bus
from smhw.sim import SimBus, sim_bus

SIX = range(1, 7)
MakeBus = Callable[..., tuple[SimBus, ServoBus]]


@pytest.fixture
def normal(make: MakeBus) -> tuple[SimBus, ServoBus]:
    """Six XL430 with FAST_SYNC_READ off (one status packet per servo)."""
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"), fast_sync_read="off")
    bus.broadcast_ping(SIX)
    return sim, bus


@pytest.mark.parametrize("kind", ["drop", "corrupt", "truncate", "noise"])
def test_one_bad_reply_is_retried(normal: tuple[SimBus, ServoBus], kind: str) -> None:
    sim, bus = normal
    sim.faults.once(kind, 3)
    got = bus.sync_read("present_position", SIX)
    assert got.ok and sorted(got) == list(SIX)
    h = bus.health()[3]
    if kind == "noise":  # junk before a reply: the SDK's framing skips it, no retry needed
        assert h.retries == 0
    else:
        assert h.retries == 1 and (h.timeouts + h.crc_errors) == 1
        assert h.last_error is not None and "SYNC_READ present_position" in h.last_error
    assert all(bus.health()[i].retries == 0 for i in SIX if i != 3)


def test_single_read_retries_then_succeeds(normal: tuple[SimBus, ServoBus]) -> None:
    sim, bus = normal
    sim.faults.once("drop", 2)
    sim.faults.once("drop", 2)
    assert bus.read(2, "present_temperature") == 25
    assert bus.health()[2].timeouts == 2 and bus.health()[2].retries == 2


def test_silent_servo_fails_alone_with_a_clear_error(make: MakeBus) -> None:
    _sim, bus = make(dict.fromkeys(SIX, "xl430-w250"), faults="drop@3:1.0", fast_sync_read="off", retries=2)
    for i in SIX:
        if i != 3:
            bus.ping(i)
    bus._models[3] = bus._models[1]  # configured as known (as the runtime does from its config)
    got = bus.sync_read("present_position", SIX)
    assert sorted(got) == [1, 2, 4, 5, 6]
    err = got.failures[3]
    assert isinstance(err, NoReplyError)
    assert str(err).startswith("servo 3, register present_position (SYNC_READ): no reply after 3 tries")
    with pytest.raises(NoReplyError, match="servo 3"):
        got[3]
    with pytest.raises(
        NoReplyError, match=r"servo 3, register goal_position \(READ\): no reply after 3 tries"
    ):
        bus.read(3, "goal_position")
    h = bus.health()[3]
    assert not h.ok and h.consecutive_failures == 6 and h.timeouts == 6


def test_damaged_servo_fails_alone(make: MakeBus) -> None:
    """Servo 5's replies are always cut short; the framing recovers for servo 6 every time."""
    _sim, bus = make(dict.fromkeys(SIX, "xl430-w250"), faults="truncate@5:1.0", fast_sync_read="off")
    for i in SIX:
        if i != 5:
            bus.ping(i)
    bus._models[5] = bus._models[1]
    got = bus.sync_read("present_position", SIX)
    assert sorted(got) == [1, 2, 3, 4, 6]
    err = got.failures[5]
    # every stub is a damaged reply, even one cut to a byte or two that frames as nothing
    assert isinstance(err, CorruptReplyError) and "after 3 tries" in str(err)
    h = bus.health()[5]
    assert (h.crc_errors, h.timeouts) == (3, 0)
    assert all(bus.health()[i].retries == 0 for i in (1, 2, 3, 4, 6))


def test_unplugged_mid_transaction(make: MakeBus) -> None:
    """Servo 4's reply is cut off part-way (the plug came out), and it stays gone."""
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"), fast_sync_read="off")
    bus.broadcast_ping(SIX)
    sim.faults.once("truncate", 4)
    t0 = bus.transport.now()
    first = bus.sync_read(
        "present_position",
        SIX,
    )
    assert first.ok  # the truncated reply was retried, and servo 4 was still there
    sim.unplug(4)
    got = bus.sync_read("present_position", SIX)
    assert sorted(got) == [1, 2, 3, 5, 6] and isinstance(got.failures[4], NoReplyError)
    spent = bus.transport.now() - t0
    assert spent < 0.1  # three deadlines of a few ms each, not the SDKs' 34 ms per try
    sim.plug(4)
    sim.advance(0.1)  # boot time
    assert bus.sync_read("present_position", SIX).ok


def test_fast_sync_read_keeps_the_segments_before_the_damage(make: MakeBus) -> None:
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"))
    bus.broadcast_ping(SIX)
    sim.faults.once("drop", 4)  # servo 4's segment of the combined reply never comes
    packets = sim.stats.packets
    got = bus.sync_read("present_position", SIX)
    assert got.ok
    # one FAST_SYNC_READ, then one SYNC_READ for servos 4..6 only (1..3 were good)
    assert sim.stats.packets - packets == 2
    # the reply broke at servo 4: its failure (a lost segment); 5 and 6 were only asked again
    health = bus.health()
    assert [health[i].retries for i in SIX] == [0, 0, 0, 1, 0, 0]
    assert [health[i].timeouts + health[i].crc_errors for i in SIX] == [0, 0, 0, 1, 0, 0]
    assert health[4].timeouts == 1
    assert [health[i].reasked for i in SIX] == [0, 0, 0, 0, 1, 1]
    assert bus.bus_health().retried == 1 and bus.bus_health().broken_trains == 1


@pytest.mark.parametrize("first", [1, 6])
def test_a_fast_reply_broken_at_one_servo_blames_that_servo_only(make: MakeBus, first: int) -> None:
    """Servo 1's segment carries the header: losing it loses the whole reply's framing, and the
    retries of every servo are still that one servo's, the bus's one exchange tried again."""
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"))
    bus.broadcast_ping(SIX)
    for _ in range(3):
        sim.faults.once("drop", first)
        assert bus.sync_read("present_position", SIX).ok
    health = bus.health()
    assert [health[i].retries for i in SIX] == [3 if i == first else 0 for i in SIX]
    assert [health[i].timeouts for i in SIX] == [3 if i == first else 0 for i in SIX]
    assert all(health[i].crc_errors == 0 for i in SIX)
    after = [i for i in SIX if i > first]
    assert [health[i].reasked for i in after] == [3] * len(after)
    assert bus.bus_health().retried == 3


def test_a_damaged_segment_is_a_corrupt_reply_of_its_servo(make: MakeBus) -> None:
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"))
    bus.broadcast_ping(SIX)
    for servo in (1, 3):
        sim.faults.once("corrupt", servo)
        assert bus.sync_read("present_position", SIX).ok
    health = bus.health()
    assert [health[i].retries for i in SIX] == [1, 0, 1, 0, 0, 0]
    assert health[1].crc_errors == 1 and health[3].crc_errors == 1
    assert all(health[i].timeouts == 0 for i in SIX)
    assert bus.bus_health().retried == 2


def test_a_fast_reply_cut_short_names_the_servo_it_stopped_at(make: MakeBus) -> None:
    """Real servos check the running CRC of the segments before theirs: a train can end at the
    servo that fell silent. Bytes cut before servo 3's segment: servo 3 had no reply."""
    from smhw.drivers.fastpath import dxl2_fast_break
    from smhw.protocol import dxl2

    train = dxl2.encode_fast_status([(0, i, bytes((i, 0, 0, 0))) for i in SIX])
    seg = 8
    cut = dxl2_fast_break(train[: 8 + 2 * seg], list(SIX), [4] * 6)
    assert (cut.at, cut.kind, sorted(cut.good)) == (2, "timeout", [1, 2])
    torn = dxl2_fast_break(train[: 8 + 2 * seg + 3], list(SIX), [4] * 6)
    assert (torn.at, torn.kind) == (2, "corrupt")
    lost = dxl2_fast_break(train[: 8 + 2 * seg] + train[8 + 3 * seg :], list(SIX), [4] * 6)
    assert (lost.at, lost.kind) == (2, "timeout")
    two_lost = train[: 8 + 2 * seg] + train[8 + 3 * seg : 8 + 4 * seg] + train[8 + 5 * seg :]
    assert dxl2_fast_break(two_lost, list(SIX), [4] * 6).kind == "timeout"  # 3 and 5 lost
    headless = dxl2_fast_break(train[8 + seg :], list(SIX), [4] * 6)
    assert (headless.at, headless.kind, headless.good) == (0, "timeout", {})
    noisy = dxl2_fast_break(b"\x13\x37" + train, list(SIX), [4] * 6)
    assert noisy.at is None and noisy.good[6] == (bytes((6, 0, 0, 0)), 0)
    bad_len = bytearray(train)
    bad_len[5] ^= 1
    assert dxl2_fast_break(bytes(bad_len), list(SIX), [4] * 6).at == 0


def test_sustained_noise_and_losses(make: MakeBus) -> None:
    _sim, bus = make(
        dict.fromkeys(SIX, "xl430-w250"),
        faults="drop:3%,corrupt:2%,truncate:1%,noise:2%",
        seed=7,
        fast_sync_read="off",
    )
    bus.broadcast_ping(SIX)
    bus.torque_on()
    wall = time.monotonic()
    failed = 0
    for k in range(300):
        bus.sync_write("goal_position", {i: 1500 + k for i in SIX})
        failed += len(bus.sync_read("present_position", SIX).failures)
    assert time.monotonic() - wall < 20  # nothing hangs
    retries = sum(h.retries for h in bus.health().values())
    assert retries > 20  # the faults happened ...
    assert failed <= 3  # ... and retries hid almost all of them


def test_port_is_usable_after_a_failure(normal: tuple[SimBus, ServoBus]) -> None:
    sim, bus = normal
    sim.faults.once("noise", 1)
    sim.faults.once("truncate", 2)
    assert bus.sync_read(["present_velocity", "present_position"], SIX).ok
    assert bus.read(6, "id") == 6


@pytest.mark.parametrize(
    ("model", "options", "register"),
    [
        ("xl430-w250", {}, "torque_enable"),
        ("ax-12a", {"protocol": 1}, "torque_enable"),
        ("sts3215", {}, "torque_enable"),
    ],
)
def test_a_late_reply_to_a_retried_ping_is_never_taken_for_the_next_read(
    model: str, options: dict[str, object], register: str
) -> None:
    """A ping's first reply comes so late that the ping is retried; the retry's own reply then
    arrives while the next read waits. Whatever the delay, the read gives the register's value
    (or fails), never the ping reply's bytes (an XL430's model number 1060 read as Torque Enable 36)."""
    wrong = []
    for delay_us in range(0, 40000, 500):
        sim = sim_bus({1: model}, return_delay=0)
        bus = open_bus(sim, retries=1, **options)
        sim.faults.once("late", 1, delay=delay_us * 1e-6)
        try:
            bus.ping(1)
            got = bus.read(1, register)
        except BusError:
            continue
        if got != sim.servo(1).get(register):
            wrong.append((delay_us, got))
    assert wrong == []


def test_noise_before_a_fast_reply_costs_no_retry(make: MakeBus) -> None:
    sim, bus = make(dict.fromkeys(SIX, "xl430-w250"))
    bus.broadcast_ping(SIX)
    sim.faults.once("noise", 1)  # junk on the wire before the header: the reply itself is whole
    got = bus.sync_read("present_position", SIX)
    assert got.ok and all(h.retries == 0 and h.reasked == 0 for h in bus.health().values())
    assert bus.bus_health().retried == 0
