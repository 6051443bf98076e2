"""Scanning ports for servos and diagnosing them, in process (the pty suite repeats it for real)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from smhw.cli import main
from smhw.drivers import open_bus
from smhw.drivers.doctor import Finding, check_port, diagnose
from smhw.drivers.scanning import flavors, parse_bauds, parse_ids, scan
from smhw.servos import get_model
from smhw.sim import SimBus, make_servo, sim_bus

ALL = flavors("all", "all")


def _two_baud_bus() -> SimBus:
    """Servos 1, 2 at 57600 bps, servo 7 at 1 Mbps, on one wire."""
    x = get_model("xl430-w250")
    y = get_model("xl330-m288")
    servos = [
        make_servo(x, 1, registers={"baud_rate": x.baud_value(57600)}),
        make_servo(y, 2, registers={"baud_rate": y.baud_value(57600)}),
        make_servo(x, 7, registers={"baud_rate": x.baud_value(1_000_000), "return_delay_time": 0}),
    ]
    return SimBus(servos, baudrate=1_000_000)


def test_scan_finds_every_servo_at_its_baud() -> None:
    sim = _two_baud_bus()
    found = scan(sim.transport(), ALL, None, parse_ids("0-10"))
    got = sorted((f.info.id, f.info.model_name, f.info.firmware, f.info.baud, f.info.protocol) for f in found)
    assert got == [
        (1, "xl430-w250", 46, 57600, "dxl2"),
        (2, "xl330-m288", 46, 57600, "dxl2"),
        (7, "xl430-w250", 46, 1_000_000, "dxl2"),
    ]
    one = next(f for f in found if f.info.id == 2)
    assert one.position == 2048 and one.voltage == 5.0 and one.temperature == 25.0 and one.error is None


def test_scan_feetech_and_no_echoes_from_protocol_1() -> None:
    sim = sim_bus({1: "sts3215", 5: "scs0009"}, baudrate=500_000)
    found = scan(sim.transport(), ALL, None, parse_ids("0-8"))
    assert sorted((f.info.id, f.info.model_name, f.info.firmware_text, f.info.baud) for f in found) == [
        (1, "sts3215", "3.6", 500_000),
        (5, "scs0009", "1.0", 500_000),
    ]


def test_scan_restores_the_bus_baud_and_remembers_only_servos_at_it() -> None:
    sim = _two_baud_bus()
    bus = open_bus(sim)
    hits = bus.scan(range(10), bus.supported_bauds())
    assert len(hits) == 3 and bus.baudrate == 1_000_000
    assert sorted(bus.servos) == [7]


def test_id_and_baud_lists() -> None:
    assert parse_ids("1-3,7") == [1, 2, 3, 7]
    assert parse_bauds("all") is None and parse_bauds("57600,1000000") == [57600, 1_000_000]
    with pytest.raises(Exception, match="must lie within 0-253"):
        parse_ids("5-300")


# -- doctor --------------------------------------------------------------------------------------


def _levels(findings: list[Finding], check: str) -> list[str]:
    return [f.level for f in findings if f.check == check]


def test_doctor_healthy_bus() -> None:
    sim = sim_bus({1: "xl430-w250", 2: "xl430-w250"}, baudrate=1_000_000)
    findings = diagnose(sim.transport(), flavors("dynamixel"), 1_000_000, parse_ids("0-5"))
    assert all(f.level == "ok" for f in findings), findings


def test_doctor_servo_at_an_unexpected_baud() -> None:
    findings = diagnose(_two_baud_bus().transport(), flavors("dynamixel"), 1_000_000, parse_ids("0-10"))
    baud = [f for f in findings if f.check == "baud"]
    assert [f.servo for f in baud] == [1, 2]
    assert "servo 1 (xl430-w250, dynamixel) answers at 57600 bps, not 1000000" in baud[0].message
    assert "set its baud_rate register to 3" in baud[0].message


def test_doctor_duplicate_id() -> None:
    sim = sim_bus({1: "xl430-w250", 2: "xl430-w250", 3: "xl430-w250"}, baudrate=1_000_000)
    open_bus(sim).write(3, "id", 2)  # the classic mistake: two servos left at one ID
    findings = diagnose(sim.transport(), flavors("dynamixel"), 1_000_000, parse_ids("0-5"))
    dup = [f for f in findings if f.check == "duplicate id"]
    assert [f.servo for f in dup] == [2] and "two servos probably share ID 2" in dup[0].message


def test_count_replies_sees_collisions() -> None:
    sim = sim_bus({1: "xl430-w250", 2: "xl430-w250"}, baudrate=1_000_000)
    bus = open_bus(sim)
    assert bus.count_replies(1) == (1, 0)
    bus.write(2, "id", 1)
    assert bus.count_replies(1) == (0, 1)  # both answer at once: the wire carries garbage


@pytest.mark.parametrize("model", ["xl430-w250", "sts3215"])
def test_a_shared_id_hides_from_the_scan_but_not_from_the_doctor(model: str) -> None:
    """On real wires two servos at one ID garble each other: the scan identifies neither, and the
    doctor finds the ID by pinging the ones the scan did not find."""
    sim = sim_bus({1: model, 2: model, 3: model}, baudrate=1_000_000)
    open_bus(sim).write(3, "id", 2)
    family = "dynamixel" if model.startswith("xl") else "feetech"
    found = scan(sim.transport(), flavors(family), [1_000_000], parse_ids("0-5"))
    assert [f.info.id for f in found] == [1]
    findings = diagnose(sim.transport(), flavors(family), 1_000_000, parse_ids("0-5"))
    dup = [f for f in findings if f.check == "duplicate id"]
    assert [f.servo for f in dup] == [2] and "replies arrive garbled" in dup[0].message


def test_doctor_voltage_temperature_and_alarms() -> None:
    x = get_model("xl430-w250")
    hot = make_servo(x, 1, ambient=76.0)  # limit 72 °C
    warm = make_servo(x, 2, ambient=69.0)  # within 5 °C of it
    low = make_servo(x, 3, voltage=5.0)  # limits 6.0-14.0 V
    sim = SimBus([hot, warm, low], baudrate=57600)
    findings = diagnose(sim.transport(), flavors("dynamixel"), 57600, parse_ids("0-5"))
    temps = {f.servo: (f.level, f.message) for f in findings if f.check == "temperature"}
    assert temps[1][0] == "error" and "76 °C is at or above its limit of 72 °C" in temps[1][1]
    assert temps[2][0] == "warning" and "within 5 °C of its limit" in temps[2][1]
    volts = [f for f in findings if f.check == "voltage"]
    assert [f.servo for f in volts] == [3]
    assert "supply 5.0 V is outside its limits 6.0-14.0 V; use a 11.1 V supply" in volts[0].message
    alarms = {f.servo: f.message for f in findings if f.check == "alarm"}
    assert "input voltage" in alarms[3] and "overheating" in alarms[1]


def test_doctor_port_checks(tmp_path: Path) -> None:
    missing = check_port("/dev/ttyNOPE7")
    assert (
        _levels(missing, "port") == ["error"]
        and "does not exist; ports on this machine" in missing[0].message
    )
    master, slave = os.openpty()
    name = os.ttyname(slave)
    try:
        attr = tmp_path / "bus" / "usb-serial" / "devices" / os.path.basename(name) / "latency_timer"
        attr.parent.mkdir(parents=True)
        attr.write_text("16\n")
        found = check_port(name, sysfs_root=tmp_path)
        assert _levels(found, "port") == ["ok"] and _levels(found, "latency") == ["warning"]
        assert "latency timer" in found[1].message and "set it to 1 ms" in found[1].message
        findings = diagnose(name, flavors("feetech"), 1_000_000, [1], bauds=[1_000_000], sysfs_root=tmp_path)
        assert _levels(findings, "servos") == ["error"]  # nothing on the other end of this pty
    finally:
        os.close(slave)
        os.close(master)


# -- the CLI -------------------------------------------------------------------------------------

URL = "sim://?servo=1:xl430-w250&servo=2:xl330-m288&baud=57600"


def test_cli_scan_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scan", "--port", URL, "--baud", "all", "--ids", "0-5", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["id"], r["model"], r["firmware"], r["baud"]) for r in rows] == [
        (1, "xl430-w250", "46", 57600),
        (2, "xl330-m288", "46", 57600),
    ]


def test_cli_scan_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scan", "--port", URL, "--baud", "57600", "--ids", "0-5", "--driver", "dynamixel"]) == 0
    out = capsys.readouterr().out
    assert "xl330-m288" in out and "57600" in out and "5.0 V" in out and "25 °C" in out


def test_cli_scan_nothing_found(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scan", "--port", URL, "--baud", "1000000", "--ids", "0-3", "--driver", "feetech"]) == 1
    assert "no servo answered" in capsys.readouterr().err


def test_cli_doctor(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["doctor", "--port", URL, "--baud", "57600", "--ids", "0-5", "--driver", "dynamixel"]) == 0
    assert "2 servo(s) answer at 57600 bps" in capsys.readouterr().out
    assert main(["doctor", "--port", "/dev/ttyNOPE3", "--json"]) == 1
    (finding,) = json.loads(capsys.readouterr().out)
    assert finding["level"] == "error" and "does not exist" in finding["message"]


def test_cli_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scan", "--port", URL, "--ids", "x"]) == 2
    assert "--ids: 'x' is not an ID" in capsys.readouterr().err
    assert main(["scan", "--port", URL, "--driver", "nope"]) == 2
    assert "unknown driver 'nope'" in capsys.readouterr().err


def test_doctor_with_every_servo_at_another_baud_is_an_error() -> None:
    """The bus cannot be used at the rate asked for: an error (exit 1), each servo with its fix."""
    x = get_model("xl430-w250")
    sim = SimBus([make_servo(x, 1, registers={"baud_rate": x.baud_value(57600)})], baudrate=57600)
    findings = diagnose(sim.transport(), flavors("dynamixel"), 1_000_000, parse_ids("0-3"))
    assert _levels(findings, "servos") == ["error"]
    (baud,) = [f for f in findings if f.check == "baud"]
    assert (
        "set its baud_rate register to 3 (= 1000000 bps; write it at 57600 bps, torque off)" in baud.message
    )
