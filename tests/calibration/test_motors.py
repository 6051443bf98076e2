"""``smhw setup-motors``: one motor at a time, both vendors, with the test connecting simulated
factory-new motors (and the wrong ones) as a person would."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pytest

from smhw.calibration.motors import Job, MotorSetup, SetupError, factory_bus, run_setup
from smhw.calibration.problems import CalibrationError
from smhw.calibration.puppet import load_uncalibrated
from smhw.cli import main
from smhw.drivers import open_bus
from smhw.servos import get_model
from smhw.sim import SimBus, SimServo, make_servo

from .conftest import CONFIGS

SO101 = CONFIGS / "so101.toml"
KOCH = CONFIGS / "koch.toml"


def connect(sim: SimBus, *servos: SimServo) -> None:
    """Unplug everything from the adapter and plug in exactly these motors."""
    now = sim.clock.now()
    for s in servos:
        s.t = max(s.t, now)
    sim.servos[:] = list(servos)


def new(model: str, servo_id: int = 1, **registers: int) -> SimServo:
    return make_servo(get_model(model), servo_id, registers=registers)


@pytest.mark.parametrize("config", [SO101, KOCH], ids=["feetech", "dynamixel"])
def test_every_motor_gets_its_id_and_baud(config: Path) -> None:
    puppet = load_uncalibrated(config)
    sim = factory_bus(puppet.servos[0].model)
    setup = MotorSetup(puppet, "arm", sim.transport())
    motors: dict[str, SimServo] = {}
    order = []
    while (job := setup.next) is not None:
        order.append(job.name)
        motors[job.name] = new(job.servo.model.name)
        connect(sim, motors[job.name])
        found = setup.probe()
        assert (found.info.id, found.info.model_name) == (1, job.servo.model.name)
        result = setup.assign(found)
        assert result.job is job
    if config == SO101:  # ID 1 at 1 Mbps is what a new STS3215 has: that joint goes last
        assert order[-1] == "shoulder_pan"
    for s in puppet.servos:
        m = motors[s.name]
        m.power_on(sim.clock.now())  # what was written survives a power cycle
        assert m.id == s.id
        assert s.model.baud_rates[m.get(s.model.roles["baud_rate"])] == 1_000_000
    # all of them in one chain now answer at their own IDs
    connect(sim, *motors.values())
    sim.advance(0.1)  # they have booted
    bus = open_bus(sim, baud=1_000_000)
    assert sorted(bus.broadcast_ping()) == [1, 2, 3, 4, 5, 6]


def _setup(config: Path, joints: Sequence[str] | None = None) -> tuple[MotorSetup, SimBus]:
    puppet = load_uncalibrated(config)
    sim = factory_bus(puppet.servos[0].model)
    return MotorSetup(puppet, "arm", sim.transport(), joints=joints), sim


def test_two_motors_connected_are_refused() -> None:
    setup, sim = _setup(KOCH)
    connect(sim, new("xl430-w250"), new("xl430-w250", 7))
    with pytest.raises(
        SetupError, match=r"2 servos answer \(ID 1 xl430-w250 at 57600 bps; ID 7 .*connect only one"
    ):
        setup.probe()


def test_two_new_motors_sharing_an_id_are_refused() -> None:
    setup, sim = _setup(SO101)
    connect(sim, new("sts3215"), new("sts3215"))
    with pytest.raises(SetupError, match="connect only one motor at a time"):
        setup.probe()


def test_no_motor_gives_a_diagnosis() -> None:
    setup, sim = _setup(KOCH)
    sim.servos[0].unplug(sim.clock.now())
    with pytest.raises(
        SetupError, match=r"no servo answered .* at any baud rate \(4500000, .*9600\)\. Check .*powered"
    ):
        setup.probe()


def test_motor_at_an_unusual_baud_and_id_is_found() -> None:
    setup, sim = _setup(KOCH)
    connect(sim, new("xl430-w250", 9, baud_rate=2))  # 115200 bps, ID 9: someone's old setup
    found = setup.probe()
    assert (found.info.id, found.info.baud) == (9, 115200)
    result = setup.assign(found)
    assert result.changed == ("id 9 -> 1", "baud 115200 -> 1000000")


def test_wrong_model_is_refused() -> None:
    setup, sim = _setup(KOCH)
    connect(sim, new("xl330-m288"))
    with pytest.raises(SetupError, match="is a xl330-m288, but shoulder_pan needs a xl430-w250"):
        setup.assign(setup.probe())
    assert sim.servos[0].id == 1  # nothing written


def test_a_motor_set_up_before_is_not_renumbered() -> None:
    setup, sim = _setup(KOCH)
    first = new("xl430-w250")
    connect(sim, first)
    setup.assign(setup.probe())  # shoulder_pan: ID 1 at 1 Mbps
    connect(sim, first)  # the same motor again instead of the shoulder_lift one
    with pytest.raises(
        SetupError, match=r"already set up as shoulder_pan .* Connect the shoulder_lift motor"
    ):
        setup.assign(setup.probe())
    assert first.id == 1
    assert setup.next is not None and setup.next.name == "shoulder_lift"


def test_one_replacement_motor() -> None:
    setup, sim = _setup(KOCH, joints=["wrist_roll"])
    assert [j.name for j in setup.jobs] == ["wrist_roll"]
    connect(sim, new("xl330-m288"))
    assert setup.assign(setup.probe()).changed == ("id 1 -> 5", "baud 57600 -> 1000000")


def test_run_setup_retries_after_a_wrong_motor_and_says_what_happened() -> None:
    setup, sim = _setup(KOCH, joints=["shoulder_pan", "shoulder_lift"])
    plugged = iter([new("xl330-m288"), new("xl430-w250"), new("xl430-w250")])
    seen: list[str] = []

    def plug(job: Job) -> None:
        seen.append(f"connect {job.name}")
        connect(sim, next(plugged))

    def show(job: Job, found: object, result: object, error: SetupError | None) -> None:
        seen.append(f"{job.name}: {'error' if error else 'ok'}")

    done = run_setup(setup, plug, show, retries=1)
    assert [r.job.name for r in done] == ["shoulder_pan", "shoulder_lift"]
    assert seen == [
        "connect shoulder_pan",
        "shoulder_pan: error",
        "connect shoulder_pan",
        "shoulder_pan: ok",
        "connect shoulder_lift",
        "shoulder_lift: ok",
    ]
    setup, sim = _setup(KOCH)
    with pytest.raises(CalibrationError, match=r"setup stopped at shoulder_pan .*; no motor was changed"):
        run_setup(setup, lambda job: connect(sim, new("xl330-m288")), show, retries=0)


@pytest.mark.parametrize("config", [SO101, KOCH], ids=["feetech", "dynamixel"])
def test_cli_on_simulated_new_motors(config: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["setup-motors", str(config), "--port", "sim"]) == 0
    out, err = capsys.readouterr()
    assert "All 6 motor(s) of bus 'arm' are set up" in out
    assert "1/6" in err and "6/6" in err and "found ID 1" in err


def test_cli_refuses_unknown_bus_and_joint(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["setup-motors", str(KOCH), "--port", "sim", "--bus", "left"]) == 2
    assert "no bus 'left'" in capsys.readouterr().err
    assert main(["setup-motors", str(KOCH), "--port", "sim", "--joint", "elbow"]) == 2
    assert "'elbow' is neither a servo" in capsys.readouterr().err
