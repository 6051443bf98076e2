"""``run_validation(..., only=...)`` from Python: one name is one study (``only="fitts"`` was split
into the unknown studies f, i, t, t, s), and the error names the argument, not the CLI's flag; and
metrics.settle_time refuses a radius that is no length (-1 returned inf silently)."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.errors import ConfigError
from smhw.validation import runner
from smhw.validation.base import Study, StudyContext, StudyResult

from ..conftest import HUMAN


def _quick(ctx: StudyContext) -> StudyResult:
    return StudyResult("quick", True, {"chains": [1, 100]}, {"chains": len(ctx.body.chains)})


def test_a_single_study_name_is_one_study(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runner, "STUDIES", [*runner.STUDIES, Study("quick", "a quick study", _quick)])
    assert runner.run_validation(HUMAN, tmp_path, only="quick", figures=False)["studies"] == ["quick"]
    assert runner.run_validation(HUMAN, tmp_path, only=("quick",), figures=False)["studies"] == ["quick"]


def test_an_unknown_study_is_named_under_only(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^only: unknown study 'fits'; there are reach, ") as err:
        runner.run_validation(HUMAN, tmp_path, only="fits")
    assert "--study" not in str(err.value)
    with pytest.raises(ConfigError, match=r"^only: unknown studies 'a', 'b'; "):
        runner.run_validation(HUMAN, tmp_path, only=["a", "b", "fitts"])


@pytest.mark.parametrize("radius", [-1.0, 0.0, float("nan"), float("inf")])
def test_settle_time_refuses_a_radius_that_is_no_length(radius: float) -> None:
    from smhw.motorlaws import MotorLawError
    from smhw.validation.metrics import settle_time

    with pytest.raises(MotorLawError, match=r"radius must be a finite length > 0"):
        settle_time([0.0, 1.0], [[1.0, 0.0], [0.0, 0.0]], [0.0, 0.0], radius)
    with pytest.raises(MotorLawError, match="one position per time"):
        settle_time([0.0, 1.0, 2.0], [[1.0, 0.0], [0.0, 0.0]], [0.0, 0.0], 0.1)
