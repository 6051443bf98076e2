"""Slow registers (voltage, temperature, torque) spread over the cycles in chunks that fit the
period: each servo once every ``slow_every`` cycles, no cycle carrying a whole bus's slow read."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from smhw.runtime import Puppet, Session, load_puppet
from smhw.runtime.session import _slow_slots

from .conftest import ARM, SIGNER, sims_for

GROUPS = [("present_input_voltage", "present_temperature"), ("torque_enable",)]


@pytest.mark.parametrize(("size", "n_ids"), [(1, 4), (3, 11), (11, 11), (5, 1)])
def test_every_servo_in_exactly_one_chunk_per_group(size: int, n_ids: int) -> None:
    ids = list(range(1, n_ids + 1))
    slots = _slow_slots(GROUPS, ids, size)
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
