"""Bus URLs, open_bus, the driver registry and plugins found through entry points."""

from __future__ import annotations

import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from smhw.drivers import BusUrlError, DriverNotFoundError, PortError, open_bus, registry
from smhw.drivers.dynamixel import DynamixelBus
from smhw.drivers.feetech import FeetechBus
from smhw.drivers.url import parse_bus_url
from smhw.sim import sim_bus


def test_url_parts() -> None:
    url = parse_bus_url("dynamixel:///dev/ttyUSB0?baud=1000000&protocol=2")
    assert (url.scheme, url.port, url.query) == (
        "dynamixel",
        "/dev/ttyUSB0",
        (("baud", "1000000"), ("protocol", "2")),
    )
    assert parse_bus_url("dynamixel://COM3?baud=57600").port == "COM3"
    assert parse_bus_url("feetech:///dev/serial/by-id/usb-1a86_USB2.0-Ser%21-if00").port.endswith("Ser!-if00")


def test_unknown_option_lists_the_allowed_ones() -> None:
    with pytest.raises(BusUrlError) as err:
        open_bus("dynamixel:///dev/ttyUSB0?baudrate=1000000")
    assert "unknown option 'baudrate'" in str(err.value)
    assert "allowed: baud, fast_sync_read, latency_ms, protocol, retries" in str(err.value)
    with pytest.raises(BusUrlError, match=r"unknown option 'protocol'; allowed: baud, latency_ms, retries"):
        open_bus("feetech:///dev/ttyACM0?protocol=1")


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("dynamixel:///dev/ttyUSB0?protocol=3", r"option protocol: 3 is outside 1..2"),
        ("dynamixel:///dev/ttyUSB0?baud=fast", r"option baud: 'fast' is not an integer"),
        ("dynamixel:///dev/ttyUSB0?fast_sync_read=yes", r"'yes' is not one of auto, on, off"),
        ("dynamixel:///dev/ttyUSB0?baud=57600&baud=9600", r"option 'baud' given twice"),
        ("/dev/ttyUSB0", r"has no scheme"),
        ("dynamixel://", r"names no port"),
        ("canbus:///dev/can0", r"unknown driver 'canbus'; available drivers: dynamixel, feetech"),
        ("sim://?baud=1000000", r"needs servo=ID:MODEL items or a config file"),
        ("sim://?servo=one:xl430-w250", r"'one:xl430-w250' is not ID:MODEL"),
    ],
)
def test_bad_urls(url: str, message: str) -> None:
    with pytest.raises((BusUrlError, DriverNotFoundError), match=message):
        open_bus(url)


def test_missing_port_lists_existing_ports() -> None:
    with pytest.raises(PortError, match=r"serial port /dev/ttyNOPE0 does not exist; ports on this machine: "):
        open_bus("dynamixel:///dev/ttyNOPE0")


def test_sim_url_picks_the_driver_from_the_models() -> None:
    bus = open_bus("sim://?servo=1:xl430-w250&servo=2=xl330-m288&baud=1000000&retries=1")
    assert isinstance(bus, DynamixelBus) and bus.protocol == "dxl2" and bus.retries == 1
    assert bus.ping(2).model_name == "xl330-m288"
    assert bus.sim.servo(2).model.name == "xl330-m288"
    p1 = open_bus("sim://?servo=3:ax-12a&baud=1000000")
    assert isinstance(p1, DynamixelBus) and p1.protocol == "dxl1" and p1.ping(3).model_name == "ax-12a"
    ft = open_bus("sim://?servo=1:sts3215&servo=2:scs0009")
    assert isinstance(ft, FeetechBus) and ft.baudrate == 1_000_000


def test_sim_url_with_a_config_file(tmp_path: Path) -> None:
    config = tmp_path / "bus.toml"
    config.write_text('baud = 1000000\n[[servo]]\nid = 4\nmodel = "xm430-w350"\n')
    bus = open_bus(f"sim://{config}?retries=0")
    assert bus.ping(4).model_name == "xm430-w350" and bus.baudrate == 1_000_000
    with pytest.raises(BusUrlError, match=r"baud belong in the config file"):
        open_bus(f"sim://{config}?baud=57600")
    with pytest.raises(Exception, match=r"nope.toml"):
        open_bus(f"sim://{tmp_path}/nope.toml")


def test_sim_url_rejects_a_driver_that_does_not_speak_it() -> None:
    with pytest.raises(BusUrlError, match="speak dxl2, which driver 'dynamixel' serves, not 'feetech'"):
        open_bus("sim://?servo=1:xl430-w250", driver="feetech")
    with pytest.raises(BusUrlError, match="unknown option 'fast_sync_read'"):
        open_bus("sim://?servo=1:sts3215&fast_sync_read=off")


