"""The runtime on real servos: a show that holds every servo where it is (skipped without SMHW_HW_PORT).

    SMHW_HW_PORT=/dev/ttyUSB0 [SMHW_HW_DRIVER=dynamixel|feetech] [SMHW_HW_BAUD=1000000] \\
        [SMHW_HW_PROTOCOL=2] .venv/bin/pytest tests/hw

Safe on an assembled puppet: the puppet built for the test takes every servo's present position
as its reference (angle 0 = rest pose), so the ramp in, the show and the ramp to rest all command
the pose the servos are already in. The EEPROM is left alone (``return_delay = "keep"``), and
torque is off at the end. What it checks on hardware is the whole loop: identification, start-up
checks, torque on holding the pose, the cycles with their slow reads and watchdog, the recording,
and the torque-safe end. tests/runtime/test_hw_twin.py runs the same test over ``smhw sim serve``'s
pseudo-terminal, so it is known to work before anyone plugs servos in.
"""

from __future__ import annotations

import csv
import fcntl
import math
import os
import select
import signal
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

from smhw.drivers import ServoBus, open_bus
from smhw.runtime import Puppet, load_puppet, play

Contract = tuple[ServoBus, list[int]]

STILL_SECONDS = 2.0
"""Length of the still show (s), plus the ramps in and out."""
DRIFT_TICKS = 25
"""How far a holding servo may end from where it started (load, backlash, its own deadband)."""


def still_puppet(bus: ServoBus, ids: list[int], folder: Path) -> Puppet:
    """A one-chain puppet with a joint per servo, each servo's present position its angle 0."""
    present = bus.sync_read("present_position", ids)
    present.raise_failures()
    lines = ['version = 1\nname = "hw-still"\n\n[chains.still]\nroot = "body"\n']
    for i in ids:
        lines.append(f'[[chains.still.joints]]\nname = "j{i}"\naxis = [0, 0, 1]\nlimits_deg = [-180, 180]\n')
    keep = 'return_delay = "keep"   # no EEPROM writes on the user\'s servos'
    lines.append(f"[buses.main]\nbaud = {bus.baudrate}\n{keep}\n")
    lines.append("[runtime]\nrate = 100\nslow_every = 10\nramp_time = 0.5\n")
    for i in ids:
        model = bus.model(i).name
        lines.append(f'[servos.s{i}]\nbus = "main"\nid = {i}\nmodel = "{model}"\njoint = "still.j{i}"\n')
        lines.append(f"[calibration.s{i}]\nreference_ticks = {present[i]}\n")
    path = folder / "still.toml"
    path.write_text("\n".join(lines))
    return load_puppet(path)


def test_a_still_show_holds_every_servo_and_ends_torque_off(
    contract_bus: Contract, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SMHW_CONFIG_DIR", str(tmp_path / "config"))  # no calibration file of the user's
    bus, ids = contract_bus
    puppet = still_puppet(bus, ids, tmp_path)
    before = bus.sync_read("present_position", ids)
    record = tmp_path / "still.csv"
    result = play(puppet, [], {"main": bus}, duration=STILL_SECONDS, record=record, handle_signals=False)
    assert result.reason == "finished" and result.policy == "rest", result
    assert result.faults == () and result.clamps == 0
    assert result.torque_on_at_end == ()
    assert result.timing.cycles >= STILL_SECONDS * 100
    after = bus.sync_read("present_position", ids)
    for i in ids:
        assert abs(after[i] - before[i]) <= DRIFT_TICKS, f"servo {i} moved {after[i] - before[i]} ticks"
        assert bus.read(i, bus.model(i).roles["torque_enable"]) == 0, f"servo {i} still has torque on"
    with record.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == result.rows == result.timing.cycles
    for i in ids:
        measured = [float(r[f"still.j{i}.measured"]) for r in rows if r[f"still.j{i}.measured"] != ""]
        assert len(measured) >= 0.9 * len(rows)  # a lost reply leaves a cell empty, not more
        worst = max(abs(m) for m in measured)
        assert worst <= DRIFT_TICKS * bus.model(i).position_scale + 1e-9, (i, math.degrees(worst))


def test_closing_the_terminal_ends_a_still_show_torque_off(
    hw_url: tuple[str, list[int]], tmp_path: Path
) -> None:
    """``smhw play`` in a terminal that is closed mid-show (a window shut, an SSH session
    dropped): the hang-up must end the show by its policy, ramp to rest and torque off, not kill
    the process with every servo still holding."""
    url, ids = hw_url
    with open_bus(url) as bus:
        puppet = still_puppet(bus, ids, tmp_path)
        before = bus.sync_read("present_position", ids)
    show = tmp_path / "still-show.toml"
    show.write_text(f'version = 1\n[[target]]\nchain = "still"\nt = 0.5\nangles = {{ j{ids[0]} = 0.0 }}\n')
    record = tmp_path / "still.csv"
    env = {**os.environ, "SMHW_CONFIG_DIR": str(tmp_path / "config")}  # no calibration file of the user's
    master, slave = os.openpty()

    def own_terminal() -> None:  # the child's controlling terminal: the pty's slave end
        fcntl.ioctl(0, termios.TIOCSCTTY, 0)

    smhw = str(Path(sys.executable).with_name("smhw"))
    proc = subprocess.Popen(
        [smhw, "play", str(show), "--config", str(puppet.path), "--bus", url, "--duration", "30",
         "--record", str(record)],
        stdin=slave, stdout=slave, stderr=slave, cwd=tmp_path, env=env,
        start_new_session=True, preexec_fn=own_terminal,
    )  # fmt: skip
    os.close(slave)
    try:
        try:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and proc.poll() is None:
                if select.select([master], [], [], 0.05)[0]:
                    os.read(master, 65536)  # the progress bar; keeps the terminal from filling up
                if record.exists() and record.read_text().count("\n") > 150:  # ramp in, 1 s of show
                    break
            assert proc.poll() is None, "smhw play ended before the terminal was closed"
            closed_at = record.read_text().count("\n")
        finally:
            os.close(master)  # the terminal goes away
        assert proc.wait(timeout=60) == 130
    finally:
        _stop(proc)  # whatever failed above: no smhw play left holding the port, torque on
    with record.open(newline="") as f:
        rows = list(csv.DictReader(f))
    ramp = puppet.runtime.ramp_time * puppet.runtime.rate
    assert len(rows) >= closed_at + 0.8 * ramp, "it did not ramp to rest after the hang-up"
    with open_bus(url) as bus:
        after = bus.sync_read("present_position", ids)
        for i in ids:
            assert bus.read(i, bus.model(i).roles["torque_enable"]) == 0, f"servo {i} still has torque on"
            assert abs(after[i] - before[i]) <= DRIFT_TICKS, f"servo {i} moved {after[i] - before[i]} ticks"


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Make sure ``smhw play`` is gone: Ctrl-C twice (torque off at once), then kill."""
    if proc.poll() is not None:
        return
    for _ in range(2):
        proc.send_signal(signal.SIGINT)
        time.sleep(0.2)
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
