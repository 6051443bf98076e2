"""The control cycle's fast path: the SDKs' exact bytes out (smhw.protocol's codecs, as the drivers
send them), healthy reply trains in (smhw.drivers.fastpath), and everything else handed back to
the SDK's framing."""

from __future__ import annotations

import pytest
from dynamixel_sdk import robotis_def as rd
from hypothesis import given, settings
from hypothesis import strategies as st
from scservo_sdk.protocol_packet_handler import protocol_packet_handler

from smhw.drivers import dynamixel, open_bus
from smhw.drivers.bus import ServoBus
from smhw.drivers.dynamixel import DynamixelBus
from smhw.drivers.fastpath import (
    dxl2_fast_train,
    dxl2_instruction,
    dxl2_status_train,
    feetech_status_train,
    field_decoder,
    field_encoder,
    fields_decoder,
)
from smhw.drivers.feetech import FeetechBus
from smhw.drivers.port import DriverPort
from smhw.drivers.sdk_fixes import Protocol2Handler
from smhw.protocol import dxl2
from smhw.protocol.fields import pack_raw, unpack_raw
from smhw.servos import MODELS, get_model
from smhw.sim import sim_bus


class Capture:
    """A transport that keeps what is written and answers nothing."""

    name = "capture"
    baudrate = 1_000_000

    def __init__(self) -> None:
        self.written: list[bytes] = []
        self.t = 0.0

    def set_baudrate(self, baudrate: int) -> None:
        pass

    def now(self) -> float:
        return self.t

    def write(self, data: bytes) -> None:
        self.written.append(bytes(data))

    def read(self, n: int, deadline: float) -> bytes:
        self.t = max(self.t, deadline)
        return b""

    def reset_input(self) -> None:
        pass

    def close(self) -> None:
        pass


def sdk_bytes(send: object) -> bytes:
    capture = Capture()
    port = DriverPort(capture, latency_ms=1.0)
    send(port)  # type: ignore[operator]
    (packet,) = capture.written
    return packet


def driver_bytes(bus: ServoBus, send: object) -> bytes:
    """The first packet ``send(bus)`` puts on ``bus``'s Capture transport."""
    send(bus)  # type: ignore[operator]
    assert isinstance(bus.transport, Capture)
    return bus.transport.written[0]


items_st = st.lists(
    st.tuples(st.integers(0, 252), st.binary(min_size=4, max_size=4)), min_size=1, max_size=20
).map(lambda xs: list({i: d for i, d in xs}.items()))


@settings(max_examples=300, deadline=None)
@given(items=items_st, address=st.integers(0, 700))
def test_dxl2_sync_write_is_the_sdks_packet(items: list[tuple[int, bytes]], address: int) -> None:
    param = [b for servo, data in items for b in (servo, *data)]
    want = sdk_bytes(lambda port: Protocol2Handler().syncWriteTxOnly(port, address, 4, param, len(param)))
    got = driver_bytes(DynamixelBus(Capture()), lambda bus: bus._xfer_sync_write(address, 4, items))
    assert got == want


def test_dxl2_sync_write_stuffs_like_the_fixed_sdk() -> None:
    items = [(1, b"\xff\xff\xfd\x00"), (2, b"\x00\xff\xff\xfd")]
    param = [b for servo, data in items for b in (servo, *data)]
    want = sdk_bytes(lambda port: Protocol2Handler().syncWriteTxOnly(port, 116, 4, param, len(param)))
    got = driver_bytes(DynamixelBus(Capture()), lambda bus: bus._xfer_sync_write(116, 4, items))
    assert got == want
    assert got.count(b"\xff\xff\xfd\xfd") == 2  # both runs stuffed


@settings(max_examples=300, deadline=None)
@given(
    packet_id=st.integers(0, 0xFE),
    instruction=st.integers(0, 0xFF),
    params=st.binary(max_size=40) | st.binary(max_size=8).map(lambda b: b + b"\xff\xff\xfd" + b),
)
def test_dxl2_instruction_is_the_codecs_packet(packet_id: int, instruction: int, params: bytes) -> None:
    # the compiled CRC gives the codec's bytes; a body that needs stuffing is the codec's own
    assert dxl2_instruction(packet_id, instruction, params) == dxl2.encode_instruction(
        packet_id, instruction, params
    )


