"""``smhw release`` says, bus by bus, what it let go, also when another bus failed."""

from __future__ import annotations

import subprocess
from pathlib import Path

from smhw.drivers import open_bus

from .conftest import SMHW, Servers, two_bus_arm


def _release(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [SMHW, "release", *args, "--yes"], capture_output=True, text=True, timeout=60, cwd=cwd
    )


def test_release_reports_the_bus_it_released_when_another_is_gone(tmp_path: Path, serve: Servers) -> None:
    config = two_bus_arm(tmp_path)  # shoulder, elbow on main; wrist, grip on b
    main = serve("--puppet", str(config), "--bus", "main")
    with open_bus(f"dynamixel://{main}?baud=1000000") as bus:
        bus.torque_on([1, 2])
    r = _release(str(config), "--bus", f"main={main}", "--bus", "b=/dev/ttyNOPE", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stdout == "testarm: bus 'main': torque off on shoulder, elbow\n"
    assert "bus 'b': serial port /dev/ttyNOPE does not exist" in r.stderr
    with open_bus(f"dynamixel://{main}?baud=1000000") as bus:
        assert [bus.read(i, "torque_enable") for i in (1, 2)] == [0, 0]


def test_release_of_two_buses_lists_each(tmp_path: Path, serve: Servers) -> None:
    config = two_bus_arm(tmp_path)
    b = serve("--puppet", str(config), "--bus", "b")
    main = serve("--puppet", str(config), "--bus", "main")
    r = _release(str(config), "--bus", f"main={main}", "--bus", f"b={b}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        "testarm: bus 'b': torque off on wrist, grip",
        "testarm: bus 'main': torque off on shoulder, elbow",
        "testarm: torque off on all 4 servos",
    ]
