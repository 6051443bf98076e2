"""ServoBus.group_read: different registers from different servos, in one transaction where the
protocol has one (Dynamixel BULK_READ / FAST_BULK_READ), else one SYNC_READ per address range."""

from __future__ import annotations

import pytest

from smhw.drivers import BusError, ServoBus, open_bus
from smhw.sim import SimBus, sim_bus

# X series: Present Position (132, 4) through Present Temperature (146, 1), contiguous
X_RUN = (
    "present_position",
    "velocity_trajectory",
    "position_trajectory",
    "present_input_voltage",
    "present_temperature",
)


def _dxl(fast: str, faults: str | None = None) -> tuple[SimBus, ServoBus]:
    sim = sim_bus({1: "xl430-w250", 2: "xl330-m288", 3: "xl430-w250"}, return_delay=0, faults=faults)
    bus = open_bus(sim, fast_sync_read=fast, retries=1)
    for i in (1, 2, 3):
        bus.ping(i)
    return sim, bus


@pytest.mark.parametrize(("fast", "reply_bytes"), [("on", 8 + 8 + 19 + 8), ("off", 15 + 26 + 15)])
def test_dynamixel_reads_a_mixed_request_in_one_transaction(fast: str, reply_bytes: int) -> None:
    sim, bus = _dxl(fast)
    packets, before = sim.stats.packets, sim.stats.host_bytes + sim.stats.servo_bytes
    got = bus.group_read({1: "present_position", 2: X_RUN, 3: "present_position"})
    assert sim.stats.packets - packets == 1  # one instruction on the wire
    # FAST_BULK_READ / BULK_READ: 10 + 5 per servo of request, then the replies
    assert sim.stats.host_bytes + sim.stats.servo_bytes - before == 10 + 5 * 3 + reply_bytes
    assert not got.failures and sorted(got) == [1, 2, 3]
    for i in (1, 3):
        assert got[i] == {"present_position": sim.servo(i).get("present_position")}
    s2 = sim.servo(2)
    assert got[2] == {name: s2.get(name) for name in X_RUN}
    assert got[2]["present_temperature"] > 0 and got[2]["present_input_voltage"] > 0


def test_a_damaged_fast_bulk_reply_keeps_the_good_segments_and_retries_the_rest() -> None:
    sim, bus = _dxl("on")
    sim.faults.once("corrupt", 3)  # the last segment's bytes are flipped
    got = bus.group_read({1: X_RUN, 2: "present_position", 3: "present_position"})
    assert not got.failures  # servo 3 was asked again on its own
    assert got[3] == {"present_position": sim.servo(3).get("present_position")}
    assert got[1]["present_temperature"] == sim.servo(1).get("present_temperature")
    assert bus.health()[3].retries == 1 and bus.health()[1].retries == 0


def test_a_silent_servo_fails_alone() -> None:
    sim, bus = _dxl("on")
    sim.unplug(2)
    got = bus.group_read({1: "present_position", 2: X_RUN, 3: "present_position"})
    assert sorted(got) == [1, 3] and sorted(got.failures) == [2]
    assert "servo 2" in str(got.failures[2])


def test_protocol_1_bulk_read() -> None:
    sim = sim_bus({1: "ax-12a", 4: "ax-12a"}, return_delay=0)
    bus = open_bus(sim, protocol=1)
    for i in (1, 4):
        bus.ping(i)
    packets = sim.stats.packets
    got = bus.group_read({1: "present_position", 4: ("present_position", "present_speed")})
    assert sim.stats.packets - packets == 1 and bus.BULK_IN_ONE
    assert got[1] == {"present_position": sim.servo(1).get("present_position")}
    assert got[4] == {n: sim.servo(4).get(n) for n in ("present_position", "present_speed")}


def test_feetech_has_no_bulk_read_one_sync_read_per_range() -> None:
    sim = sim_bus({1: "sts3215", 2: "sts3215", 3: "sts3215"}, return_delay=0)
    bus = open_bus(sim)
    for i in (1, 2, 3):
        bus.ping(i)
    run = ("present_position", "present_speed", "present_load", "present_voltage", "present_temperature")
    packets = sim.stats.packets
    got = bus.group_read({1: "present_position", 2: run, 3: "present_position"})
    assert not bus.BULK_IN_ONE and sim.stats.packets - packets == 2
    assert got[1] == {"present_position": sim.servo(1).get("present_position")}
    assert got[2] == {n: sim.servo(2).get(n) for n in run}


def test_bad_requests_name_the_servo() -> None:
    _, bus = _dxl("on")
    with pytest.raises(BusError, match="servo 2: group_read needs at least one register"):
        bus.group_read({1: "present_position", 2: ()})
    with pytest.raises(BusError, match=r"servo 1 .*not contiguous"):
        bus.group_read({1: ("present_position", "present_temperature")})
