"""Slow registers (voltage, temperature, torque) spread over the cycles: each servo once every
``slow_every`` cycles, never a whole group transaction in one cycle."""

from __future__ import annotations

from collections import Counter

import pytest

from smhw.runtime import Puppet, Session
from smhw.runtime.session import _slow_slots

from .conftest import sims_for


@pytest.mark.parametrize(("every", "n_ids"), [(50, 4), (10, 11), (10, 1), (3, 6), (1, 4)])
def test_each_servo_once_per_window(every: int, n_ids: int) -> None:
    groups = [("present_input_voltage", "present_temperature"), ("torque_enable",)]
    ids = list(range(1, n_ids + 1))
    slots = _slow_slots(groups, ids, every)
    reads = Counter((names, sid) for names, chunk in slots for sid in chunk)
    assert set(reads.values()) == {1} and len(reads) == len(groups) * n_ids
    if len(slots) <= every:  # room for every slot within the window
        assert max(len(chunk) for _, chunk in slots) == -(-n_ids // max(1, min(n_ids, every // 2)))


def test_the_session_reads_one_chunk_per_slow_cycle(arm: Puppet) -> None:
    sims, _ = sims_for(arm)
    session = Session(arm, sims)
    try:
        every = session.spec.slow_every
        (slots,) = session._slow.values()
        due = [session._slow_due(k) for k in range(3 * every)]
        per_window = Counter(d for d in due[:every] if d is not None)
        assert sorted(per_window) == list(range(len(slots))) and set(per_window.values()) == {1}
        assert due[:every] == due[every : 2 * every]  # the same schedule every window
    finally:
        session.close()
