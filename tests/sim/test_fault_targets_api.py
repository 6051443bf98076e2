"""The Python API follows the rule of the sim config file and ``smhw sim serve``: a fault aimed at
a servo ID the simulated bus does not have is refused (it would silently never fire)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from smhw.cli import main
from smhw.drivers import BusUrlError, open_bus
from smhw.errors import ConfigError
from smhw.servos import get_model
from smhw.sim import FaultPlan, SimBus, make_servo, sim_bus


def test_sim_bus_and_simbus_refuse_a_fault_on_a_missing_servo() -> None:
    with pytest.raises(
        ConfigError, match=r"^faults: 'unplug@7:1s': no servo 7 on the simulated bus; bus 'sim' has IDs 1$"
    ):
        sim_bus({1: "xl430-w250"}, faults="unplug@7:1s")
    servos = [make_servo(get_model("xl430-w250"), 1), make_servo(get_model("xl430-w250"), 2)]
    with pytest.raises(ConfigError, match=r"^faults: 'drop@2\+5:0.1': no servo 5 on the simulated bus; "):
        SimBus(servos, faults=FaultPlan.parse("drop@2+5:0.1"), name="arm")
    bus = SimBus(servos, faults="drop@2:0.1,unplug@1:1s-2s,brownout:3s", name="arm")  # all there: fine
    assert len(bus.faults.faults) == 3


def test_a_sim_url_refuses_it_naming_the_url() -> None:
    url = "sim://?servo=1:xl430-w250&faults=drop@5:0.1"
    with pytest.raises(
        BusUrlError,
        match=rf"^bus URL {re.escape(repr(url))}: faults: 'drop@5:0.1': no servo 5 on the simulated bus",
    ):
        open_bus(url)


def test_once_aims_at_a_servo_the_bus_has_now() -> None:
    bus = sim_bus({1: "xl430-w250", 2: "xl430-w250"}, baudrate=1_000_000)
    missing = r"^once\('drop', 9\): no servo 9 on the bus; bus 'sim' has IDs 1, 2$"
    with pytest.raises(ConfigError, match=missing):
        bus.faults.once("drop", 9)
    assert not bus.faults  # nothing was queued
    with pytest.raises(ConfigError, match=r"once\(\) takes a reply fault"):
        bus.faults.once("unplug", 1)
    driver = open_bus(bus, retries=0)
    driver.write(2, "id", 9)  # torque is off: the servo is 9 now, and a fault may aim at it
    bus.faults.once("drop", 9)
    assert bus.faults


def test_a_sim_config_file_refuses_it_at_its_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "bad.toml"
    config.write_text('baud = 1000000\nfaults = "drop@5:0.1"\n\n[[servo]]\nid = 1\nmodel = "xl430-w250"\n')
    assert main(["sim", "serve", "--config", str(config)]) == 2
    err = capsys.readouterr().err
    where = f"{config}:2: faults: 'drop@5:0.1'"
    assert f"error: {where}: no servo 5 on the simulated bus; bus 'sim' has IDs 1" in err
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(config))}:2: faults: 'drop@5:0.1': no servo 5 "):
        open_bus(f"sim://{config}")
