"""smhw doctor says whether real-time priority (smhw play --priority) is permitted."""

from __future__ import annotations

import os
import threading

import pytest

from smhw.drivers.doctor import check_port
from smhw.realtime import not_permitted

from ..core.test_realtime import permitted, unprivileged


def test_the_port_check_says_whether_real_time_priority_is_permitted() -> None:
    master, slave = os.openpty()
    try:
        found = [f for f in check_port(os.ttyname(slave)) if f.check == "priority"]
    finally:
        os.close(slave)
        os.close(master)
    assert [f.level for f in found] == ["ok"]  # a note, never a fault
    if permitted():
        assert found[0].message == "real-time priority is permitted (smhw play --priority 50)"
    else:
        assert "not permitted for this user" in found[0].message and "rtprio" in found[0].message


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_not_permitted_is_the_kernels_answer_and_leaves_the_caller_alone() -> None:
    def work() -> str:
        return f"{not_permitted()}|{os.sched_getscheduler(0) == os.SCHED_OTHER}"

    why, untouched = unprivileged(work).split("|")
    assert why.startswith("not permitted for this user: run as root, or give your user a real-time limit")
    assert untouched == "True"
    if permitted():  # and where it is permitted, the probe says so without raising this thread
        assert not_permitted() is None
        assert os.sched_getscheduler(threading.get_native_id()) == os.SCHED_OTHER
