"""The simulator's shortcuts give the same bytes as the long way round.

The status encoder, the lazy publication of present-state registers and the real-time server's
grouping of back-to-back replies exist for speed; these tests hold them to the plain behaviour.
"""

from __future__ import annotations

import random

import pytest

from smhw.protocol import dxl2
from smhw.servos import get_model
from smhw.sim import SimServo, make_servo, sim_bus
from smhw.sim.devices import StatusEncoder

BT = 10e-6  # one byte at 1 Mbps


@pytest.mark.parametrize("seed", range(5))
def test_status_encoder_equals_encode_status(seed: int) -> None:
    rng = random.Random(seed)
    encode = StatusEncoder()
    specials = [b"", b"\xff\xff\xfd", b"\xff\xfd", b"\xfd\xff\xff\xfd\x00", b"\x00\xff\xff\xfd\xfd"]
    for _ in range(300):
        sid, error = rng.choice([0, 1, 7, 200, 252]), rng.choice([0, 0x80, 0x07, 0xFF])
        params = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 9)))
        if rng.random() < 0.3:
            cut = rng.randrange(len(params) + 1)
            params = params[:cut] + rng.choice(specials) + params[cut:]
        assert encode(sid, error, params) == dxl2.encode_status(sid, error, params), (sid, error, params)


def test_status_encoder_refuses_what_encode_status_refuses() -> None:
    with pytest.raises(Exception, match="packet ID"):
        StatusEncoder()(256, 0, b"")


def moving_servo(model: str) -> SimServo:
    servo = make_servo(get_model(model), 1)
    torque = servo.model.register(servo.model.roles["torque_enable"])
    goal = servo.model.register(servo.model.roles["goal_position"])
    servo.write(torque.address, b"\x01", 0.0)
    servo.write(goal.address, (900).to_bytes(goal.size, "little"), 0.001)
    return servo


@pytest.mark.parametrize("model", ["xl430-w250", "sts3215", "ax-12a"])
def test_a_partial_read_sees_what_a_full_refresh_publishes(model: str) -> None:
    """Reading one present-state register publishes only it, with the value a whole-table refresh
    would give at that moment; registers read later are computed for their own moment."""
    lazy, full = moving_servo(model), moving_servo(model)
    live = [r for r in lazy.model.registers.values() if r.name in lazy._live]
    assert len(live) >= 7
    for k in range(1, 80):
        t = 0.001 + k * 0.0017
        reg = live[k % len(live)]
        got = lazy.read(reg.address, reg.size, t)
        full.advance(t)
        full._fresh.clear()  # recompute every live register, whatever the bookkeeping says
        full.refresh()
        assert got == bytes(full.mem[reg.address : reg.address + reg.size]), (reg.name, t)
    lazy.refresh()
    assert lazy.mem == full.mem


def test_back_to_back_replies_are_passed_on_together() -> None:
    """The real-time server's schedule: a group read's replies go out when the last has arrived."""
    bus = sim_bus(dict.fromkeys(range(1, 7), "xl430-w250"), baudrate=1_000_000, return_delay=0)
    request = dxl2.encode_instruction(
        0xFE, dxl2.Instruction.SYNC_READ, dxl2.sync_read_params(132, 4, range(1, 7))
    )
    bus.transmit(request, 0.0)
    first_end = (20 + 15) * BT
    assert bus.next_delivery() == pytest.approx(first_end)  # reply by reply
    assert bus.next_delivery(hold=1e-3) == pytest.approx((20 + 6 * 15) * BT)  # the whole train
    assert bus.next_delivery(hold=0.3e-3) == pytest.approx(first_end + 2 * 15 * BT)  # as far as the hold
    assert len(bus.take((20 + 6 * 15) * BT)) == 90


def test_replies_with_a_return_delay_are_not_held_back() -> None:
    bus = sim_bus(dict.fromkeys(range(1, 4), "xl430-w250"), baudrate=1_000_000, return_delay=5)
    request = dxl2.encode_instruction(
        0xFE, dxl2.Instruction.SYNC_READ, dxl2.sync_read_params(132, 4, range(1, 4))
    )
    bus.transmit(request, 0.0)
    assert bus.next_delivery(hold=1e-3) == pytest.approx((17 + 15) * BT + 10e-6)  # the first reply alone


@pytest.mark.parametrize("model", ["xl430-w250", "sts3215"])
def test_a_shaft_on_its_profile_lands_in_the_same_place_in_long_or_short_steps(model: str) -> None:
    """A shaft following its position profile is advanced in one step per call (closed form):
    the same positions as with many short calls; heat differs only by how it is sampled."""
    coarse, fine = moving_servo(model), moving_servo(model)
    position = coarse.model.register(coarse.model.roles["present_position"])
    t = 0.001
    for _ in range(12):
        t += 0.04
        coarse.advance(t)
        while fine.t < t - 1e-12:
            fine.advance(min(t, fine.t + 0.0003))
        for s in (coarse, fine):
            s.refresh()
        assert coarse.actual == pytest.approx(fine.actual, abs=1e-6)
        assert coarse.shaft_velocity == pytest.approx(fine.shaft_velocity, abs=1e-6)
        assert (
            coarse.mem[position.address : position.address + position.size]
            == (fine.mem[position.address : position.address + position.size])
        )
        assert coarse.temperature == pytest.approx(fine.temperature, abs=1e-3)
    assert not coarse.follower.active and coarse.present_position == 900  # it arrived


@pytest.mark.parametrize("seed", range(4))
def test_taking_a_reply_train_in_pieces_gives_what_has_arrived(seed: int) -> None:
    """``take(t, limit)`` returns the bytes that have arrived by ``t`` (``arrival_of``'s times),
    at most ``limit`` of them, in order: however the host slices the train of a Fast Sync Read."""
    rng = random.Random(seed)
    bus = sim_bus(dict.fromkeys(range(1, 5), "xl430-w250"), baudrate=1_000_000)
    packet = dxl2.encode_instruction(
        dxl2.BROADCAST_ID, dxl2.Instruction.FAST_SYNC_READ, dxl2.sync_read_params(132, 4, range(1, 5))
    )
    for _ in range(5):
        t0 = bus.clock.now()
        bus.transmit(packet, t0)
        total = 8 + 4 * 8
        arrivals = [bus.arrival_of(n) for n in range(1, total + 1)]
        assert None not in arrivals and bus.arrival_of(total + 1) is None
        times = [when or 0.0 for when in arrivals]
        got, taken, j = b"", 0, -1
        while taken < total:
            j = min(total - 1, max(0, j + rng.choice([0, 0, 1, 2, 9])))  # the same moment again, or later
            t = times[j] + 0.4 * BT  # between two bytes' arrivals: j + 1 bytes are in
            limit = rng.choice([None, 0, 1, 3, 8, 100])
            arrived = j + 1
            piece = bus.take(t, limit)
            want = arrived - taken if limit is None else min(arrived - taken, limit)
            assert len(piece) == want, (t, limit, arrived, taken)
            got += piece
            taken += len(piece)
        assert len(got) == total and got[:4] == b"\xff\xff\xfd\x00"
        assert dxl2.crc16(got[:-2]) == got[-2] | got[-1] << 8
        assert bus.take(t + 1.0) == b""
        bus.clock.advance_to(t + 0.01)  # type: ignore[attr-defined]
