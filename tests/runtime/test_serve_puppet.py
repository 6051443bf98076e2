"""``smhw sim serve --puppet``: a calibrated puppet's bus on a pty, played to the end by ``smhw play``."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from smhw.calibration.data import Calibration, save
from smhw.runtime import load_puppet
from smhw.runtime.buses import rest_angle

from .conftest import ARM, REACH, SMHW, Servers, column, read_csv, two_bus_arm

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")


def _calibration(folder: Path) -> Path:
    """The test arm calibrated with a homing offset and a narrowed range: served without the
    calibration's EEPROM the start-up check refuses the offset, and an uncalibrated rest pose
    would lie outside some ranges."""
    arm = load_puppet(ARM)
    servos = {
        s.name: s.calibration.model_copy(
            update={
                "homing_offset": 300,
                "range_min": s.calibration.range_min + 500,
                "range_max": s.calibration.range_max - 500,
            }
        )
        for s in arm.servos
    }
    return save(Calibration(puppet=arm.name, servos=servos), folder / "cal.toml")


def test_a_calibrated_puppet_bus_served_on_a_pty_plays_to_the_end(serve: Servers, tmp_path: Path) -> None:
    cal = _calibration(tmp_path)
    pty = serve("--puppet", str(ARM), "--calibration", str(cal))
    record = tmp_path / "show.csv"
    play = [SMHW, "play", str(REACH), "--config", str(ARM), "--calibration", str(cal), "--quiet"]
    done = subprocess.run(
        [*play, "--bus", f"dynamixel://{pty}", "--record", str(record)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert "the show finished" in done.stdout and "ramped to rest, torque off" in done.stdout
    puppet = load_puppet(ARM, calibration=cal)
    header, rows = read_csv(record)
    for s in puppet.servos:
        if len(s.joints) > 1:
            continue
        (chain, joint, _), *_ = s.joints
        first = column(header, rows, f"{chain}.{joint}.measured")[0]  # before the ramp moved it
        assert math.isclose(first, rest_angle(puppet, s), abs_tol=1.5 * s.calibration.rad_per_tick), s.name


def _serve_fails(*args: str, cwd: Path) -> str:
    done = subprocess.run([SMHW, "sim", "serve", *args], capture_output=True, text=True, timeout=60, cwd=cwd)
    assert done.returncode == 2 and done.stdout == "", (done.stdout, done.stderr)
    return done.stderr


def test_a_puppet_config_given_as_a_sim_config_is_named_as_such(tmp_path: Path) -> None:
    err = _serve_fails("--config", str(ARM), cwd=tmp_path)
    assert "this is a puppet config" in err and f"--puppet {ARM}" in err
    assert "unknown key" not in err
    assert err.count("\n") == 1


def test_a_puppet_with_two_buses_is_served_one_bus_at_a_time(serve: Servers, tmp_path: Path) -> None:
    two = two_bus_arm(tmp_path)
    err = _serve_fails("--puppet", str(two), cwd=tmp_path)
    assert "--bus: testarm has 2 buses (b, main); choose one with --bus NAME" in err
    err = _serve_fails("--puppet", str(two), "--bus", "left", cwd=tmp_path)
    assert "testarm has no bus 'left'; its buses are b, main" in err
    err = _serve_fails("--puppet", str(two), "--servo", "1=xl430-w250", cwd=tmp_path)
    assert "--servo: not with --puppet" in err
    err = _serve_fails("--puppet", str(two), "--bus", "b", "--faults", "drop@1:0.1", cwd=tmp_path)
    assert "--faults: 'drop@1:0.1': no servo 1 on bus 'b'; bus 'b' has IDs 3, 4" in err
    done = subprocess.Popen(
        [SMHW, "sim", "serve", "--puppet", str(two), "--bus", "b"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    assert done.stdout is not None and done.stderr is not None
    path = done.stdout.readline().strip()
    summary = done.stderr.readline()
    hint = done.stderr.readline()
    done.terminate()
    done.communicate(timeout=10)
    assert path.startswith("/dev/")
    served = "serving testarm bus 'b' (calibration in the config): 3=xl330-m288, 4=xl330-m288 at 1000000 bps"
    assert served in summary
    assert f"--bus b=dynamixel://{path}" in hint
