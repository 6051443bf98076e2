"""``smhw calibrate`` end to end on the simulator, and its refusals."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from smhw.calibration.data import load
from smhw.calibration.puppet import load_uncalibrated
from smhw.cli import main

from .conftest import CONFIGS, random_mounts, steps_doc, sweep_points

SO101 = str(CONFIGS / "so101.toml")


@pytest.fixture
def so101_steps(write_steps: Callable[..., Path]) -> Path:
    puppet = load_uncalibrated(SO101)
    return write_steps(steps_doc(puppet, random_mounts(puppet, seed=1)))


def _calibrate(*args: str) -> int:
    return main(["calibrate", SO101, "--bus", "sim", *args])


def test_scripted_calibration_on_the_simulator(
    so101_steps: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cal.toml"
    assert _calibrate("--non-interactive", "--steps", str(so101_steps), "--calibration", str(out)) == 0
    text = capsys.readouterr().out
    assert "Calibration of 6 servo(s) written to" in text and "shoulder_pan" in text
    assert set(load(out).servos) == {
        "shoulder_pan",
        "shoulder_lift",
        "elbow_flex",
        "wrist_flex",
        "wrist_roll",
        "gripper",
    }


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--non-interactive", "--steps", "{steps}"],
            "with --bus sim, name the file to write with --calibration",
        ),
        (["--calibration", "{out}"], "nobody can move the simulator's joints"),
        (["--non-interactive", "--calibration", "{out}"], "--non-interactive needs --steps FILE"),
        (["--steps", "{steps}", "--calibration", "{out}"], "--steps goes with --non-interactive"),
        (
            ["--joint", "elbow", "--calibration", "{out}", "--non-interactive", "--steps", "{steps}"],
            "'elbow' is neither a servo",
        ),
        (
            ["--joint", "elbow_flex", "--calibration", "{out}", "--non-interactive", "--steps", "{steps}"],
            "no calibration at",
        ),
        (["--check", "--calibration", "{out}"], "no calibration file at"),
    ],
)
def test_refusals(
    args: list[str], message: str, so101_steps: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cal.toml"
    filled = [a.format(steps=so101_steps, out=out) for a in args]
    assert _calibrate(*filled) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_steps_file_errors_name_file_line_and_key(
    write_steps: Callable[..., Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    puppet = load_uncalibrated(SO101)
    doc = steps_doc(puppet, {})
    doc["step"][1]["hand"]["elbow"] = [0.1]
    bad = write_steps(doc)
    assert (
        _calibrate("--non-interactive", "--steps", str(bad), "--calibration", str(tmp_path / "c.toml")) == 2
    )
    err = capsys.readouterr().err
    assert f"{bad}:" in err and "step[1].hand.elbow" in err and "so101 has no servo 'elbow'" in err

    doc = steps_doc(puppet, {})
    doc["step"] = [doc["step"][1], doc["step"][0], doc["step"][2]]
    bad = write_steps(doc, "order.toml")
    assert (
        _calibrate("--non-interactive", "--steps", str(bad), "--calibration", str(tmp_path / "c.toml")) == 2
    )
    assert "step[0].do: 'sweep' cannot come here" in capsys.readouterr().err

    doc = steps_doc(puppet, {"wrist_roll": {"homing_offset": 3000}})
    bad = write_steps(doc, "offset.toml")
    assert (
        _calibrate("--non-interactive", "--steps", str(bad), "--calibration", str(tmp_path / "c.toml")) == 2
    )
    assert (
        "sim.servos.wrist_roll.homing_offset: sts3215 homing_offset must be within -2047..2047"
        in capsys.readouterr().err
    )


def test_hand_steps_need_the_simulator(
    so101_steps: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        [
            "calibrate",
            SO101,
            "--bus",
            "sim://?servo=1:sts3215&servo=2:sts3215&servo=3:sts3215&servo=4:sts3215&servo=5:sts3215&servo=6:sts3215",
            "--non-interactive",
            "--steps",
            str(so101_steps),
            "--calibration",
            str(tmp_path / "c.toml"),
        ]
    )
    assert code == 2
    assert "hand, unplug and [sim] need --bus sim" in capsys.readouterr().err


def test_existing_file_is_never_silently_replaced(
    so101_steps: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cal.toml"
    out.write_text("format = 1\npuppet = \n")  # corrupted
    args = ["--non-interactive", "--steps", str(so101_steps), "--calibration", str(out)]
    assert _calibrate(*args) == 2
    err = capsys.readouterr().err
    assert "cannot be used" in err and f"{out}:2" in err and "--overwrite" in err
    assert out.read_text() == "format = 1\npuppet = \n"
    assert _calibrate(*args, "--overwrite") == 0
    assert (tmp_path / "cal.toml.bak").read_text() == "format = 1\npuppet = \n"
    load(out)

    koch = tmp_path / "koch.toml"  # a valid file of another puppet
    text = out.read_text().replace('puppet = "so101"', 'puppet = "koch"')
    koch.write_text(text)
    assert _calibrate("--non-interactive", "--steps", str(so101_steps), "--calibration", str(koch)) == 2
    assert "this calibration is of puppet 'koch', not 'so101'" in capsys.readouterr().err
    assert koch.read_text() == text


def test_check_and_apply(so101_steps: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cal.toml"
    assert _calibrate("--non-interactive", "--steps", str(so101_steps), "--calibration", str(out)) == 0
    capsys.readouterr()
    # a fresh simulated puppet has factory EEPROM: --check lists every difference and fails
    assert _calibrate("--check", "--calibration", str(out)) == 1
    table = capsys.readouterr().out
    assert "homing_offset" in table and "min_angle_limit" in table and "error" in table
    # --apply --yes writes them (on this simulated puppet, built fresh for the command)
    assert _calibrate("--apply", "--yes", "--calibration", str(out)) == 0
    assert "the servos now match" in capsys.readouterr().out


def test_one_joint_again(so101_steps: Path, tmp_path: Path, write_steps: Callable[..., Path]) -> None:
    out = tmp_path / "cal.toml"
    assert _calibrate("--non-interactive", "--steps", str(so101_steps), "--calibration", str(out)) == 0
    first = load(out)
    puppet = load_uncalibrated(SO101)
    one = write_steps(steps_doc(puppet, {"gripper": {"zero": 1000}}, names=["gripper"]), "gripper.toml")
    args = ["--joint", "gripper.gripper", "--non-interactive", "--steps", str(one), "--calibration", str(out)]
    assert _calibrate(*args) == 0
    second = load(out)
    assert {n: c for n, c in second.servos.items() if n != "gripper"} == {
        n: c for n, c in first.servos.items() if n != "gripper"
    }
    assert second.servos["gripper"] != first.servos["gripper"]
    a, b, _ = sweep_points(puppet, puppet.servo("gripper"))
    centre = 1000 + (a + b) / 2 / puppet.servo("gripper").model.position_scale  # shaft ticks
    assert second.servos["gripper"].homing_offset == pytest.approx(centre - 2048, abs=3)
