"""The real serial transport on a pseudo-terminal, its error messages, and the latency timer."""

from __future__ import annotations

import contextlib
import errno
import os
import termios
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from smhw.drivers import PortError
from smhw.drivers.latency import latency_timer
from smhw.drivers.serial_transport import SerialTransport, port_error


@pytest.fixture
def pty() -> Iterator[tuple[int, SerialTransport]]:
    master, slave = os.openpty()
    transport = SerialTransport(os.ttyname(slave), 1_000_000)
    yield master, transport
    transport.close()
    os.close(slave)
    with contextlib.suppress(OSError):
        os.close(master)


def test_read_returns_what_arrived_by_the_deadline(pty: tuple[int, SerialTransport]) -> None:
    master, t = pty
    os.write(master, b"abc")
    start = t.now()
    assert t.read(10, start + 0.05) == b"abc"
    assert 0.045 <= t.now() - start < 0.5


def test_read_returns_as_soon_as_n_bytes_are_in(pty: tuple[int, SerialTransport]) -> None:
    master, t = pty
    threading.Timer(0.02, os.write, (master, b"0123456789")).start()
    start = t.now()
    assert t.read(10, start + 2.0) == b"0123456789"
    assert t.now() - start < 0.5


def test_waiting_does_not_burn_cpu(pty: tuple[int, SerialTransport]) -> None:
    _, t = pty
    cpu, wall = time.process_time(), t.now()
    assert t.read(100, t.now() + 0.3) == b""
    assert t.now() - wall >= 0.29
    assert time.process_time() - cpu < 0.05  # asleep in poll(), not spinning


def test_write_and_reset_input(pty: tuple[int, SerialTransport]) -> None:
    master, t = pty
    t.write(b"\xff\xff\x01\x02\x01\xfb")
    assert os.read(master, 16) == b"\xff\xff\x01\x02\x01\xfb"
    os.write(master, b"stale")
    time.sleep(0.01)
    t.reset_input()
    assert t.read(5, t.now() + 0.02) == b""


def test_other_end_gone_is_a_port_error(pty: tuple[int, SerialTransport]) -> None:
    master, t = pty
    os.close(master)
    with pytest.raises(PortError, match="gone"):
        t.read(4, t.now() + 0.5)


def test_a_gone_port_raises_port_errors_and_closes_quietly(pty: tuple[int, SerialTransport]) -> None:
    """An adapter pulled mid-show: flushing its input (what every SDK transaction does first)
    raises ``termios.error``, which is no OSError; it must come out as the PortError the runtime
    handles, and closing the port afterwards must not raise at all."""
    master, t = pty
    os.close(master)
    with pytest.raises(PortError, match="is gone"):
        t.reset_input()
    with pytest.raises(PortError, match="is gone"):
        t.write(b"\xff\xff\xfd\x00")
    with pytest.raises(PortError, match="is gone"):  # not "refuses 57600 bps"
        t.set_baudrate(57_600)
    t.close()
    t.close()


def test_a_hung_up_port_is_gone_at_once_not_at_the_deadline(pty: tuple[int, SerialTransport]) -> None:
    """A USB adapter pulled out: its tty is hung up, so it reads as readable with nothing to read
    (EOF) for good. TIOCVHANGUP makes the pty look just like that."""
    import fcntl

    _, t = pty
    try:
        fcntl.ioctl(t._fd, getattr(termios, "TIOCVHANGUP", 0x5437))
    except OSError as exc:
        pytest.skip(f"cannot hang up a pty here: {exc}")
    start = t.now()
    with pytest.raises(PortError, match="is gone"):
        t.read(4, start + 5.0)
    assert t.now() - start < 2.0  # a millisecond's confirmation, not the 5 s deadline


