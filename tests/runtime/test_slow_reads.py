"""Slow registers (voltage, temperature, torque) spread over the cycles in chunks that fit the
period: each servo once every ``slow_every`` cycles, no cycle carrying a whole bus's slow read."""

from __future__ import annotations

import itertools
import math
from collections import Counter
from pathlib import Path

import pytest

import smhw.runtime.slowreads as slowreads
from smhw.drivers import BusError
from smhw.model.targets import Target, load_targets
from smhw.runtime import Puppet, Session, load_puppet
from smhw.runtime.slowreads import SlowQueue, slow_slots
from smhw.servos import get_model

from .conftest import ARM, REACH, REPO, SIGNER, play_session, sims_for

GROUPS = [("present_input_voltage", "present_temperature"), ("torque_enable",)]


@pytest.mark.parametrize(("size", "n_ids"), [(1, 4), (3, 11), (11, 11), (5, 1)])
def test_every_servo_in_exactly_one_chunk_per_group(size: int, n_ids: int) -> None:
    ids = list(range(1, n_ids + 1))
    slots = slow_slots(GROUPS, ids, size)
    reads = Counter((names, sid) for names, chunk in slots for sid in chunk)
    assert set(reads.values()) == {1} and len(reads) == len(GROUPS) * n_ids
    assert max(len(chunk) for _, chunk in slots) == min(size, n_ids)


def _schedule(puppet: Puppet, rate: float | None = None) -> tuple[Session, list[int | None]]:
    sims, _ = sims_for(puppet)
    session = Session(puppet, sims, rate=rate)
    due = [session._slow_due(k) for k in range(3 * session.spec.slow_every)]
    session.close()
    return session, due


def test_at_500_hz_one_servo_per_slow_read(arm: Puppet, tmp_path: Path) -> None:
    p = tmp_path / "arm.toml"
    p.write_text(ARM.read_text().replace("slow_every = 5", "slow_every = 50"))
    session, due = _schedule(load_puppet(p), rate=500)
    (slots,) = session._slow.values()
    assert {len(chunk) for _, chunk in slots} == {1}  # 2 ms: a 4-servo slow read would not fit
    every = session.spec.slow_every
    window = Counter(d for d in due[:every] if d is not None)
    assert sorted(window) == list(range(len(slots))) and set(window.values()) == {1}
    assert due[:every] == due[every : 2 * every]  # the same schedule every window


def test_at_100_hz_a_whole_arm_fits_one_read() -> None:
    session, _ = _schedule(load_puppet(SIGNER))
    for link in session.links:
        sizes = {len(chunk) for _, chunk in session._slow[link.name]}
        assert sizes == {len(link.ids)}  # 10 ms leaves room for all of them at once


# -- the slow reads run in the slack after the write ------------------------------------------------


def test_a_queued_read_waits_for_time_left_then_runs_anyway() -> None:
    q = SlowQueue(patience=4)
    q.add(0, k=10)
    q.add(0, k=11)  # already waiting: not queued twice
    assert list(q.due) == [(0, 10)]
    assert q.next(10, left=0.0) == 0  # nothing timed yet: it runs, and is timed
    for took in (0.0004, 0.0009, 0.0003):
        q.cost.add(took)
    q.add(1, k=12)
    assert q.cost.expected() == pytest.approx(0.0004)  # the median
    assert q.next(12, left=0.00035) is None  # 0.35 ms left < 0.4 ms: it waits
    assert q.next(13, left=0.0004) == 1  # enough left
    q.add(0, k=20)
    assert [q.next(k, left=0.0) for k in range(20, 25)] == [None, None, None, None, 0]  # patience 4
    assert q.postponed == 5


