"""The range is the range step's alone, and the Calibrator's steps are called by name and in order:
a joint left out of the sweep was calibrated from the direction step's small move (its rest on the
range's edge, only a 'covers only 6%' warning); begin('refrence') failed with 'tuple.index(x): x
not in tuple' and sample() before start() returned {}."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from smhw.calibration.flow import Calibrator, StepOrderError
from smhw.calibration.problems import CalibrationError
from smhw.calibration.puppet import load_uncalibrated
from smhw.errors import SmhwError

from .conftest import CONFIGS, Run, run_all, steps_doc

SO101 = CONFIGS / "so101.toml"


def test_a_joint_left_out_of_the_sweep_is_reported_and_nothing_is_written(
    tmp_path: Path, start_run: Callable[..., Run], write_steps: Callable[..., Path]
) -> None:
    puppet = load_uncalibrated(SO101)
    doc = steps_doc(puppet, {})
    del doc["step"][1]["hand"]["shoulder_pan"]  # the sweep forgets it; the direction step moves it
    run = start_run(SO101, write_steps(doc))
    with pytest.raises(CalibrationError) as exc:
        run_all(run, tmp_path / "cal.toml")
    text = str(exc.value)
    assert "1 problem(s)" in text and "shoulder_pan: its range is too small" in text
    assert not (tmp_path / "cal.toml").exists()


def test_a_misspelt_step_lists_the_steps(
    start_run: Callable[..., Run], write_steps: Callable[..., Path]
) -> None:
    run = start_run(SO101, write_steps(steps_doc(load_uncalibrated(SO101), {})))
    with pytest.raises(
        StepOrderError,
        match=r"unknown step 'refrence': the steps are reference, sweep, "
        r"direction, in that order; did you mean 'reference'\?",
    ) as exc:
        run.cal.begin("refrence")  # type: ignore[arg-type]
    assert isinstance(exc.value, SmhwError)


def test_sampling_before_start_or_before_a_step_is_refused(
    start_run: Callable[..., Run], write_steps: Callable[..., Path]
) -> None:
    run = start_run(SO101, write_steps(steps_doc(load_uncalibrated(SO101), {})))
    fresh = Calibrator(run.puppet, run.links)
    with pytest.raises(StepOrderError, match=r"sample\(\) before start\(\): call start\(\) first"):
        fresh.sample()
    with pytest.raises(StepOrderError, match=r"begin\('reference'\) before start\(\)"):
        fresh.begin("reference")
    with pytest.raises(StepOrderError, match=r"sample\(\) comes in a step: call begin\('reference'\) first"):
        run.cal.sample()
