"""``smhw walk``'s checks and reports: outputs never replace inputs, --set goes through the flags'
checks, --rate's lower bound, a stuck run says what it waits for, Ctrl-C keeps what ran."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smhw.cli import main

from .conftest import HUMAN, WALK

SMHW = Path(sys.executable).parent / "smhw"


@pytest.mark.parametrize("which", ["program", "config", "world"])
def test_record_never_replaces_an_input(
    which: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    program = tmp_path / "walk.smp"
    shutil.copy(WALK, program)
    config = tmp_path / "human.toml"
    shutil.copy(HUMAN, config)
    world = tmp_path / "flat.world.toml"
    world.write_text("version = 1\n")
    target = {"program": program, "config": config, "world": world}[which]
    before = target.read_bytes()
    args = ["walk", str(config), "--program", str(program), "--world", str(world), "--max-time", "1"]
    assert main([*args, "--record", str(target)]) == 2
    err = capsys.readouterr().err
    assert "--record" in err and "would overwrite it" in err
    assert target.read_bytes() == before


def test_plot_may_not_be_the_transitions_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = tmp_path / "w.csv"
    code = main(
        [
            "walk",
            "human",
            "--max-time",
            "1",
            "--record",
            str(rec),
            "--plot",
            str(tmp_path / "w.transitions.csv"),
        ]
    )
    assert code == 2
    assert "--plot" in capsys.readouterr().err
    assert not rec.exists()


def test_zero_steps_stands_up_and_stops(capsys: pytest.CaptureFixture[str]) -> None:
    # pace emits 'stop' at once: every machine must already be waiting for it
    assert main(["walk", "human", "--set", "steps=0", "--max-time", "5"]) == 0
    out = capsys.readouterr().out
    assert "(finished) without walking: no foot left the ground" in out and "steps" not in out


@pytest.mark.parametrize(
    ("args", "key", "says"),
    [
        (["--set", "speed=-1"], "--set speed", "within 0.2-3"),
        (["--set", "speed=0"], "--set speed", "within 0.2-3"),
        (["--speed", "5"], "--speed", "within 0.2-3"),
        (["--set", "steps=2.5"], "--set steps", "whole number"),
        (["--steps", "-1"], "--steps", "whole number"),
    ],
)
def test_set_is_checked_like_the_flags(
    args: list[str], key: str, says: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["walk", "human", *args, "--max-time", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{key}: must be" in err and says in err
    assert err.count("must be") == 1


def test_a_tune_error_names_the_parameter_set_from_outside(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    program = tmp_path / "p.smp"
    program.write_text(
        "param k = 2\ntune right_arm: gain_high = 10 * k, gain_low = 3 * k\n"
        "pose up: shoulder_flex = 60 deg\nmachine m:\n    reach right_arm up in 0.5 s until elapsed\n"
    )
    assert main(["walk", "human", "--program", str(program), "--set", "k=-1", "--max-time", "1"]) == 2
    err = capsys.readouterr().err
    assert "gain_high = -10" in err and "gain_low = -3" in err
    assert "set from outside the program" in err and "k = -1" in err


@pytest.mark.parametrize(("rate", "says"), [("0", "within (0, 10000]"), ("1", "too slow"), ("20", "48 Hz")])
def test_rate_must_give_the_shortest_target_a_few_cycles(
    rate: str, says: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["walk", "human", "--rate", rate, "--max-time", "1"]) == 2
    assert says in capsys.readouterr().err


def test_a_stuck_reach_is_reported_with_its_distance(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    program = tmp_path / "stuck.smp"  # the angle target 'up' keeps pulling against the position 'far'
    program.write_text(
        "pose up: shoulder_flex = 60 deg, elbow_flex = 1.2 rad\npose far at (0.30, -0.20, -0.10)\n"
        "machine arm:\n    reach right_arm up in 0.8 s until elapsed\n    reach right_arm far\n"
    )
    assert main(["walk", "human", "--program", str(program), "--max-time", "4"]) == 1
    out = capsys.readouterr().out
    assert "1 step" not in out and "2 targets sent" in out
    assert "still waiting:" in out and "arm: reach right_arm far" in out and "cm from its position" in out


def test_singular_counts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    program = tmp_path / "one.smp"
    program.write_text(
        "pose up: shoulder_flex = 60 deg\nmachine m:\n    reach right_arm up in 0.5 s until elapsed\n"
    )
    assert main(["walk", "human", "--program", str(program), "--max-time", "2"]) == 0
    out = capsys.readouterr().out
    assert "1 target sent" in out and "without walking" in out


def test_ctrl_c_keeps_the_transitions_and_reports(tmp_path: Path) -> None:
    rec = tmp_path / "int.csv"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [str(SMHW), "walk", "human", "--steps", "1000000", "--max-time", "100000", "--record", str(rec)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        deadline = time.monotonic() + 30
        while not (rec.exists() and rec.stat().st_size > 20_000) and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "(interrupted)" in out and "interrupted" in err
    legend = rec.with_suffix(".transitions.csv")
    assert legend.exists() and legend.read_text().startswith("t,machine,from,to,state,cause")
