"""``smhw play``: in process on the simulator, over ``smhw sim serve``'s pty like hardware, and Ctrl-C."""

from __future__ import annotations

import fcntl
import os
import resource
import select
import signal
import subprocess
import termios
import time
from pathlib import Path

import pytest

from smhw.drivers import open_bus
from smhw.errors import ConfigError, SmhwError
from smhw.runtime import load_puppet
from smhw.runtime.buses import Link
from smhw.runtime.cli import bus_targets

from .conftest import ARM, REACH, SMHW, Servers, read_csv, two_bus_arm, wait_for_rows

SERVOS = (
    "--servo",
    "1=xl430-w250",
    "--servo",
    "2=xl430-w250",
    "--servo",
    "3=xl330-m288",
    "--servo",
    "4=xl330-m288",
)


def _play(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([SMHW, "play", *args], capture_output=True, text=True, cwd=cwd, timeout=120)


def test_play_on_the_simulator_prints_a_summary_and_records(tmp_path: Path) -> None:
    out = tmp_path / "show.csv"
    r = _play(str(REACH), "--config", str(ARM), "--bus", "sim", "--record", str(out), "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "testarm: the show finished at t = 2.90 s of 2.90 s; ramped to rest, torque off" in r.stdout
    for word in ("cycles at 100 Hz", "overruns 0", "period error", "faults 0", "clamped goals", "tracking"):
        assert word in r.stdout
    assert "on the virtual clock (simulated wire and servo time)" in " ".join(r.stdout.split())
    for servo in ("shoulder", "elbow", "wrist", "grip"):
        assert servo in r.stdout
    header, rows = read_csv(out)
    assert header[0] == "t" and header[-1] == "period" and len(rows) > 300


def test_play_with_faults_and_another_rate(tmp_path: Path) -> None:
    r = _play(
        str(REACH), "--config", str(ARM), "--bus", "sim", "--faults", "drop:0.02", "--rate", "200", "--quiet",
        cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "cycles at 200 Hz" in r.stdout


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--bus", "sim", "--bus", "dynamixel:///dev/null"], "--bus: --bus sim stands alone"),
        (["--faults", "drop:0.1"], "no URL for bus 'main'"),
        (
            ["--bus", "dynamixel:///dev/x", "--faults", "drop:0.1"],
            "--faults: --faults and --realtime need --bus sim",
        ),
        (["--bus", "sim", "--faults", "drip:0.1"], "unknown fault 'drip'"),
        (["--bus", "sim", "--rate", "0"], "rate"),
        (["--bus", "sim", "--rate", "0.001"], "--rate: the cycle rate must be within 1..2000 Hz, not 0.001"),
        (["--bus", "sim", "--rate", "2001"], "--rate: the cycle rate must be within 1..2000 Hz, not 2001"),
    ],
)
def test_play_mistakes_are_clear(tmp_path: Path, args: list[str], says: str) -> None:
    r = _play(str(REACH), "--config", str(ARM), *args, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert says in r.stderr, r.stderr


def test_a_bad_config_names_its_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(ARM.read_text().replace('joint = "arm.elbow"', 'joint = "arm.ebow"'))
    r = _play(str(REACH), "--config", str(bad), "--bus", "sim", cwd=tmp_path)
    assert r.returncode == 2
    line = next(i for i, t in enumerate(bad.read_text().splitlines(), 1) if "arm.ebow" in t)
    assert f"bad.toml:{line}: servos.elbow.joint: chain 'arm' has no joint 'ebow'" in r.stderr


def test_bus_urls_are_given_in_order_or_by_name(tmp_path: Path) -> None:
    text = ARM.read_text().replace(
        "[buses.main]", '[buses.aux]\nurl = "feetech:///dev/ttyACM0"\n\n[buses.main]'
    )
    text = text.replace('bus = "main"\nid = 4', 'bus = "aux"\nid = 4').replace(
        'model = "xl330-m288"\njoints', 'model = "sts3215"\njoints'
    )
    p = tmp_path / "p.toml"
    p.write_text(text)
    puppet = load_puppet(p)
    assert bus_targets(puppet, ["sim"]) is None
    assert bus_targets(puppet, ["feetech:///dev/ttyACM1", "dynamixel:///dev/ttyUSB0"]) == {
        "aux": "feetech:///dev/ttyACM1",  # in config order
        "main": "dynamixel:///dev/ttyUSB0",
    }
    with pytest.raises(
        ConfigError, match=r"no URL for bus 'main' \(the puppet has 2: aux, main; --bus covered only aux\)"
    ):
        bus_targets(puppet, ["feetech:///dev/ttyACM1"])
    with pytest.raises(ConfigError, match="bus URL 'bogus' has no scheme"):  # not "no URL for bus 'main'"
        bus_targets(puppet, ["bogus"])
    assert bus_targets(puppet, ["SIM"]) is None
    with pytest.raises(ConfigError, match="--bus sim stands alone"):
        bus_targets(puppet, ["main=sim"])
    got = bus_targets(puppet, ["main=dynamixel:///dev/ttyUSB0?x=sim"])  # '=sim' inside a URL is no sim
    assert got is not None and got["main"] == "dynamixel:///dev/ttyUSB0?x=sim"
    got = bus_targets(puppet, ["main=dynamixel:///dev/ttyUSB0"])
    assert got == {"aux": "feetech:///dev/ttyACM0", "main": "dynamixel:///dev/ttyUSB0"}
    with pytest.raises(ConfigError, match="no bus 'left'"):
        bus_targets(puppet, ["left=dynamixel:///dev/ttyUSB0"])
    with pytest.raises(ConfigError, match="3 bus URLs for 2 bus"):
        bus_targets(puppet, ["a://x", "b://y", "c://z"])
    from smhw.runtime.buses import open_links

    with pytest.raises(SmhwError, match="option baud: 'abc' is not an integer"):  # not a ValueError traceback
        open_links(puppet, {"aux": "feetech:///dev/ttyACM0?baud=abc", "main": "dynamixel:///dev/ttyUSB0"})
    with pytest.raises(ConfigError, match="buses 'aux' and 'main' are both on /dev/ttyUSB0"):
        open_links(puppet, {"aux": "feetech:///dev/ttyUSB0", "main": "dynamixel:///dev/ttyUSB0"})
    with pytest.raises(ConfigError, match="bus 'main' is given twice"):
        bus_targets(puppet, ["main=dynamixel:///dev/ttyUSB0", "main=dynamixel:///dev/ttyUSB1"])
    with pytest.raises(ConfigError, match=r"c://z: every bus of the puppet \(aux, main\) already has a URL"):
        bus_targets(puppet, ["main=a://x", "aux=b://y", "c://z"])


# ---- Ctrl-C over a pseudo-terminal: the hardware path, checked on the servos afterwards --------


def _start_play(pty: str, out: Path, cwd: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", f"dynamixel://{pty}", "--record", str(out),
         "--duration", "20", "--quiet", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
    )  # fmt: skip


def _servo_state(pty: str) -> list[tuple[int, int]]:
    with open_bus(f"dynamixel://{pty}?baud=1000000") as bus:
        return [(bus.read(i, "torque_enable"), bus.read(i, "present_position")) for i in (1, 2, 3, 4)]


def test_ctrl_c_ramps_to_rest_turns_torque_off_and_keeps_the_recording(tmp_path: Path, serve: object) -> None:
    pty = serve(*SERVOS, "--baud", "1000000")  # type: ignore[operator]
    out = tmp_path / "show.csv"
    proc = _start_play(pty, out, tmp_path)
    wait_for_rows(out, 180, proc)  # ramp in (1.3 s), then into the show
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted at t =" in stdout and "ramped to rest, torque off" in stdout
    header, rows = read_csv(out)
    assert all(len(r) == len(header) for r in rows) and len(rows) > 180
    state = _servo_state(pty)
    assert [torque for torque, _ in state] == [0, 0, 0, 0]
    puppet = load_puppet(ARM)
    from smhw.runtime.buses import rest_angle

    for (_, present), s in zip(state, puppet.servos, strict=True):
        assert abs(present - s.calibration.ticks(rest_angle(puppet, s))) < 15  # it came to rest


def test_closing_the_terminal_ramps_to_rest_and_turns_torque_off(tmp_path: Path, serve: Servers) -> None:
    """``smhw play`` in a terminal that goes away mid-show (a closed window, a dropped SSH
    session): the kernel sends SIGHUP, whose default would kill the process with every servo still
    holding under torque, and the progress bar and summary can no longer be written."""
    pty = serve(*SERVOS, "--baud", "1000000")
    out = tmp_path / "show.csv"
    master, slave = os.openpty()

    def own_terminal() -> None:  # the child's controlling terminal: the pty's slave end
        fcntl.ioctl(0, termios.TIOCSCTTY, 0)

    proc = subprocess.Popen(
        [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", f"dynamixel://{pty}", "--record", str(out),
         "--duration", "20"],
        stdin=slave, stdout=slave, stderr=slave, cwd=tmp_path,
        start_new_session=True, preexec_fn=own_terminal,
    )  # fmt: skip
    os.close(slave)
    try:
        deadline = time.monotonic() + 60
        while (not out.exists() or out.read_text().count("\n") < 180) and time.monotonic() < deadline:
            if select.select([master], [], [], 0.05)[0]:
                os.read(master, 65536)  # the progress bar; keeps the terminal from filling up
        assert proc.poll() is None, "smhw play ended before the terminal was closed"
    finally:
        os.close(master)  # the terminal goes away
    assert proc.wait(timeout=60) == 130
    header, rows = read_csv(out)
    assert all(len(r) == len(header) for r in rows) and len(rows) > 180
    assert [torque for torque, _ in _servo_state(pty)] == [0, 0, 0, 0]


def _signal_twice(
    proc: subprocess.Popen[str], out: Path, rows: int, first: int, then: int
) -> tuple[str, int]:
    """``first`` once ``rows`` rows are recorded, ``then`` 10 rows later (in the ramp to rest);
    the run must end interrupted (130). Returns its stdout and the rows at ``first``."""
    wait_for_rows(out, rows, proc)
    proc.send_signal(first)
    n = out.read_text().count("\n")
    wait_for_rows(out, n + 10, proc)  # into the ramp to rest
    proc.send_signal(then)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    return stdout, n


def test_a_second_ctrl_c_turns_torque_off_at_once(tmp_path: Path, serve: object) -> None:
    pty = serve(*SERVOS, "--baud", "1000000")  # type: ignore[operator]
    out = tmp_path / "show.csv"
    proc = _start_play(pty, out, tmp_path)
    stdout, n = _signal_twice(proc, out, 180, signal.SIGINT, signal.SIGINT)
    assert "torque off at once" in stdout
    state = _servo_state(pty)
    assert [torque for torque, _ in state] == [0, 0, 0, 0]
    _, rows = read_csv(out)
    assert len(rows) < n + 60  # it did not finish the ramp


def _holding_arm(tmp_path: Path) -> Path:
    """The test arm with ``stop = "hold"``, as the SO-101 and Koch ship (an arm that would fall)."""
    config = tmp_path / "hold.toml"
    config.write_text(ARM.read_text().replace("[runtime]\n", '[runtime]\nstop = "hold"\n'))
    return config


def _play_holding(pty: str, tmp_path: Path) -> tuple[subprocess.Popen[str], Path]:
    out = tmp_path / "show.csv"
    proc = subprocess.Popen(
        [SMHW, "play", str(REACH), "--config", str(_holding_arm(tmp_path)), "--bus", f"dynamixel://{pty}",
         "--record", str(out), "--duration", "20", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    wait_for_rows(out, 180, proc)
    return proc, out


@pytest.mark.parametrize("gap", [0.02, 0.1, 0.3])  # two signals microseconds apart may merge into one (POSIX)
def test_a_second_ctrl_c_lets_go_of_a_puppet_that_stops_holding(
    tmp_path: Path, serve: object, gap: float
) -> None:
    """With ``stop = "hold"`` the first Ctrl-C ends the show at once, holding: a second one, right
    after, while the ports close, or a moment later, still turns torque off (two in one cycle:
    tests/runtime/test_lifecycle.py). It
    used to land after the handlers were gone (the process died by the signal, torque on) or be
    ignored, and two in one cycle were reported as a finished show."""
    pty = serve(*SERVOS, "--baud", "1000000")  # type: ignore[operator]
    proc, _ = _play_holding(pty, tmp_path)
    proc.send_signal(signal.SIGINT)
    time.sleep(gap)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert "interrupted at t =" in stdout and "torque off at once" in stdout, stdout
    assert [torque for torque, _ in _servo_state(pty)] == [0, 0, 0, 0]


def test_one_ctrl_c_leaves_a_holding_puppet_holding_and_says_how_to_let_go(
    tmp_path: Path, serve: object
) -> None:
    pty = serve(*SERVOS, "--baud", "1000000")  # type: ignore[operator]
    proc, _ = _play_holding(pty, tmp_path)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert "holding the last pose" in stdout
    assert f"smhw release {tmp_path / 'hold.toml'} --bus dynamixel://{pty}" in stdout
    assert [torque for torque, _ in _servo_state(pty)] == [1, 1, 1, 1]


def test_ctrl_c_on_the_simulator_in_real_time(tmp_path: Path) -> None:
    out = tmp_path / "show.csv"
    proc = subprocess.Popen(
        [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", "sim", "--realtime", "--duration", "20",
         "--record", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    wait_for_rows(out, 200, proc)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stdout and "ramped to rest, torque off" in stdout
    assert time.monotonic() - t0 < 15


def test_two_buses_over_two_ptys_run_in_their_own_threads(tmp_path: Path, serve: object) -> None:
    config = two_bus_arm(tmp_path)
    main = serve("--servo", "1=xl430-w250", "--servo", "2=xl430-w250", "--baud", "1000000")  # type: ignore[operator]
    b = serve("--servo", "3=xl330-m288", "--servo", "4=xl330-m288", "--baud", "1000000")  # type: ignore[operator]
    out = tmp_path / "show.csv"
    r = _play(
        str(REACH), "--config", str(config), "--bus", f"main=dynamixel://{main}", "--bus", f"b=dynamixel://{b}",
        "--record", str(out), "--duration", "1.2", "--quiet", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "the show finished" in r.stdout and "faults 0" in r.stdout
    header, rows = read_csv(out)
    grip = [float(x) for x in (row[header.index("grip.a.measured")] for row in rows) if x]
    assert len(grip) > 0.9 * len(rows) and max(grip) > 0.5  # the second bus's servos moved too
    for pty, ids in ((main, (1, 2)), (b, (3, 4))):
        with open_bus(f"dynamixel://{pty}?baud=1000000") as bus:
            assert [bus.read(i, "torque_enable") for i in ids] == [0, 0]


def test_a_killed_run_keeps_every_row_but_the_last(tmp_path: Path) -> None:
    out = tmp_path / "show.csv"
    proc = subprocess.Popen(
        [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", "sim", "--realtime", "--duration", "20",
         "--record", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    wait_for_rows(out, 150, proc)
    proc.kill()
    proc.communicate(timeout=30)
    lines = out.read_text().split("\n")
    n = len(lines[0].split(","))
    complete = [line for line in lines[1:] if line]
    assert len(complete) >= 150
    assert all(len(line.split(",")) == n for line in complete[:-1])  # at most the last row is cut


def test_gesture_files_are_compiled_for_the_puppet(tmp_path: Path) -> None:
    from smhw.runtime.cli import load_show
    from smhw.runtime.demo import UTTERANCE

    from .conftest import SIGNER

    g = tmp_path / "hello.gesture"
    g.write_text(UTTERANCE)
    puppet = load_puppet(SIGNER)
    targets = load_show(str(g), puppet, lexicon=[str(SIGNER.parent / "gestures")])
    assert targets and {t.chain for t in targets} <= set(puppet.body.chain_names)
    assert any(t.chain == "right_hand" for t in targets)


def test_play_in_process_leaves_the_callers_logging_alone(tmp_path: Path) -> None:
    """The progress console owns the runtime's log only while ``play`` runs: a program (or a test
    run) that calls the CLI in process keeps its handlers and still sees later warnings."""
    import logging

    from smhw.cli import main

    log = logging.getLogger("smhw.runtime")
    mine = logging.NullHandler()
    log.addHandler(mine)
    try:
        before = (log.handlers[:], log.propagate)
        code = main(
            ["play", str(REACH), "--config", str(ARM), "--bus", "sim", "--duration", "0.5", "--quiet"]
        )
        assert code == 0
        assert (log.handlers, log.propagate) == before
    finally:
        log.removeHandler(mine)


# ---- the recording cannot be written: a full disk, a file size limit ----------------------------


def _play_limited(fsize: int, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``smhw play`` with files limited to ``fsize`` bytes (RLIMIT_FSIZE; SIGXFSZ ignored, so a
    write past it fails with EFBIG as on a full disk). A short run first fills the caches (numba's
    compiled kernels) that the limited run must not have to write."""

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, resource.RLIM_INFINITY))

    _play(str(REACH), "--config", str(ARM), "--bus", "sim", "--duration", "0.2", "--quiet", cwd=cwd)
    return subprocess.run(
        [SMHW, "play", *args], capture_output=True, text=True, cwd=cwd, timeout=120, preexec_fn=limit
    )


def test_a_recording_that_fills_the_disk_stops_the_show_by_its_policy(tmp_path: Path) -> None:
    out = tmp_path / "show.csv"
    args = (str(REACH), "--config", str(ARM), "--bus", "sim", "--record", str(out), "--quiet")
    r = _play_limited(30_000, *args, cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    said = " ".join(r.stdout.split())  # rich wraps long lines
    assert "stopped: the recording could not be written" in said
    assert "ramped to rest, torque off" in said
    squeezed = "".join(r.stdout.split())  # a long path may be folded anywhere
    assert f"{out}:cannotwritetherecording(Filetoolarge);the" in squeezed
    assert "Traceback" not in r.stderr
    text = out.read_text()
    assert len(text) <= 30_000 and text.endswith("\n")
    header, rows = read_csv(out)
    assert len(rows) > 100 and all(len(row) == len(header) for row in rows)  # whole rows only
    shown = [float(row[0]) for row in rows]
    assert 0.0 < shown[-1] < 2.9  # it stopped during the show, not after it


def test_a_recording_that_cannot_start_is_an_error_before_the_show(tmp_path: Path) -> None:
    args = (str(REACH), "--config", str(ARM), "--bus", "sim", "--record", "/dev/full", "--quiet")
    r = _play(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert "smhw play: error: /dev/full: cannot write the recording (No space left on device)" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_reader_that_goes_away_changes_nothing_in_the_show(tmp_path: Path) -> None:
    """stdout and stderr are pipes whose reader has gone (``| tee`` died, ``ssh`` dropped): the
    warnings, progress and summary are lost, nothing else is. On the virtual clock the show's
    recording is byte for byte the one a run with a live reader makes, the fault policy's ramp to
    rest included, and the exit status is the same."""
    args = [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", "sim", "--faults", "unplug@4:1.5"]
    live = subprocess.run(
        [*args, "--record", "live.csv"], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert live.returncode == 1 and "no reply" in live.stderr  # the fault warned on stderr mid-show
    proc = subprocess.Popen(
        [*args, "--record", "gone.csv"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    proc.stderr.close()
    assert proc.wait(timeout=120) == live.returncode
    assert (tmp_path / "gone.csv").read_bytes() == (tmp_path / "live.csv").read_bytes()


def _play_realtime(out: Path, cwd: Path, ignore_hang_up: bool = False) -> subprocess.Popen[str]:
    def keep() -> None:
        if ignore_hang_up:  # what nohup does before it runs the command
            signal.signal(signal.SIGHUP, signal.SIG_IGN)

    return subprocess.Popen(
        [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", "sim", "--realtime", "--record", str(out),
         "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd, preexec_fn=keep,
    )  # fmt: skip


def test_a_hang_up_then_a_sigterm_still_ramps_to_rest(tmp_path: Path) -> None:
    """Logging out can bring SIGHUP and then SIGTERM: that is one request to stop, not two."""
    out = tmp_path / "show.csv"
    proc = _play_realtime(out, tmp_path)
    stdout, _ = _signal_twice(proc, out, 120, signal.SIGHUP, signal.SIGTERM)
    assert "ramped to rest, torque off" in stdout


def test_under_nohup_a_hang_up_does_not_stop_the_show(tmp_path: Path) -> None:
    out = tmp_path / "show.csv"
    proc = _play_realtime(out, tmp_path, ignore_hang_up=True)
    wait_for_rows(out, 120, proc)
    proc.send_signal(signal.SIGHUP)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert "the show finished at t = 2.90 s of 2.90 s" in stdout


def test_a_url_whose_driver_cannot_talk_to_the_servos_is_a_config_error(
    tmp_path: Path, serve: Servers
) -> None:
    """The test arm's Dynamixels behind a ``feetech://`` URL (or Protocol 1.0): said before a
    single servo is asked, instead of "does not answer" for every one of them; with the URL from
    the config file, the file, line and key are named."""
    pty = serve("--servo", "1=sts3215", "--baud", "1000000")
    who = "bus 'main': shoulder, elbow (xl430-w250), wrist, grip (xl330-m288) speak Dynamixel protocol 2.0"
    for url, says in (
        (f"feetech://{pty}", f"which feetech://{pty} (Feetech) cannot talk to; give a dynamixel:// URL"),
        (
            f"dynamixel://{pty}?protocol=1",
            "(Dynamixel protocol 1.0) cannot talk to; give a dynamixel:// URL (protocol 2 is its default",
        ),
    ):
        r = _play(str(REACH), "--config", str(ARM), "--bus", url, "--quiet", cwd=tmp_path)
        said = " ".join(r.stderr.split())
        assert r.returncode == 2 and who in said and says in said and "--bus" in said, r.stderr
    config = tmp_path / "arm.toml"
    config.write_text(ARM.read_text().replace("[buses.main]\n", f'[buses.main]\nurl = "feetech://{pty}"\n'))
    line = config.read_text().splitlines().index(f'url = "feetech://{pty}"') + 1
    r = _play(str(REACH), "--config", str(config), "--quiet", cwd=tmp_path)
    said = " ".join(r.stderr.split())
    assert r.returncode == 2 and f"arm.toml:{line}: buses.main.url: {who}" in said, r.stderr


def test_a_url_baud_that_disagrees_with_the_config_says_what_to_change() -> None:
    from smhw.runtime.buses import open_links

    puppet = load_puppet(ARM)
    with pytest.raises(
        ConfigError, match=r"URL says baud=57600 but \[buses.main\] baud = 1000000; drop baud="
    ):
        open_links(puppet, {"main": "dynamixel:///dev/null?baud=57600"})


def test_ctrl_c_during_start_up_exits_130_with_nothing_enabled(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A real SIGINT while the servos are being checked: an interruption (130), not a start-up
    error (2, as it used to be), and no torque enabled."""
    import smhw.runtime.session as session_module
    from smhw.cli import main

    original = session_module.check_identity
    seen: list[object] = []

    def interrupted(puppet: object, links: list[Link], **kwargs: object) -> object:
        os.kill(os.getpid(), signal.SIGINT)  # delivered to smhw play's handler, in this thread
        seen.extend(links)
        return original(puppet, links, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(session_module, "check_identity", interrupted)
    code = main(["play", str(REACH), "--config", str(ARM), "--bus", "sim", "--quiet"])
    err = capsys.readouterr().err
    assert code == 130, err
    assert "interrupted during start-up; no torque was enabled" in err
    assert seen and all(
        link.bus.read(sid, "torque_enable") == 0
        for link in seen
        for sid in link.ids  # type: ignore[attr-defined]
    )


def test_the_recording_never_overwrites_the_show_or_the_config(tmp_path: Path) -> None:
    show = tmp_path / "show.toml"
    show.write_text(REACH.read_text())
    config = tmp_path / "arm.toml"
    config.write_text(ARM.read_text())
    for record, what in (
        (show, "the show"),
        (config, "the puppet config"),
        (tmp_path / "." / "arm.toml", "the puppet config"),
    ):
        r = _play(
            str(show),
            "--config",
            str(config),
            "--bus",
            "sim",
            "--record",
            str(record),
            "--quiet",
            cwd=tmp_path,
        )
        assert r.returncode == 2, r.stdout
        assert f"--record: {record} is {what}" in r.stderr and "would overwrite it" in r.stderr
    assert show.read_text() == REACH.read_text() and config.read_text() == ARM.read_text()


def test_an_unreachable_target_is_one_plain_warning_line(tmp_path: Path) -> None:
    """Python's warning format (category, source path, the line of code) is no message for a
    user, and the targets are checked twice (loading, then play): one line, once."""
    show = tmp_path / "far.toml"
    show.write_text(REACH.read_text().replace("position = [0.25, 0, -0.45]", "position = [10.0, 0, 0.1]"))
    r = _play(str(show), "--config", str(ARM), "--bus", "sim", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = [line for line in r.stderr.splitlines() if "warning" in line.lower()]
    assert all(line.startswith("smhw play: warning: ") for line in lines), r.stderr
    assert sum("beyond its reach" in line for line in lines) == 1, r.stderr  # once, not per check
    # and at the end, as smhw generate says it: the last target was not reached, and why
    assert sum("the last target (t = 1.6 s) was not reached" in line for line in lines) == 1, r.stderr
    assert len(lines) == 2
    assert "UnreachableTargetWarning" not in r.stderr and ".py:" not in r.stderr
