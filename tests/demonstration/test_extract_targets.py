"""smhw extract-targets: few targets that make the model redo a recorded path within the error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from smhw.cli import main
from smhw.demonstration import extract_targets, path_from_recording
from smhw.errors import ConfigError
from smhw.model import kinematics
from smhw.model.targets import Target, load_targets
from smhw.viz.recording import Recording, read_recording, simulate

from ..conftest import HUMAN, human


def _min_jerk(p0: np.ndarray, p1: np.ndarray, seconds: float) -> np.ndarray:
    s = np.linspace(0, 1, round(seconds * 100) + 1)[1:]
    return p0 + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, p1 - p0)


def human_like_path() -> tuple[np.ndarray, np.ndarray]:
    """From rest: a reach, a straight move, an arc, back to rest; minimum-jerk timing, 100 Hz."""
    rest = kinematics.end_frame(human(), "right_arm", {c.name: c.rest for c in human().chains})[0]
    a = np.array([0.30, -0.20, -0.15])
    b, c = a + np.array([0.0, 0.15, 0.10]), a + np.array([0.1, 0.05, 0.10])
    s = np.linspace(0, 1, 61)[1:]
    f = 10 * s**3 - 15 * s**4 + 6 * s**5
    arc = b + np.outer(f, c - b) + np.outer(np.sin(np.pi * f), np.array([0.0, 0.0, 0.06]))
    parts = [
        np.repeat(rest[None], 31, 0),
        _min_jerk(rest, a, 0.9),
        np.repeat(a[None], 20, 0),
        _min_jerk(a, b, 0.6),
    ]
    parts += [arc, np.repeat(c[None], 20, 0), _min_jerk(c, rest, 0.9), np.repeat(rest[None], 30, 0)]
    x = np.vstack(parts)
    return np.arange(len(x)) / 100.0, x


def replay_path_error(targets: list[Target], t: np.ndarray, x: np.ndarray, lead: float = 0.0) -> float:
    """Independent check: largest distance from a recorded sample to the replay within 0.25 s of it."""
    rep = simulate(human(), targets, record_rate=100.0, duration=float(t[-1] - t[0] + lead) + 0.01)
    rx = rep.end_point("right_arm")
    rt = rep.t - lead
    worst = 0.0
    for ti, xi in zip(t - t[0], x, strict=True):
        near = (rt >= ti - 0.25) & (rt <= ti + 0.25)
        worst = max(worst, float(np.min(np.linalg.norm(rx[near] - xi, axis=1))))
    return worst


def test_a_csv_of_end_points_becomes_a_few_targets(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t, x = human_like_path()
    csv = tmp_path / "demo.csv"
    with csv.open("w") as f:
        f.write("t,right_arm.x,right_arm.y,right_arm.z\n")
        for ti, (a, b, c) in zip(t, x, strict=True):
            f.write(f"{ti:.3f},{a:.6f},{b:.6f},{c:.6f}\n")
    out = tmp_path / "demo.toml"
    code = main(
        [
            "extract-targets",
            str(csv),
            "--chain",
            "right_arm",
            "--config",
            str(HUMAN),
            "--max-error",
            "0.01",
            "-o",
            str(out),
        ]
    )
    msg = capsys.readouterr().out
    assert code == 0, msg
    assert "within 10.0 mm" in msg and "per second" in msg
    targets = load_targets(out, human())
    assert {tg.chain for tg in targets} == {"right_arm"}
    moving = float(np.count_nonzero(np.linalg.norm(np.gradient(x, t, axis=0), axis=1) > 0.01)) / 100.0
    assert len(targets) / moving < 4.0  # a handful per second, not a sampled curve
    assert replay_path_error(targets, t, x) <= 0.0101


def test_a_model_recording_is_redone_with_fewer_targets_than_made_it() -> None:
    centre = np.array([0.30, -0.18, -0.05])
    made = [Target("right_arm", 1.0, position=(0.30, -0.18, 0.0), tau=0.005)]
    for j in range(1, 25):
        th = 2 * math.pi * j / 8
        p = centre + np.array([0.0, -0.1 * math.sin(th), 0.05 * math.cos(th)])
        made.append(Target("right_arm", 1.5 + 0.1 * j, position=(p[0], p[1], p[2]), tau=2 * 0.04**2))
    rec = simulate(human(), made, record_rate=200.0, duration=5.0)
    result = extract_targets(rec.t, rec.end_point("right_arm"), human(), "right_arm", max_error=0.01)
    assert result.path_error <= 0.01
    assert len(result.targets) < len(made)
    assert replay_path_error(result.targets, rec.t, rec.end_point("right_arm")) <= 0.0101
    assert result.history[0][1] > result.path_error  # the inversion did the work, not the first guess


def _measured_only(rec: Recording, chain: str) -> Recording:
    """What a torque-off puppet moved by hand records: measured angles, with gaps; no end points."""
    cols = {f"{chain}.{j}.measured": col.copy() for j, col in rec.joints(chain).items()}
    for col in cols.values():
        col[1::3] = np.nan  # slow registers are read every few cycles
    return Recording(rec.t, cols)


def test_measured_joint_angles_give_the_path_by_kinematics() -> None:
    t, x = human_like_path()
    made = extract_targets(t, x, human(), "right_arm", max_error=0.01)
    played = simulate(human(), made.targets, record_rate=100.0, duration=float(t[-1]) + 0.01)
    puppet = _measured_only(played, "right_arm")
    path = path_from_recording(puppet, "right_arm", human())
    assert np.max(np.linalg.norm(path - played.end_point("right_arm"), axis=1)) < 0.002
    with pytest.raises(ConfigError, match="need the body config"):
        path_from_recording(puppet, "right_arm", None)


def test_bad_arguments_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "r.csv"
    csv.write_text(
        "t,right_arm.x,right_arm.y,right_arm.z\n" + "".join(f"{i / 100},0.1,-0.2,-0.3\n" for i in range(20))
    )
    assert (
        main(
            [
                "extract-targets",
                str(csv),
                "--chain",
                "tail",
                "--config",
                str(HUMAN),
                "-o",
                str(tmp_path / "o.toml"),
            ]
        )
        == 2
    )
    assert "no chain 'tail'" in capsys.readouterr().err
    rec = read_recording(csv)
    with pytest.raises(ConfigError, match="positive distance"):
        extract_targets(rec.t, rec.end_point("right_arm"), human(), "right_arm", max_error=0.0)


def test_extract_targets_never_writes_over_the_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "r.csv"
    text = "t,right_arm.x,right_arm.y,right_arm.z\n" + "".join(
        f"{i / 100},0.1,-0.2,-0.3\n" for i in range(20)
    )
    csv.write_text(text)
    args = ["extract-targets", str(csv), "--chain", "right_arm", "--config", str(HUMAN), "-o", str(csv)]
    assert main(args) == 2
    assert csv.read_text() == text
    assert "--output" in capsys.readouterr().err


def test_a_recording_cut_short_is_read_up_to_the_cut(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t, x = human_like_path()
    csv = tmp_path / "cut.csv"
    rows = "".join(f"{ti:.4f},{p[0]:.6f},{p[1]:.6f},{p[2]:.6f}\n" for ti, p in zip(t, x, strict=True))
    csv.write_text("t,right_arm.x,right_arm.y,right_arm.z\n" + rows + f"{t[-1] + 0.01:.4f},0.1")
    out = tmp_path / "o.toml"
    code = main(["extract-targets", str(csv), "--chain", "right_arm", "--config", str(HUMAN), "-o", str(out)])
    assert code in (0, 1) and out.exists()
    assert f"cut.csv:{len(t) + 2}: the last line is cut short" in capsys.readouterr().err


def test_a_recording_too_short_to_segment_is_an_error_not_a_traceback() -> None:
    t = np.arange(0, 0.065, 0.001)
    x = np.column_stack([0.1 + t, np.full_like(t, -0.2), np.full_like(t, -0.3)])
    with pytest.raises(ConfigError, match=r"lasts 0\.064 s: too short to segment"):
        extract_targets(t, x, human(), "right_arm")
