"""The range is the range step's alone, and the Calibrator's steps are called by name and in order:
a joint left out of the sweep was calibrated from the direction step's small move (its rest on the
range's edge, only a 'covers only 6%' warning); begin('refrence') failed with 'tuple.index(x): x
not in tuple' and sample() before start() returned {}."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from smhw.calibration.problems import CalibrationError
from smhw.calibration.puppet import load_uncalibrated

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
