"""tests/hw/test_runtime_hw.py, the runtime on real servos, run here over ``smhw sim serve``'s
pseudo-terminal through the real drivers: the same test function, with the simulated bus as the
``contract_bus`` (so the hardware test is known to work before anyone plugs servos in)."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from smhw.drivers import ServoBus, open_bus

_spec = importlib.util.spec_from_file_location(
    "smhw_hw_runtime", Path(__file__).parents[1] / "hw" / "test_runtime_hw.py"
)
assert _spec is not None and _spec.loader is not None
_hw = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_hw)
globals().update({name: fn for name, fn in vars(_hw).items() if name.startswith("test_")})

SERVED = {
    "dynamixel": ("dynamixel", ["1=xl430-w250", "2=xl330-m288", "5=xm430-w350"]),
    "feetech": ("feetech", ["1=sts3215", "3=sts3215"]),
}
Contract = tuple[ServoBus, list[int]]


@pytest.fixture(params=sorted(SERVED))
def contract_bus(request: pytest.FixtureRequest, serve: Callable[..., str]) -> Iterator[Contract]:
    driver, servos = SERVED[request.param]
    pty = serve(*(arg for s in servos for arg in ("--servo", s)), "--baud", "1000000")
    bus = open_bus(f"{driver}://{pty}?baud=1000000")
    ids = sorted(i for i, info in bus.broadcast_ping().items() if info.model is not None)
    try:
        yield bus, ids
    finally:
        try:
            bus.torque_off()
        finally:
            bus.close()


@pytest.fixture(params=sorted(SERVED))
def hw_url(request: pytest.FixtureRequest, serve: Callable[..., str]) -> Iterator[tuple[str, list[int]]]:
    driver, servos = SERVED[request.param]
    pty = serve(*(arg for s in servos for arg in ("--servo", s)), "--baud", "1000000")
    url = f"{driver}://{pty}?baud=1000000"
    with open_bus(url) as bus:
        ids = sorted(i for i, info in bus.broadcast_ping().items() if info.model is not None)
    try:
        yield url, ids
    finally:  # as tests/hw/conftest.py's hw_url does
        with open_bus(url) as after:
            after.broadcast_ping()
            after.torque_off(ids)
