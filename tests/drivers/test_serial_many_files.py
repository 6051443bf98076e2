"""A serial port opened by a process that already holds over 1024 files (a GUI, a recorder with
many outputs): its descriptor is beyond select()'s limit, and the driver must work all the same."""

from __future__ import annotations

import contextlib
import os
import resource
import sys
import time
from collections.abc import Iterator

import pytest

from smhw.drivers import NoReplyError, open_bus
from smhw.drivers.serial_transport import SELECT_LIMIT, SerialTransport

from .conftest import Serve

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="Linux: poll() beyond select()'s limit")


@contextlib.contextmanager
def many_files() -> Iterator[None]:
    """Every descriptor below select()'s limit taken, so the next file opened gets a higher one."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard != resource.RLIM_INFINITY and hard < SELECT_LIMIT + 64:
        pytest.skip(f"the hard limit on open files is {hard}")
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, SELECT_LIMIT + 64), hard))
    held: list[int] = []
    try:
        while True:
            fd = os.open(os.devnull, os.O_RDONLY)
            held.append(fd)
            if fd >= SELECT_LIMIT:
                break
        yield
    finally:
        for fd in held:
            os.close(fd)
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))


def test_the_driver_reads_writes_and_times_out_on_a_port_beyond_selects_limit(serve: Serve) -> None:
    pty = serve("--servo", "1=xl430-w250", "--servo", "2=xl430-w250", "--baud", "1000000")
    with many_files(), open_bus(f"dynamixel://{pty}?baud=1000000") as bus:
        transport = bus.transport
        assert isinstance(transport, SerialTransport)
        assert transport._fd >= SELECT_LIMIT  # the case under test
        assert sorted(bus.broadcast_ping(range(4))) == [1, 2]
        bus.torque_on()
        bus.sync_write("goal_position", {1: 2100, 2: 1900})
        time.sleep(0.5)
        got = bus.sync_read("present_position", [1, 2])
        assert not got.failures and abs(got[1] - 2100) < 30 and abs(got[2] - 1900) < 30
        start = time.monotonic()
        with pytest.raises(NoReplyError):
            bus.ping(7)  # nobody there: the wait times out, it neither hangs nor fails
        assert time.monotonic() - start < 2.0
        bus.torque_off()