def test_dxl2_instruction_refuses_what_the_codec_refuses() -> None:
    with pytest.raises(dxl2.ProtocolError, match="too long"):
        dxl2_instruction(0xFE, 0x83, bytes(1100))


@settings(max_examples=200, deadline=None)
@given(items=items_st, address=st.integers(0, 255), length=st.sampled_from([1, 2, 4]))
def test_feetech_packets_are_the_sdks(items: list[tuple[int, bytes]], address: int, length: int) -> None:
    items = [(servo, data[:length]) for servo, data in items]
    ids = [servo for servo, _ in items]
    param = [b for servo, data in items for b in (servo, *data)]
    ph = protocol_packet_handler()
    got = driver_bytes(FeetechBus(Capture()), lambda bus: bus._xfer_sync_write(address, length, items))
    assert got == sdk_bytes(lambda port: ph.syncWriteTxOnly(port, address, length, param, len(param)))
    reader = FeetechBus(Capture())
    for servo in ids:
        reader._models[servo] = get_model("sts3215")
    requests = [(servo, address, length) for servo in ids]
    got = driver_bytes(reader, lambda bus: bus._xfer_group_read(requests, False))
    assert got == sdk_bytes(lambda port: ph.syncReadTx(port, address, length, ids, len(ids)))


def dxl2_train(ids: list[int], values: list[bytes]) -> bytes:
    return b"".join(dxl2.encode_status(i, 0, v) for i, v in zip(ids, values, strict=True))


def test_dxl2_status_train_files_a_healthy_train() -> None:
    ids = [3, 1, 2]
    values = [b"\x01\x02\x03\x04", b"\x05\x06\x07\x08", b"\x09\x0a\x0b\x0c"]
    train = dxl2_train(ids, values)
    assert dxl2_status_train(train, ids, 4) == dict(zip(ids, ((v, 0) for v in values), strict=True))
    with_error = dxl2.encode_status(3, 0x80, values[0]) + train[15:]
    got = dxl2_status_train(with_error, ids, 4)
    assert got is not None and got[3] == (values[0], 0x80)  # status bytes are the caller's to judge


def test_dxl2_status_train_refuses_anything_but_a_healthy_train() -> None:
    ids = [1, 2, 3]
    train = dxl2_train(ids, [bytes((i, 0, 0, 0)) for i in ids])
    for k in range(len(train)):  # any single damaged byte
        damaged = train[:k] + bytes((train[k] ^ 0x01,)) + train[k + 1 :]
        assert dxl2_status_train(damaged, ids, 4) is None, k
    assert dxl2_status_train(train[:-15], ids, 4) is None  # a reply missing
    assert dxl2_status_train(train + b"\x00", ids, 4) is None  # noise after
    assert dxl2_status_train(train, [1, 3, 2], 4) is None  # another order than asked
    stuffed = dxl2.encode_status(1, 0, b"\xff\xff\xfd\x00")  # a stuffed reply is longer
    assert dxl2_status_train(stuffed, [1], 4) is None


def test_feetech_status_train() -> None:
    def status(servo: int, data: bytes, error: int = 0) -> bytes:
        body = bytes((servo, len(data) + 2, error)) + data
        return b"\xff\xff" + body + bytes((~sum(body) & 0xFF,))

    ids = [1, 2]
    train = status(1, b"\x10\x20") + status(2, b"\x30\x40", 0x20)
    assert feetech_status_train(train, ids, 2) == {1: (b"\x10\x20", 0), 2: (b"\x30\x40", 0x20)}
    for k in range(len(train)):
        damaged = train[:k] + bytes((train[k] ^ 0x04,)) + train[k + 1 :]
        assert feetech_status_train(damaged, ids, 2) is None, k
    assert feetech_status_train(train[:-6], ids, 2) is None


