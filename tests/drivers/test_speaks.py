"""ServoBus.speaks takes a model or its name (docs/drivers.md's example passes a name)."""

from __future__ import annotations

from smhw.drivers import open_bus
from smhw.servos import get_model


def test_speaks_a_model_or_its_name() -> None:
    with open_bus("sim://?servo=1:sts3215&baud=1000000") as bus:
        assert bus.speaks("sts3215") and bus.speaks(get_model("sts3215"))
        assert not bus.speaks("xl430-w250")
    with open_bus("sim://?servo=1:xl430-w250&baud=1000000") as bus:
        assert bus.speaks("xl430-w250") and not bus.speaks("ax-12a") and not bus.speaks("sts3215")