def test_sim_object_and_plain_transport() -> None:
    sim = sim_bus({1: "xl430-w250"}, baudrate=1_000_000)
    bus = open_bus(sim, retries=0)
    assert isinstance(bus, DynamixelBus) and bus.ping(1).model_name == "xl430-w250"
    other = open_bus(sim.transport(), driver="dynamixel", protocol=2)
    assert other.ping(1).model_number == 1060
    with pytest.raises(BusUrlError, match=r"needs driver=\.\.\."):
        open_bus(sim.transport())
    with pytest.raises(BusUrlError, match="unknown option 'speed'"):
        open_bus(sim.transport(), driver="dynamixel", speed=3)


def test_context_manager_closes_the_transport() -> None:
    sim = sim_bus({1: "xl430-w250"}, baudrate=1_000_000)
    transport = sim.transport()
    with open_bus(transport, driver="dynamixel") as bus:
        bus.ping(1)
    assert transport.closed


# -- the registry --------------------------------------------------------------------------------


@pytest.fixture
def plugin_path(tmp_path: Path) -> Iterator[Path]:
    """A directory on sys.path that looks to importlib.metadata like installed packages."""
    sys.path.insert(0, str(tmp_path))
    registry.driver_entries(refresh=True)
    yield tmp_path
    sys.path.remove(str(tmp_path))
    for name in [m for m in sys.modules if m.startswith("smhw_dummy")]:
        del sys.modules[name]
    registry.driver_entries(refresh=True)


def _install(root: Path, dist: str, entry_points: str, module: str = "", code: str = "") -> None:
    info = root / f"{dist}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[smhw.drivers]\n{entry_points}\n")
    if module:
        (root / f"{module}.py").write_text(textwrap.dedent(code))


DUMMY = """
    from smhw.drivers.dynamixel import DynamixelBus

    class DummyBus(DynamixelBus):
        '''A "new" driver from a separate package: Dynamixel 2.0 under another name.'''
        family = "dynamixel"
"""


def test_plugin_driver_found_through_its_entry_point(plugin_path: Path) -> None:
    _install(plugin_path, "smhw_dummy_dist", "dummy = smhw_dummy_driver:DummyBus", "smhw_dummy_driver", DUMMY)
    entries = registry.driver_entries(refresh=True)
    assert entries["dummy"].origin == "smhw_dummy_dist 0.1"
    assert "dummy" in registry.driver_names()
    cls = registry.load_driver("dummy")
    assert cls.__name__ == "DummyBus"
    sim = sim_bus({1: "xl430-w250"}, baudrate=1_000_000)
    bus = open_bus(sim.transport(), driver="dummy")
    assert type(bus).__name__ == "DummyBus" and bus.ping(1).model_name == "xl430-w250"


def test_broken_plugin_is_reported_with_its_cause(plugin_path: Path) -> None:
    _install(plugin_path, "smhw_dummy_broken", "broken = smhw_dummy_missing:Bus")
    _install(plugin_path, "smhw_dummy_wrong", "wrong = smhw_dummy_wrong:Bus", "smhw_dummy_wrong", "Bus = 3\n")
    registry.driver_entries(refresh=True)
    with pytest.raises(
        DriverNotFoundError, match=r"driver 'broken' \(smhw_dummy_missing:Bus, from smhw_dummy_broken"
    ):
        registry.load_driver("broken")
    with pytest.raises(DriverNotFoundError, match=r"is not a smhw.drivers.ServoBus subclass"):
        registry.load_driver("wrong")
    assert registry.load_driver("dynamixel") is DynamixelBus  # the others still work


def test_a_sim_url_refuses_an_id_used_twice() -> None:
    """The rule smhw sim serve and a sim config file follow (sim.config.check_bus), with its message."""
    with pytest.raises(BusUrlError, match=r"servo=1:xl330-m288: ID 1 is used twice on one bus"):
        open_bus("sim://?servo=1:xl430-w250&servo=1:xl330-m288&baud=1000000")
    with pytest.raises(BusUrlError, match="one bus carries one protocol"):
        open_bus("sim://?servo=1:xl430-w250&servo=2:sts3215")
    with open_bus("sim://?servo=1:xl430-w250&servo=2:xl330-m288&baud=1000000") as bus:
        assert sorted(bus.broadcast_ping(range(5))) == [1, 2]