@pytest.mark.parametrize("name", sorted(MODELS))
def test_field_codecs_match_the_table_rules(name: str) -> None:
    model = MODELS[name]
    for reg in model.registers.values():
        bits = 8 * reg.size
        if reg.sign == "twos":
            values = [-(1 << (bits - 1)), -1, 0, 1, (1 << (bits - 1)) - 1]
        elif reg.sign == "sign_magnitude":
            assert reg.sign_bit is not None
            values = [-((1 << reg.sign_bit) - 1), -1, 0, 1, (1 << reg.sign_bit) - 1]
        else:
            values = [0, 1, (1 << bits) - 1]
        encode, decode = field_encoder(reg, model.byteorder), field_decoder(reg, model.byteorder)
        for value in values:
            data = pack_raw(reg.to_raw(value), reg.size, model.byteorder)
            assert encode(value) == data, (reg.name, value)
            assert decode(data) == reg.from_raw(unpack_raw(data, model.byteorder)) == value, (reg.name, value)
        # several servos' fields back to back, as a one-register group read's replies come
        batch = fields_decoder(reg, model.byteorder, len(values))
        if batch is not None:
            data = b"".join(pack_raw(reg.to_raw(v), reg.size, model.byteorder) for v in values)
            assert batch(data) == tuple(values), reg.name
        else:  # only fields struct has no code for: sign-magnitude, big-endian, 3 bytes
            big = model.byteorder == "big" and reg.size > 1
            assert reg.sign == "sign_magnitude" or big or reg.size == 3, reg.name


class Scripted(Capture):
    """Answers each SYNC_READ with the next scripted bytes."""

    def __init__(self, answers: list[bytes]) -> None:
        super().__init__()
        self.answers = answers
        self.rx = b""

    def write(self, data: bytes) -> None:
        super().write(data)
        if data[7] == rd.INST_SYNC_READ:
            self.rx += self.answers.pop(0)

    def read(self, n: int, deadline: float) -> bytes:
        out, self.rx = self.rx[:n], self.rx[n:]
        if len(out) < n:
            self.t = max(self.t, deadline)
        return out


def test_a_train_the_fast_path_refuses_is_still_read_by_the_sdk() -> None:
    """A stuffed reply, a damaged one and a late reordered one: the SDK's framing files each."""
    sim = sim_bus({1: "xl430-w250", 2: "xl430-w250"}, return_delay=0)
    bus = open_bus(sim, fast_sync_read="off")
    bus.ping(1)
    bus.ping(2)
    bus.sync_read("present_position", [1, 2])  # plan made on the simulator
    good = dxl2.encode_status(2, 0, (1234).to_bytes(4, "little"))
    stuffed = dxl2.encode_status(1, 0, b"\xff\xff\xfd\x00")  # 0x00FDFFFF: the servo stuffs it
    damaged = bytearray(dxl2.encode_status(1, 0, (99).to_bytes(4, "little")))
    damaged[10] ^= 0xFF
    scripted = Scripted(
        [stuffed + good, good + dxl2.encode_status(1, 0, (7).to_bytes(4, "little")), bytes(damaged) + good]
    )
    bus.port.transport = scripted
    bus.transport = scripted
    bus.retries = 0

    got = bus.sync_read("present_position", [1, 2])
    assert dict(got) == {1: 0x00FDFFFF, 2: 1234}
    got = bus.sync_read("present_position", [1, 2])  # in the other order
    assert dict(got) == {1: 7, 2: 1234}
    got = bus.sync_read("present_position", [1, 2])  # 1 damaged, 2 still good
    assert dict(got) == {2: 1234} and set(got.failures) == {1}
    assert bus.health()[1].crc_errors == 1


def fast_reply(ids: list[int], values: list[bytes], errors: list[int] | None = None) -> bytes:
    errs = errors or [0] * len(ids)
    return dxl2.encode_fast_status([(e, i, v) for e, i, v in zip(errs, ids, values, strict=True)])


