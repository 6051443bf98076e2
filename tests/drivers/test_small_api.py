"""Small API points: ServoBus.speaks takes a model or its name; a sim URL names itself in errors."""

from __future__ import annotations

from smhw.drivers import open_bus
from smhw.servos import get_model


def test_speaks_a_model_or_its_name() -> None:
    with open_bus("sim://?servo=1:sts3215&baud=1000000") as bus:
        assert bus.speaks("sts3215") and bus.speaks(get_model("sts3215"))
        assert not bus.speaks("xl430-w250")
    with open_bus("sim://?servo=1:xl430-w250&baud=1000000") as bus:
        assert bus.speaks("xl430-w250") and not bus.speaks("ax-12a") and not bus.speaks("sts3215")


def test_a_sim_url_with_an_unknown_model_names_the_url() -> None:
    import pytest

    from smhw.drivers.errors import BusUrlError

    with pytest.raises(
        BusUrlError, match=r"bus URL 'sim://\?servo=1:xl430': servo: unknown servo model 'xl430'"
    ):
        open_bus("sim://?servo=1:xl430")