def test_a_write_nobody_takes_fails_instead_of_hanging(
    pty: tuple[int, SerialTransport], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The other end stops reading (a wedged adapter, a hung ``smhw sim serve``): once the pty's
    buffer is full the write gives up after its wire time plus WRITE_STALL_S."""
    import smhw.drivers.serial_transport as st

    monkeypatch.setattr(st, "WRITE_STALL_S", 0.2)
    _, t = pty
    t.set_baudrate(4_000_000)
    data = bytes(400_000)  # far more than a pty buffers; 1 s on the wire at 4 Mbps
    start = time.monotonic()
    with pytest.raises(PortError, match="takes no more bytes"):
        t.write(data)
    assert time.monotonic() - start < 1.0 + 0.2 + 1.0


def test_port_already_open_elsewhere() -> None:
    master, slave = os.openpty()
    name = os.ttyname(slave)
    first = SerialTransport(name, 57600)
    try:
        with pytest.raises(PortError, match=rf"serial port {name} is busy: another program has it open"):
            SerialTransport(name, 57600)
    finally:
        first.close()
        os.close(slave)
        os.close(master)


def test_error_messages_say_what_to_do() -> None:
    denied = port_error("/dev/ttyUSB0", PermissionError(errno.EACCES, "Permission denied"))
    assert "add yourself to the dialout group (sudo usermod -aG dialout $USER)" in str(denied)
    gone = port_error("/dev/ttyUSB0", OSError(errno.EIO, "Input/output error"))
    assert "gone (adapter unplugged?)" in str(gone)
    missing = port_error("/dev/ttyUSB9", FileNotFoundError(errno.ENOENT, "No such file"))
    assert "serial port /dev/ttyUSB9 does not exist; ports on this machine:" in str(missing)
    # termios.error (a pulled adapter's tcflush) carries a bare tuple; the message is the OS's
    flushed = port_error("/dev/ttyUSB0", termios.error(errno.EIO, "Input/output error"), opened=True)
    assert str(flushed) == "serial port /dev/ttyUSB0 is gone (adapter unplugged?): input/output error"
    vanished = port_error("/dev/ttyUSB9", FileNotFoundError(errno.ENOENT, "No such file"), opened=True)
    assert "/dev/ttyUSB9 is gone (adapter unplugged?)" in str(vanished)  # it was there when opened


# -- the FTDI latency timer, on a fake sysfs tree -------------------------------------------------


def _fake_sysfs(root: Path, device: str, value: str) -> Path:
    attr = root / "bus" / "usb-serial" / "devices" / device / "latency_timer"
    attr.parent.mkdir(parents=True)
    attr.write_text(value + "\n")
    return attr


def test_latency_timer_above_1ms_is_reported_with_the_fix(tmp_path: Path) -> None:
    attr = _fake_sysfs(tmp_path, "ttyUSB0", "16")
    timer = latency_timer("/dev/ttyUSB0", sysfs_root=tmp_path)
    assert timer is not None and timer.ms == 16 and timer.too_high
    advice = timer.advice()
    assert f"echo 1 | sudo tee {attr}" in advice and 'ATTR{latency_timer}="1"' in advice


def test_latency_timer_follows_symlinks(tmp_path: Path) -> None:
    _fake_sysfs(tmp_path, "ttyUSB3", "1")
    dev = tmp_path / "dev"
    dev.mkdir()
    (dev / "ttyUSB3").touch()
    link = dev / "usb-FTDI_FT232R_USB_UART_A50285BI-if00-port0"
    link.symlink_to(dev / "ttyUSB3")
    timer = latency_timer(str(link), sysfs_root=tmp_path)
    assert timer is not None and timer.device == "ttyUSB3" and not timer.too_high


def test_no_latency_timer_on_other_adapters(tmp_path: Path) -> None:
    (tmp_path / "bus").mkdir()
    assert latency_timer("/dev/ttyACM0", sysfs_root=tmp_path) is None


def test_open_bus_warns_about_a_slow_latency_timer(
    pty: tuple[int, SerialTransport], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import smhw.drivers.connect as connect
    from smhw.drivers import LatencyWarning, open_bus

    _, transport = pty
    _fake_sysfs(tmp_path, os.path.basename(transport.name), "16")
    monkeypatch.setattr(connect, "latency_timer", lambda port: latency_timer(port, sysfs_root=tmp_path))
    transport.close()  # open_bus opens the port itself
    with pytest.warns(LatencyWarning, match=r"latency timer of \w+ is 16 ms.*set it to 1 ms"):
        bus = open_bus(f"dynamixel://{transport.name}?baud=57600")
    try:
        assert bus.port.latency_ms == 16.0  # and the deadlines allow for it
    finally:
        bus.close()
