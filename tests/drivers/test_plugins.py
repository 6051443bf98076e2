"""A bad driver plugin breaks only itself (D3), with an error or warning that names it."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.cli import main
from smhw.drivers import DriverNotFoundError, open_bus, registry
from smhw.drivers.dynamixel import DynamixelBus
from smhw.drivers.feetech import FeetechBus
from smhw.sim import sim_bus

from .test_open_bus import DUMMY, _install, plugin_path

__all__ = ["plugin_path"]  # the fixture, used by name below

ABSTRACT = """
    from smhw.drivers.bus import ServoBus

    class HalfBus(ServoBus):
        family = "dynamixel"  # and none of the driver's methods
"""

BAD_INIT = """
    from smhw.drivers.dynamixel import DynamixelBus

    class OddBus(DynamixelBus):
        def __init__(self, port_name: str) -> None:
            super().__init__(None)
"""


def test_a_plugin_claiming_a_builtin_name_is_ignored_with_a_warning_naming_it(plugin_path: Path) -> None:
    """It used to make every driver fail ("driver name 'dynamixel' is claimed twice")."""
    _install(plugin_path, "smhw_dummy_evil", "dynamixel = smhw_dummy_evil:Bus")
    with pytest.warns(
        registry.DriverPluginWarning,
        match=r"^driver plugin smhw_dummy_evil 0.1 declares 'dynamixel' = 'smhw_dummy_evil:Bus' in the "
        r"'smhw.drivers' entry points, but 'dynamixel' is smhw's own driver, which is used",
    ):
        registry.driver_entries(refresh=True)
    assert registry.load_driver("dynamixel") is DynamixelBus
    assert registry.load_driver("feetech") is FeetechBus
    with open_bus("sim://?servo=1:xl430-w250") as bus:
        assert bus.ping(1).model_name == "xl430-w250"


def test_two_plugins_claiming_one_name_break_only_that_name(plugin_path: Path) -> None:
    _install(plugin_path, "smhw_dummy_one", "twin = smhw_dummy_one:Bus")
    _install(plugin_path, "smhw_dummy_two", "twin = smhw_dummy_two:Bus")
    _install(plugin_path, "smhw_dummy_dist", "dummy = smhw_dummy_driver:DummyBus", "smhw_dummy_driver", DUMMY)
    registry.driver_entries(refresh=True)
    with pytest.raises(
        DriverNotFoundError, match=r"^driver name 'twin' is claimed twice: by smhw_dummy_(one|two) 0.1"
    ):
        registry.load_driver("twin")
    assert "twin" not in registry.driver_names()
    assert registry.load_driver("dummy").__name__ == "DummyBus"
    assert registry.load_driver("dynamixel") is DynamixelBus


def test_a_plugin_class_that_cannot_be_made_is_refused_naming_it(
    plugin_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _install(plugin_path, "smhw_dummy_half", "half = smhw_dummy_half:HalfBus", "smhw_dummy_half", ABSTRACT)
    _install(plugin_path, "smhw_dummy_odd", "odd = smhw_dummy_odd:OddBus", "smhw_dummy_odd", BAD_INIT)
    registry.driver_entries(refresh=True)
    with pytest.raises(
        DriverNotFoundError,
        match=r"^driver 'half' \(smhw_dummy_half:HalfBus, from smhw_dummy_half 0.1\) cannot be used: it does "
        r"not implement _interpret_status, _xfer_broadcast_write, ",
    ):
        registry.load_driver("half")
    with pytest.raises(
        DriverNotFoundError,
        match=r"^driver 'odd' \(smhw_dummy_odd:OddBus, from smhw_dummy_odd 0.1\) cannot be used: its "
        r"constructor must take \(transport, ",
    ):
        open_bus(sim_bus({1: "xl430-w250"}).transport(), driver="odd")
    assert main(["scan", "--port", "/dev/null", "--driver", "half"]) == 2
    err = capsys.readouterr().err
    assert "error: driver 'half' (smhw_dummy_half:HalfBus, from smhw_dummy_half 0.1) cannot be used" in err
    assert "Traceback" not in err