def test_dxl2_fast_train() -> None:
    ids = [4, 2, 9]
    values = [b"\x01\x00\x00\x00", b"\x02\x00\x00\x00", b"\x03\x00\x00\x80"]
    reply = fast_reply(ids, values, [0, 0x80, 0])
    assert dxl2_fast_train(reply, ids, 4) == {4: (values[0], 0), 2: (values[1], 0x80), 9: (values[2], 0)}
    for k in range(len(reply)):
        damaged = reply[:k] + bytes((reply[k] ^ 0x10,)) + reply[k + 1 :]
        assert dxl2_fast_train(damaged, ids, 4) is None, k
    assert dxl2_fast_train(reply + b"\x00", ids, 4) is None
    assert dxl2_fast_train(reply, [4, 9, 2], 4) is None
    plain = fast_reply([1], [b"\xff\xff\xfd\x00"])  # fast replies are never stuffed (e-manual)
    assert dxl2_fast_train(plain, [1], 4) == {1: (b"\xff\xff\xfd\x00", 0)}


def test_fast_sync_read_on_the_simulator_uses_the_fast_train(monkeypatch: pytest.MonkeyPatch) -> None:
    filed: list[bool] = []

    def spy(buf: bytes, ids: list[int], length: int) -> object:
        out = dxl2_fast_train(buf, ids, length)
        filed.append(out is not None)
        return out

    monkeypatch.setattr(dynamixel, "dxl2_fast_train", spy)
    sim = sim_bus({i: "xl430-w250" for i in (1, 2, 3)}, return_delay=0)
    with open_bus(sim, fast_sync_read="on") as bus:
        for i in (1, 2, 3):
            bus.ping(i)
            bus.write(i, "homing_offset", 100 * i)
        got = bus.sync_read("present_position", [1, 2, 3])
        want = {i: sim.servo(i).get("present_position") for i in (1, 2, 3)}
        assert dict(got) == want and not got.failures
        assert filed == [True]


@pytest.mark.parametrize(
    ("model", "options", "register"),
    [
        ("xl430-w250", {"fast_sync_read": "off"}, "present_position"),
        ("xl430-w250", {"fast_sync_read": "on"}, "present_position"),
        ("ax-12a", {"protocol": 1}, "present_position"),
        ("sts3215", {}, "present_position"),
    ],
)
def test_group_read_bytes_is_what_the_wire_carries(
    model: str, options: dict[str, object], register: str
) -> None:
    sim = sim_bus({i: model for i in (1, 2, 3)}, return_delay=0)
    bus = open_bus(sim, **options)
    for i in (1, 2, 3):
        bus.ping(i)
    bus.sync_read(register, [1, 2, 3])
    before = sim.stats.host_bytes + sim.stats.servo_bytes
    bus.sync_read(register, [1, 2, 3])
    carried = sim.stats.host_bytes + sim.stats.servo_bytes - before
    size = get_model(model).register(register).size
    assert bus.group_read_bytes([1, 2, 3], size) == carried
    if options.get("fast_sync_read") != "on":
        assert bus.group_read_bytes(3, size) == carried  # a count: the plain group read


@pytest.mark.parametrize(
    ("model", "options"),
    [("xl430-w250", {}), ("ax-12a", {"protocol": 1}), ("sts3215", {})],
)
def test_group_write_bytes_is_what_the_wire_carries(model: str, options: dict[str, object]) -> None:
    sim = sim_bus({i: model for i in (1, 2, 3)}, return_delay=0)
    bus = open_bus(sim, **options)
    for i in (1, 2, 3):
        bus.ping(i)
    goal = get_model(model).register(get_model(model).roles["goal_position"])
    bus.sync_write(goal.name, {1: 500, 2: 501, 3: 502})  # the first also reads the limits it checks
    before = sim.stats.host_bytes + sim.stats.servo_bytes
    bus.sync_write(goal.name, {1: 510, 2: 511, 3: 512})  # no 0xFD-0xFF runs: nothing stuffed
    carried = sim.stats.host_bytes + sim.stats.servo_bytes - before
    assert bus.group_write_bytes(3, goal.size) == carried
