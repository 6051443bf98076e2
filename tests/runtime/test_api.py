"""The runtime as a Python library: what a caller gets wrong is a clear SmhwError, and nothing a
caller does leaves torque on or overwrites an input (audit 8's Python-API findings)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

import smhw.sim
from smhw.arguments import command_line
from smhw.errors import ConfigError, SmhwError
from smhw.model.config import body_files, load_body
from smhw.model.generate import generate
from smhw.model.targets import Target, load_targets
from smhw.runtime import CheckContext, CycleInfo, Finding, Puppet, Session, load_puppet, play, simulated_buses
from smhw.runtime.session import SessionError

from .conftest import ARM, REACH, SMHW, sims_for


def _torque(sims: dict, puppet: Puppet) -> list[int]:
    return [sims[s.bus].servo(s.id).get("torque_enable") for s in puppet.servos]


def _layered(folder: Path) -> Path:
    """The test arm as a puppet on a body built in two layers: puppet -> body.toml -> inner.toml."""
    text = ARM.read_text()
    body, _, puppet = text.partition("[buses.main]")
    (folder / "inner.toml").write_text(body)
    (folder / "body.toml").write_text('version = 1\nname = "mid"\nbase = "inner.toml"\n')
    path = folder / "arm.toml"
    path.write_text('version = 1\nname = "testarm"\nbase = "body.toml"\n\n[buses.main]' + puppet)
    return path


# ---- a recording never overwrites an input ----------------------------------------------------


def test_a_body_remembers_every_file_it_was_built_from(tmp_path: Path) -> None:
    path = _layered(tmp_path)
    puppet = load_puppet(path)
    assert body_files(puppet.body) == (path, tmp_path / "body.toml", tmp_path / "inner.toml")
    assert body_files(load_body(tmp_path / "body.toml")) == (tmp_path / "body.toml", tmp_path / "inner.toml")


def test_play_refuses_to_record_over_any_file_the_show_reads(tmp_path: Path, reach: list[Target]) -> None:
    path = _layered(tmp_path)
    puppet = load_puppet(path)
    show = tmp_path / "reach.toml"
    show.write_text(REACH.read_text())
    cal = tmp_path / "cal.toml"
    before = {p: p.read_bytes() for p in (path, tmp_path / "body.toml", tmp_path / "inner.toml", show)}
    for record, what in (
        (path, "is the puppet config"),
        (tmp_path / "body.toml", "is the base body config"),
        (tmp_path / "." / "inner.toml", "is the base body config 2"),
        (show, "is not a recording"),  # a show file the Python caller loaded: not a recording
    ):
        sims, goals = sims_for(puppet)
        with pytest.raises(ConfigError, match=what) as err:
            play(puppet, reach, sims, duration=0.2, record=record, handle_signals=False)
        assert "record: " in str(err.value) and "would overwrite it" in str(err.value)
        assert all(not g.values for g in goals.values())  # refused before any bus was used
    assert {p: p.read_bytes() for p in before} == before
    # the calibration file the puppet was loaded with is an input too
    cal.write_text("# a calibration\n")
    calibrated = dataclasses.replace(puppet, calibration_source=str(cal))
    with pytest.raises(ConfigError, match="is the calibration"):
        play(calibrated, reach, sims_for(puppet)[0], record=cal, handle_signals=False)
    assert cal.read_text() == "# a calibration\n"
    # the Session refuses as play does (torque was on: it ends torque-off)
    sims, _ = sims_for(puppet)
    session = Session(puppet, sims)
    session.start()
    with pytest.raises(ConfigError, match="is the base body config"):
        session.run(reach, duration=0.2, record=tmp_path / "body.toml")
    session.close()
    assert _torque(sims, puppet) == [0, 0, 0, 0]
    assert {p: p.read_bytes() for p in before} == before


def test_a_recording_may_replace_an_earlier_recording(
    tmp_path: Path, arm: Puppet, reach: list[Target]
) -> None:
    out = tmp_path / "show.csv"
    for _ in range(2):
        sims, _ = sims_for(arm)
        r = play(arm, reach, sims, duration=0.2, record=out, handle_signals=False)
        assert r.reason == "finished" and r.rows > 0
    assert out.read_text().startswith("t,")


def test_generate_refuses_to_record_over_its_body_config_or_targets(tmp_path: Path) -> None:
    path = _layered(tmp_path)
    body = load_body(tmp_path / "body.toml")
    targets_file = tmp_path / "reach.toml"
    targets_file.write_text(REACH.read_text())
    targets = load_targets(targets_file, body)
    for record, what in (
        (tmp_path / "body.toml", "is the body config"),
        (tmp_path / "inner.toml", "is the base body config"),
        (targets_file, "is not a recording"),
        (path, "is not a recording"),
    ):
        before = record.read_bytes()
        with pytest.raises(ConfigError, match=what):
            generate(body, targets, duration=0.1, record=record)
        assert record.read_bytes() == before
    out = tmp_path / "gen.csv"
    generate(body, targets, duration=2.5, record=out)
    generate(body, targets, duration=2.5, record=out)  # an earlier recording: replaced
    assert out.read_text().startswith("t,")


def test_smhw_generate_names_its_flag_for_a_base_body_config(tmp_path: Path) -> None:
    """The CLI names --record (Python's generate() names record=), for every file the body builds
    on, before anything is run."""
    _layered(tmp_path)
    targets_file = tmp_path / "reach.toml"
    targets_file.write_text(REACH.read_text())
    base = tmp_path / "inner.toml"
    before = base.read_bytes()
    done = subprocess.run(
        [SMHW, "generate", str(targets_file), "--config", str(tmp_path / "body.toml"), "--record", str(base)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert f"smhw generate: error: --record: {base} is the base body config" in done.stderr, done.stderr
    assert base.read_bytes() == before


# ---- torque-safe whatever the caller passes -----------------------------------------------------


def test_a_clock_of_the_wrong_kind_is_refused_before_torque(arm: Puppet, reach: list[Target]) -> None:
    sims, goals = sims_for(arm)
    with pytest.raises(ConfigError, match=r"clock: must be a smhw.runtime.Clock .*simulated bus's own clock"):
        play(arm, reach, sims, duration=0.2, clock=smhw.sim.VirtualClock(), handle_signals=False)  # type: ignore[arg-type]
    assert _torque(sims, arm) == [0, 0, 0, 0] and all(not g.values for g in goals.values())


def test_an_error_before_the_run_loop_still_ends_torque_off(
    arm: Puppet, reach: list[Target], monkeypatch: pytest.MonkeyPatch
) -> None:
    """start() turned torque on: an exception in run() before its loop (here: the GC pacer), or a
    Session closed without running, must turn it off again."""
    import smhw.runtime.session as session_module

    def broken(realtime: bool) -> None:
        raise RuntimeError("a bug before the loop")

    sims, _ = sims_for(arm)
    session = Session(arm, sims)
    session.start()
    assert _torque(sims, arm) == [1, 1, 1, 1]
    monkeypatch.setattr(session_module, "GcPacer", broken)
    with pytest.raises(RuntimeError, match="a bug before the loop"):
        session.run(reach, duration=0.2)
    assert _torque(sims, arm) == [0, 0, 0, 0]
    session.close()
    monkeypatch.undo()
    sims, _ = sims_for(arm)
    with Session(arm, sims) as s:
        s.start()
        assert _torque(sims, arm) == [1, 1, 1, 1]
    assert _torque(sims, arm) == [0, 0, 0, 0]  # started, never run: closing lets go


# ---- a Session runs one show ----------------------------------------------------------------


def test_a_session_runs_one_show(arm: Puppet, reach: list[Target]) -> None:
    sims, _ = sims_for(arm)
    s = Session(arm, sims)
    with pytest.raises(SessionError, match="start"):
        s.run(reach, duration=0.2)
    s.start()
    with pytest.raises(SessionError, match="a Session runs one show: make a new Session"):
        s.start()
    s.run(reach, duration=0.2)
    assert s.result(0.0).reason == "finished"
    with pytest.raises(SessionError, match="has run its show already; a Session runs one show"):
        s.run(reach, duration=0.2)
    s.close()
    for call in (s.start, lambda: s.run(reach, duration=0.2)):
        with pytest.raises(SessionError, match="closed; a Session runs one show: make a new Session"):
            call()
    assert issubclass(SessionError, SmhwError)


def test_play_takes_any_iterable_of_targets_once(arm: Puppet, reach: list[Target]) -> None:
    sims, _ = sims_for(arm)
    listed = play(arm, reach, sims, handle_signals=False)
    sims, _ = sims_for(arm)
    streamed = play(arm, (t for t in reach), sims, handle_signals=False)
    assert streamed.duration == listed.duration > 1.0 and streamed.show_time == listed.show_time


# ---- cycle hooks ------------------------------------------------------------------------------


class Hook:
    def __init__(self, columns: object, values: object) -> None:
        self.columns = columns
        self.values = values

    def __call__(self, info: CycleInfo) -> Sequence[float]:
        return self.values  # type: ignore[return-value]

    def __repr__(self) -> str:
        return "Hook()"


class NoColumns:
    def __call__(self, info: CycleInfo) -> Sequence[float]:
        return []


@pytest.mark.parametrize(
    ("hook", "message"),
    [
        (NoColumns(), "has no 'columns'"),
        (Hook("abc", [1, 2, 3]), "columns must be a sequence of column names"),
        (Hook(("t",), [1.0]), "column 't' is taken already by the recording"),
        (Hook(("arm.shoulder.measured",), [1.0]), "taken already by the recording"),
    ],
)
def test_hook_mistakes_are_found_before_torque(
    arm: Puppet, reach: list[Target], hook: object, message: str
) -> None:
    sims, goals = sims_for(arm)
    with pytest.raises(SmhwError, match=message):
        play(arm, reach, sims, duration=0.2, hooks=[hook], handle_signals=False)  # type: ignore[list-item]
    assert all(not g.values for g in goals.values())
    with pytest.raises(SmhwError, match="taken already by another hook"):
        play(arm, reach, sims, hooks=[Hook(("x",), [1]), Hook(("x",), [2])], handle_signals=False)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        (None, r"returned None; it must return one number per column \(1: x\)"),
        ([1.0, 2.0], "returned 2 values; it must return one number per column"),
        (["a"], "returned"),
    ],
)
def test_a_hook_returning_the_wrong_values_is_named_and_ends_torque_off(
    arm: Puppet, reach: list[Target], values: object, message: str
) -> None:
    sims, _ = sims_for(arm)
    with pytest.raises(SmhwError, match=r"cycle hook Hook\(\) " + message):
        play(arm, reach, sims, duration=0.2, hooks=[Hook(("x",), values)], handle_signals=False)
    assert _torque(sims, arm) == [0, 0, 0, 0]


# ---- arguments checked ------------------------------------------------------------------------


def test_stop_reasons_and_pace_are_checked(arm: Puppet, reach: list[Target]) -> None:
    sims, _ = sims_for(arm)
    with Session(arm, sims) as s:
        for bad in ("bogus", None):
            with pytest.raises(SmhwError, match="the reason must be one of 'finished', 'interrupted'"):
                s.request_stop(bad)  # type: ignore[arg-type]
        s.request_stop("finished")
    for pace in (-1.0, math.nan, math.inf, "fast"):
        sims, _ = sims_for(arm)
        with pytest.raises(ConfigError, match="pace: must be 0"):
            play(arm, reach, sims, pace=pace, handle_signals=False)  # type: ignore[arg-type]


def test_simulated_buses_check_start_angles_and_take_numpy_seeds(arm: Puppet) -> None:
    with pytest.raises(
        ConfigError, match=r"start_angles: testarm has no servo 'elbw'; did you mean 'elbow'\?"
    ):
        simulated_buses(arm, {"elbw": 0.5})
    with pytest.raises(ConfigError, match="start_angles: elbow: must be a finite servo angle"):
        simulated_buses(arm, {"elbow": math.nan})
    a = simulated_buses(arm, {"elbow": 0.5}, seed=np.int64(3))  # type: ignore[arg-type]
    b = simulated_buses(arm, {"elbow": 0.5}, seed=3)
    assert a["main"].servo(2).get("present_position") == b["main"].servo(2).get("present_position")
    with pytest.raises(ConfigError, match="seed: must be an integer"):
        simulated_buses(arm, seed=1.5)  # type: ignore[arg-type]


def test_a_check_reads_by_servo_name_and_findings_have_known_levels(arm: Puppet, reach: list[Target]) -> None:
    seen: list[int] = []

    def by_name(ctx: CheckContext) -> list[Finding]:
        seen.append(ctx.read("elbow", "present_input_voltage"))
        seen.append(ctx.read(arm.servo("elbow"), "present_input_voltage"))
        return []

    sims, _ = sims_for(arm)
    with Session(arm, sims, checks=[by_name]) as s:
        s.start()
        s.run(reach, duration=0.1)
    assert len(seen) == 2 and seen[0] == seen[1] > 0

    def unknown(ctx: CheckContext) -> list[Finding]:
        ctx.read("elbw", "present_input_voltage")
        return []

    sims, _ = sims_for(arm)
    with Session(arm, sims, checks=[unknown]) as s, pytest.raises(SmhwError, match="no servo 'elbw'"):
        s.start()
    with pytest.raises(SmhwError, match="level must be 'error' or 'warning', not 'fatal'"):
        Finding("fatal", None, "boom")  # type: ignore[arg-type]


# ---- errors name the Python parameters, the CLI's flags only on the command line --------------


def test_python_callers_see_parameter_names_the_command_line_its_flags(
    arm: Puppet, reach: list[Target], tmp_path: Path
) -> None:
    sims = lambda: sims_for(arm)[0]  # noqa: E731
    calls: list[tuple[str, Callable[[], object]]] = [
        ("duration: the show length must be at least 0 s", lambda: play(arm, reach, sims(), duration=-1)),
        ("rate: the cycle rate must be within 1..2000 Hz", lambda: Session(arm, sims(), rate=0.001)),
        ("priority: the real-time priority", lambda: Session(arm, sims(), priority=-1)),
        ("record: ", lambda: play(arm, reach, sims(), record=ARM)),
        ("buses: unknown bus 'b'", lambda: play(arm, reach, {**sims(), "b": "sim://"})),
        ("faults: 'drop@9:0.1': no servo 9", lambda: simulated_buses(arm, faults="drop@9:0.1")),
        ("seed: must be an integer", lambda: simulated_buses(arm, seed="x")),  # type: ignore[arg-type]
    ]
    for message, call in calls:
        with pytest.raises(ConfigError) as err:
            call()
        assert str(err.value).startswith(message) and "--" not in str(err.value), str(err.value)
        flag = "--bus" if message.startswith("buses") else "--" + message.split(":")[0]
        with command_line(), pytest.raises(ConfigError) as err:
            call()
        assert str(err.value).startswith(flag + ": " + message.partition(": ")[2]), str(err.value)
    with pytest.raises(ConfigError, match="give a length, or pace=1"):
        play(arm, reach, sims_for(arm)[0], duration=math.inf, handle_signals=False)
