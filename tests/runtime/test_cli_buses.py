"""``--bus`` and bus URLs on the command line: bare device paths, a URL whose driver cannot talk
to the bus's servos (refused before any port is opened), and no progress bar before the buses
are open."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from smhw.errors import ConfigError
from smhw.runtime import load_puppet
from smhw.runtime.cli import bus_targets

from .conftest import ARM, REACH, REPO, SMHW, Servers

SO101 = REPO / "configs" / "so101.toml"
NO_PORT = "/dev/smhw-no-such-port"


def test_a_bare_device_path_takes_the_driver_its_bus_servos_speak() -> None:
    assert bus_targets(load_puppet(ARM), ["/dev/ttyUSB3"]) == {"main": "dynamixel:///dev/ttyUSB3"}
    assert bus_targets(load_puppet(ARM), ["main=COM3"]) == {"main": "dynamixel://COM3"}
    assert bus_targets(load_puppet(SO101), ["/dev/ttyACM0"]) == {"arm": "feetech:///dev/ttyACM0"}
    with pytest.raises(ConfigError, match=r"has no scheme.*or give the device path alone"):
        bus_targets(load_puppet(ARM), ["ttyUSB0"])


def test_release_on_a_bare_pty_path(serve: Servers, tmp_path: Path) -> None:
    pty = serve("--puppet", str(ARM))
    done = subprocess.run(
        [SMHW, "release", str(ARM), "--bus", pty, "--yes"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert "testarm: torque off on all 4 servos" in done.stdout


def test_a_url_of_the_wrong_driver_is_named_before_its_port_is_opened(tmp_path: Path) -> None:
    """The port does not exist: before, 'serial port ... does not exist' was all it said."""
    text = SO101.read_text().replace('# url = "feetech:///dev/ttyACM0"', f'url = "dynamixel://{NO_PORT}"')
    config = tmp_path / "so101.toml"
    config.write_text(text)
    line = next(
        i for i, t in enumerate(text.splitlines(), 1) if t.startswith(f'url = "dynamixel://{NO_PORT}"')
    )
    with pytest.raises(ConfigError) as info:
        load_puppet(config)
    message = str(info.value)
    assert message.startswith(f"{config}:{line}: buses.arm.url: bus 'arm': shoulder_pan, ")
    assert "(sts3215) speak Feetech" in message and "give a feetech:// URL" in message
    with pytest.raises(ConfigError, match=r"^--bus: bus 'arm': .* speak Feetech.*give a feetech:// URL"):
        bus_targets(load_puppet(SO101), [f"dynamixel://{NO_PORT}"])
    says = r"\(Dynamixel protocol 1.0\) cannot talk to; give a dynamixel:// URL \(protocol 2"
    with pytest.raises(ConfigError, match=says):
        bus_targets(load_puppet(ARM), [f"dynamixel://{NO_PORT}?protocol=1"])


def _play(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "FORCE_COLOR": "1"}  # rich draws the bar as on a terminal
    return subprocess.run(
        [SMHW, "play", str(REACH), "--config", str(ARM), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        cwd=cwd,
    )


def test_no_progress_bar_before_the_buses_are_open(tmp_path: Path) -> None:
    failed = _play("--bus", f"main=dynamixel://{NO_PORT}", cwd=tmp_path)
    assert failed.returncode == 2
    assert f"serial port {NO_PORT} does not exist" in failed.stderr
    assert "ramp-in" not in failed.stderr, failed.stderr
    played = _play("--bus", "sim", "--duration", "0.2", cwd=tmp_path)  # the bar is there otherwise
    assert played.returncode == 0, played.stderr
    assert "ramp-in" in played.stderr and "done" in played.stderr


def test_a_port_that_cannot_be_opened_is_named_with_its_bus(tmp_path: Path) -> None:
    """A puppet with two adapters has two ports: 'serial port ... does not exist' alone did not say
    which bus, nor the config line the URL came from."""
    from smhw.drivers import PortError
    from smhw.runtime import play

    with pytest.raises(PortError, match=rf"^bus 'main': serial port {NO_PORT} does not exist"):
        play(load_puppet(ARM), [], {"main": f"dynamixel://{NO_PORT}"}, duration=0.1)
    text = ARM.read_text().replace("baud = 1_000_000", f'baud = 1_000_000\nurl = "dynamixel://{NO_PORT}"', 1)
    config = tmp_path / "arm.toml"
    config.write_text(text)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if t.startswith("url = "))
    with pytest.raises(ConfigError) as info:
        play(load_puppet(config), [], {"main": f"dynamixel://{NO_PORT}"}, duration=0.1)
    assert str(info.value).startswith(f"{config}:{line}: buses.main.url: bus 'main': serial port {NO_PORT}")
