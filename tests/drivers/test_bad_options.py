"""Keyword options of open_bus and the driver constructors get the URL options' checks and errors."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from smhw.drivers import BusUrlError, open_bus
from smhw.drivers.dynamixel import DynamixelBus
from smhw.sim import sim_bus

SIM = "sim://?servo=1:xl430-w250"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"latency_ms": -50}, r"option latency_ms: -50.0 is outside 0..1000 \(adapter latency"),
        ({"latency_ms": math.nan}, r"option latency_ms: nan is outside 0..1000"),
        ({"retries": 2.5}, r"option retries: 2.5 is not an integer \(extra tries"),
        ({"retries": -1}, r"option retries: -1 is outside 0..20"),
        ({"retries": True}, r"option retries: True is not an integer"),
        ({"protocol": 3}, r"option protocol: 3 is outside 1..2"),
        ({"fast_sync_read": "yes"}, r"option fast_sync_read: 'yes' is not one of auto, on, off"),
        ({"seed": -1}, r"option seed: -1 is outside 0..9223372036854775807 \(seed"),
        ({"faults": 3}, r"option faults: 3 is not text"),
    ],
)
def test_a_keyword_is_checked_like_the_same_url_option(options: dict[str, object], message: str) -> None:
    with pytest.raises(BusUrlError, match=rf"^open_bus\({re.escape(repr(SIM))}\): {message}"):
        open_bus(SIM, **options)
    key = next(iter(options))
    if key in ("seed", "faults"):
        return
    with pytest.raises(BusUrlError, match=rf"^open_bus\(<simulated bus>\): {message}"):
        open_bus(sim_bus({1: "xl430-w250"}), **options)
    if key in ("retries", "latency_ms"):  # the constructor's own keywords, same rule
        with pytest.raises(BusUrlError, match=rf"^DynamixelBus: {message}"):
            DynamixelBus(sim_bus({1: "xl430-w250"}).transport(), **options)  # type: ignore[arg-type]


def test_the_url_seed_range_ends_at_the_largest_seed() -> None:
    with pytest.raises(BusUrlError, match=r"option seed: -1 is outside 0..9223372036854775807 "):
        open_bus(SIM + "&seed=-1")
    open_bus(SIM + f"&seed={2**63 - 1}&faults=drop:0.5").read(1, "id")  # the largest seed is a seed
    with pytest.raises(BusUrlError, match=r"option seed: 9223372036854775808 is outside"):
        open_bus(SIM + f"&seed={2**63}")


def test_numpy_numbers_are_keywords_like_any_other() -> None:
    bus = open_bus(SIM, retries=np.int64(1), latency_ms=np.float32(2.0), seed=np.int64(2))
    assert bus.retries == 1 and type(bus.retries) is int
    assert bus.port.latency_ms == 2.0
    assert open_bus(SIM, latency_ms="4").port.latency_ms == 4.0  # text, as in a URL
    assert bus.read(1, "id") == 1