def test_a_cycle_whose_read_ran_long_leaves_its_slow_read_to_the_next(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One position reply 1.2 ms late in a cycle with a slow read waiting (500 Hz, virtual clock):
    the 0.3 ms slow read no longer fits before the next deadline, so it runs one cycle later and
    nothing overruns; run when due, as before, it makes that cycle overrun."""
    p = tmp_path / "arm.toml"
    p.write_text(ARM.read_text().replace("slow_every = 5", "slow_every = 50"))
    puppet = load_puppet(p)
    targets = load_targets(REACH, puppet.body)

    def run(at_once: bool) -> tuple[Session, int, list[tuple[int, int]]]:
        if at_once:  # no estimate holds a read back
            monkeypatch.setattr(slowreads.Recent, "expected", lambda self: -math.inf)
        sims, _ = sims_for(puppet)
        session = Session(puppet, sims, rate=500)
        (link,) = session.links
        position = session._names["main"][0]
        inner = link.bus.sync_read
        late: list[int] = []
        slow: list[tuple[int, int]] = []  # (cycle, servo ID) of every slow-register read

        def spy(names: object, ids: list[int]) -> object:
            k = session.ticker.k
            if names != position:
                slow.extend((k, sid) for sid in ids)
            elif not late and k >= 200 and session._slow_queue["main"].due:
                sims["main"].faults.once("late", 1, delay=0.0012)
                late.append(k)
            return inner(names, ids)  # type: ignore[arg-type]

        link.bus.sync_read = spy  # type: ignore[method-assign]
        play_session(session, targets, duration=2.0)
        (k0,) = late
        return session, k0, slow

    session, k0, slow = run(at_once=False)
    assert session.ticker.overruns == 0
    assert [k for k, _ in slow if k0 - 5 <= k <= k0 + 5] == [k0 + 1]  # one cycle later
    assert session._slow_queue["main"].postponed == 1
    every = session.spec.slow_every + session._slow_queue["main"].patience
    for sid in session.links[0].ids:  # every servo's slow registers still read within the bound
        mine = [k for k, s in slow if s == sid]
        assert len(mine) >= 4 and max(b - a for a, b in itertools.pairwise(mine)) <= every

    at_once, k1, slow = run(at_once=True)
    assert k1 == k0 and [k for k, _ in slow if k0 - 5 <= k <= k0 + 5] == [k0]
    assert at_once.ticker.overruns == 1 and at_once.ticker.skipped == 1  # cycle k0 + 1 was lost


# -- the start warns when a cycle's own traffic leaves too little of the period ---------------------


@pytest.mark.parametrize(
    ("rate", "share", "verdict"),
    [
        (100, None, None),
        (300, None, None),
        (500, "95%", "expect overruns"),
        (1000, "190%", "every cycle will overrun"),
    ],
)
def test_the_start_warns_when_the_bus_cannot_keep_up(
    rate: float, share: str | None, verdict: str | None
) -> None:
    # 11 X servos a bus at 1 Mbps: a FAST_SYNC_READ (121 bytes) and a SYNC_WRITE (69) = 1.90 ms a cycle
    puppet = load_puppet(SIGNER)
    sims, _ = sims_for(puppet)
    session = Session(puppet, sims, rate=rate)
    try:
        session.start()
    finally:
        session.close()
    found = [str(f) for f in session.findings if "on the wire" in str(f)]
    if share is None:
        assert found == []
        return
    assert len(found) == len(puppet.buses)
    want = f"11 servos take 1.90 ms on the wire at 1000000 bps, {share} of the {1e3 / rate:.2f} ms"
    assert want in found[0]
    assert str(verdict) in found[0]


def test_the_test_arm_at_500_hz_is_within_the_budget(arm: Puppet) -> None:
    sims, _ = sims_for(arm)
    session = Session(arm, sims, rate=500)  # 4 servos: 0.93 ms of 2 ms
    try:
        session.start()
    finally:
        session.close()
    assert not [f for f in session.findings if "on the wire" in str(f)]


def test_a_failing_slow_read_is_logged_and_the_show_goes_on(
    arm: Puppet, reach: list[Target], caplog: pytest.LogCaptureFixture
) -> None:
    """A slow read that raises (not a port failure) costs nothing else: positions are still read
    every cycle, nothing faults, and the failure is logged with the bus."""
    sims, _ = sims_for(arm)
    session = Session(arm, sims)
    (link,) = session.links
    position = session._names["main"][0]
    inner = link.bus.sync_read
    failed: list[int] = []

    def flaky(names: object, ids: list[int]) -> object:
        if names != position and len(failed) < 3:
            failed.append(session.ticker.k)
            raise BusError("a slow read went wrong")
        return inner(names, ids)  # type: ignore[arg-type]

    link.bus.sync_read = flaky  # type: ignore[method-assign]
    play_session(session, reach, duration=1.0)
    result = session.result(0.0)
    assert len(failed) == 3
    assert result.reason == "finished" and result.faults == ()
    assert all(s.missed_reads == 0 for s in result.servos)
    assert sum("slow read failed: a slow read went wrong" in r.getMessage() for r in caplog.records) == 3


# -- folded into the position read where the bus has a bulk read -----------------------------------


def test_fold_run_is_the_contiguous_run_from_present_position() -> None:
    x = get_model("xl430-w250")
    run = slowreads.fold_run(x, ("present_input_voltage", "present_temperature"), "present_position")
    assert run == (
        "present_position",
        "velocity_trajectory",
        "position_trajectory",
        "present_input_voltage",
        "present_temperature",
    )
    assert slowreads.fold_run(x, ("torque_enable",), "present_position") is None  # before position
    assert slowreads.fold_run(x, ("present_voltage",), "present_position") is None  # not an X register
    sts = get_model("sts3215")
    assert slowreads.fold_run(sts, ("present_voltage", "present_temperature"), "present_position") == (
        "present_position",
        "present_speed",
        "present_load",
        "present_voltage",
        "present_temperature",
    )


def test_voltage_and_temperature_ride_with_the_positions_on_dynamixel(
    arm: Puppet, reach: list[Target]
) -> None:
    """On the X-series arm every voltage + temperature chunk is read in that cycle's position read
    (one FAST_BULK_READ: no second transaction); torque enable, far from Present Position, is still
    read apart; every servo's values still reach the watchdog."""
    sims, _ = sims_for(arm)
    session = Session(arm, sims)
    (link,) = session.links
    assert [run is not None for run in session._fold["main"]] == [
        names == ("present_input_voltage", "present_temperature") for names, _ in session._slow["main"]
    ]
    calls: list[tuple[int, str, object]] = []
    inner_sync, inner_group = link.bus.sync_read, link.bus.group_read

    def sync_spy(names: object, ids: list[int]) -> object:
        calls.append((session.ticker.k, "sync", names))
        return inner_sync(names, ids)  # type: ignore[arg-type]

    def group_spy(requests: dict[int, object]) -> object:
        calls.append((session.ticker.k, "group", requests))
        return inner_group(requests)  # type: ignore[arg-type]

    link.bus.sync_read = sync_spy  # type: ignore[method-assign]
    link.bus.group_read = group_spy  # type: ignore[method-assign]
    seen: dict[int, list[float]] = {}
    try:
        session.start()
        wd = session.watchdog
        assert wd is not None
        inner_judge = wd.temperature

        def judge(i: int, celsius: float) -> object:
            seen.setdefault(i, []).append(celsius)
            return inner_judge(i, celsius)

        wd.temperature = judge  # type: ignore[method-assign]
        session.run(reach, duration=1.0)
    finally:
        session.close()
    groups = [c for c in calls if c[1] == "group"]
    slow_syncs = [c for c in calls if c[1] == "sync" and c[2] != session._names["main"][0]]
    assert groups and slow_syncs and all(names == "torque_enable" for _, _, names in slow_syncs)
    folded = {k for k, _, _ in groups}
    assert len(folded) == len(groups)  # at most one a cycle, in place of that cycle's sync read
    assert not folded & {k for k, kind, n in calls if kind == "sync" and n == "present_position"}
    assert sorted(seen) == list(range(len(arm.servos)))  # every servo's temperature was judged
    assert all(20 <= c <= 80 for values in seen.values() for c in values)


def test_feetech_buses_read_their_slow_registers_apart() -> None:
    puppet = load_puppet(REPO / "configs" / "so101.toml")  # STS3215: no bulk read
    sims, _ = sims_for(puppet)
    session = Session(puppet, sims)
    session.close()
    assert session._slow and all(run is None for runs in session._fold.values() for run in runs)
