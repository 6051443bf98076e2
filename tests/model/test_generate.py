"""``smhw generate``: the CSV the issue specifies, record rate, duration, and errors at the CLI."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from smhw.cli import main
from smhw.model.chains import Body
from smhw.model.controller import UnreachableTargetWarning
from smhw.model.generate import SETTLE, generate
from smhw.model.recording import joint_columns, model_columns
from smhw.model.targets import loads_targets
from tests.model.conftest import HUMAN
from tests.model.test_targets import EXAMPLE


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_generate_writes_the_specified_columns(
    tmp_path: Path, human: Body, capsys: pytest.CaptureFixture[str]
) -> None:
    targets = tmp_path / "t.toml"
    targets.write_text(EXAMPLE)
    out = tmp_path / "out.csv"
    assert (
        main(["generate", str(targets), "--config", str(HUMAN), "--record", str(out), "--record-rate", "100"])
        == 0
    )
    header, data = read_csv(out)
    cartesian = [c for c in human.chains if c.cartesian]
    assert header[0] == "t"
    assert header[1 : 1 + 3 * len(cartesian)] == [f"{c.name}.{a}" for c in cartesian for a in "xyz"]
    assert header[1 + 3 * len(cartesian) :] == [f"{c.name}.{j.name}" for c in human.chains for j in c.joints]
    assert "right_leg.knee_flex" in header and "right_hand.index_mcp_flex" in header
    # from the rest pose at t = 0 until the last target (1.6 s) plus settling, a row every 10 ticks
    duration = 1.6 + SETTLE
    np.testing.assert_allclose(data[:, 0], np.arange(0, round(duration * 100) + 1) / 100, atol=1e-9)
    assert data[0, header.index("right_arm.elbow_flex")] == pytest.approx(human.chain("right_arm").rest[3])
    # the arm ends on its last target, the index finger on its angles; the units are m and rad
    end = data[-1]
    x = [end[header.index(f"right_arm.{a}")] for a in "xyz"]
    np.testing.assert_allclose(x, [0.35, -0.05, -0.10], atol=2e-3)
    assert end[header.index("right_hand.index_mcp_flex")] == pytest.approx(1.2, abs=2e-3)
    assert end[header.index("right_hand.index_pip")] == pytest.approx(1.4, abs=2e-3)
    assert "ticks/s" in capsys.readouterr().out


def test_every_tick_by_default_and_duration(tmp_path: Path, human: Body) -> None:
    out = tmp_path / "out.csv"
    with pytest.warns(UnreachableTargetWarning, match="not reached by the end of the run"):
        result = generate(human, loads_targets(EXAMPLE, human), rate=500, duration=0.1, record=out)
    header, data = read_csv(out)
    assert header == model_columns(human)
    assert data.shape == (51, len(header)) and result.ticks == 50
    np.testing.assert_allclose(np.diff(data[:, 0]), 0.002)


def test_joint_column_naming_is_reusable(human: Body) -> None:
    assert joint_columns(human, ".measured")[:2] == [
        "right_arm.shoulder_flex.measured",
        "right_arm.shoulder_abd.measured",
    ]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--record-rate", "5000"], "--record-rate: 5000.0 Hz is above the control rate"),
        (
            ["--record-rate", "300"],
            "--record-rate: 300 Hz does not divide the control rate 1000 Hz (a row is written every k-th "
            "tick, k a whole number); the nearest rates that do: 333.333 Hz (every 3 ticks) and 250 Hz "
            "(every 4 ticks)",
        ),
        (["--duration", "-1"], "--duration: must be a positive"),
        (["--rate", "0"], "--rate: must be a positive"),
    ],
)
def test_bad_arguments(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], words: str
) -> None:
    targets = tmp_path / "t.toml"
    targets.write_text(EXAMPLE)
    assert main(["generate", str(targets), "--config", str(HUMAN), *args]) == 2
    assert words in capsys.readouterr().err


def test_bad_target_file_names_file_line_field(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    targets = tmp_path / "t.toml"
    targets.write_text(EXAMPLE.replace("tau = 0.005", "tau = -1"))
    out = tmp_path / "out.csv"
    assert main(["generate", str(targets), "--config", str(HUMAN), "--record", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{targets}:16: target[2].tau:" in err
    assert not out.exists()  # nothing half-written


def test_a_target_before_the_run_is_refused_not_blamed_on_duration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A lone target at t < 0 used to give a run of length 0, reported against --duration, which
    was never given."""
    targets = tmp_path / "t.toml"
    targets.write_text(
        'version = 1\n[[target]]\nchain = "right_arm"\nt = -1\nangles = { elbow_flex = 0.5 }\n'
    )
    out = tmp_path / "out.csv"
    assert main(["generate", str(targets), "--config", str(HUMAN), "--record", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{targets}:4: target[0].t: must be >= 0 s" in err
    assert "--duration" not in err
    assert not out.exists()


def test_unreached_target_warns_on_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    targets = tmp_path / "t.toml"
    targets.write_text('version = 1\n[[target]]\nchain = "left_arm"\nt = 0.2\nposition = [1.5, 0.3, 0.0]\n')
    assert main(["generate", str(targets), "--config", str(HUMAN)]) == 0
    err = capsys.readouterr().err
    assert "warning: left_arm target at t = 0.2 (line 2)" in err and "beyond its reach" in err
    assert "was not reached" in err


@pytest.mark.parametrize("which", ["targets", "config"])
def test_generate_never_records_over_its_inputs(
    tmp_path: Path, which: str, capsys: pytest.CaptureFixture[str]
) -> None:
    targets = tmp_path / "t.toml"
    targets.write_text(EXAMPLE)
    config = tmp_path / "body.toml"
    config.write_text(HUMAN.read_text())
    out = targets if which == "targets" else config
    before = out.read_text()
    assert main(["generate", str(targets), "--config", str(config), "--record", str(out)]) == 2
    assert out.read_text() == before
    err = capsys.readouterr().err
    assert "--record" in err and ("the targets" if which == "targets" else "the body config") in err


HOLD = """version = 1

[[target]]
chain = "right_arm"
t = 0.8
position = [0.3, -0.2, -0.25]
hold = 1.0

[[target]]
chain = "right_arm"
t = 1.0
position = [0.3, -0.2, -0.05]
"""


def test_the_default_run_lasts_until_a_movement_delayed_by_a_hold_is_over(human: Body) -> None:
    """A hold delays the next target (docs/targets.md): the arm rests at the first target until about
    2.4 s, so the last target's time plus its hold plus SETTLE (2.0 s) would cut its movement off."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", UnreachableTargetWarning)
        result = generate(human, loads_targets(HOLD, human), rate=500)
    assert result.duration > 1.0 + SETTLE + 1.0
    assert result.final["right_arm"].reached


def test_the_warning_says_why_the_last_target_was_not_reached(human: Body) -> None:
    with pytest.warns(UnreachableTargetWarning, match=r"ends at 2\.8 s, before the movement to it does"):
        generate(human, loads_targets(HOLD, human), rate=500, duration=2.8)
    far = (
        HOLD.split("[[target]]")[0]
        + '[[target]]\nchain = "right_arm"\nt = 0.5\nposition = [1.5, -0.2, 0.0]\n'
    )
    with pytest.warns(UnreachableTargetWarning) as caught:
        generate(human, loads_targets(far, human), rate=500)
    assert any("came to rest short of it: it is out of reach" in str(w.message) for w in caught)


PINNED = """version = 1
[[target]]
chain = "right_arm"
t = 1.0
angles = { shoulder_flex = 0.3, elbow_flex = 0.6 }
[[target]]
chain = "right_arm"
t = 2.5
position = [0.4596, -0.2569, 0.075]
"""


def test_the_warning_names_joints_an_earlier_angle_target_holds(human: Body) -> None:
    """The position alone is reached; after an angle target on its joints it is not, and the
    warning names those joints and that target instead of only blaming reach and limits."""
    alone = PINNED.split("[[target]]")
    result = generate(human, loads_targets(alone[0] + "[[target]]" + alone[2], human), rate=500)
    assert result.final["right_arm"].reached
    with pytest.warns(UnreachableTargetWarning) as caught:
        generate(human, loads_targets(PINNED, human), rate=500)
    (message,) = [str(w.message) for w in caught]
    assert "joints shoulder_flex, elbow_flex are held by the angle target at t = 1 s (line 2)" in message
    assert "leave them out of the angle targets" in message


def test_a_default_run_of_years_is_refused_before_it_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    targets = tmp_path / "big.toml"
    targets.write_text(
        'version = 1\n[[target]]\nchain = "right_arm"\nt = 1e9\nposition = [0.3, -0.2, -0.3]\n'
    )
    out = tmp_path / "big.csv"
    assert main(["generate", str(targets), "--config", str(HUMAN), "--record", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--duration" in err and "31.7 years" in err and "TB of CSV" in err
    assert not out.exists()


def test_a_long_run_says_how_long_it_is(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    targets = tmp_path / "t.toml"
    targets.write_text(EXAMPLE)
    args = ["generate", str(targets), "--config", str(HUMAN), "--duration", "61", "--rate", "100"]
    assert main(args) == 0
    assert "running 61 s of motion" in capsys.readouterr().err
