"""Hardware tests run only when SMHW_HW_PORT names a serial port with servos attached.

    SMHW_HW_PORT=/dev/ttyUSB0 [SMHW_HW_DRIVER=dynamixel|feetech] [SMHW_HW_BAUD=1000000] \\
        [SMHW_HW_PROTOCOL=2] .venv/bin/pytest tests/hw
"""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from smhw.drivers import ServoBus, open_bus

Contract = tuple[ServoBus, list[int]]


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if os.environ.get("SMHW_HW_PORT"):
        return
    skip = pytest.mark.skip(reason="set SMHW_HW_PORT to a serial port with servos to run hardware tests")
    for item in items:
        if "tests/hw/" in str(item.fspath).replace(os.sep, "/"):
            item.add_marker(skip)


def _hw_buses() -> Iterator[tuple[str, ServoBus, list[int]]]:
    """Each driver's URL on SMHW_HW_PORT, its open bus and the IDs of servos of known models."""
    port = os.environ["SMHW_HW_PORT"]
    baud = int(os.environ.get("SMHW_HW_BAUD", "1000000"))
    drivers = [os.environ["SMHW_HW_DRIVER"]] if "SMHW_HW_DRIVER" in os.environ else ["dynamixel", "feetech"]
    for driver in drivers:
        url = f"{driver}://{port}?baud={baud}"
        if driver == "dynamixel":
            url += f"&protocol={os.environ.get('SMHW_HW_PROTOCOL', '2')}"
        bus = open_bus(url)
        found = [i for i, info in bus.broadcast_ping().items() if info.model is not None]
        yield url, bus, sorted(found)
    pytest.skip(f"no servo with a known model answers on {port} at {baud} bps ({', '.join(drivers)})")


@pytest.fixture
def contract_bus() -> Iterator[Contract]:
    """The bus on SMHW_HW_PORT and the IDs of the servos of known models on it; torque off after."""
    for _, bus, found in _hw_buses():
        if found:
            try:
                yield bus, found
            finally:
                try:
                    bus.torque_off()
                finally:
                    bus.close()
            return
        bus.close()


@pytest.fixture
def hw_url() -> Iterator[tuple[str, list[int]]]:
    """The URL of SMHW_HW_PORT's servos and their IDs, with the port closed (for a test that
    runs ``smhw play`` on it); torque off on them afterwards, whatever the test did."""
    for url, bus, found in _hw_buses():
        bus.close()
        if found:
            try:
                yield url, found
            finally:  # identified first, so each servo acknowledges (a bare broadcast would not)
                with open_bus(url) as after:
                    after.broadcast_ping()
                    after.torque_off(found)
            return
