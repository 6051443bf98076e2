"""The runtime's CSV recording: the columns of ``smhw generate``, then measured angles and the period.

Columns (names from :mod:`smhw.model.recording`, defined there once): ``t``, ``<chain>.x|y|z``,
``<chain>.<joint>`` (the model's filtered output, rad), then ``<chain>.<joint>.measured`` (rad,
from the servos' Present Position; empty when that joint was not read in that cycle, always empty
for virtual joints), ``period`` (s, the cycle's actual period), then any extra columns a cycle hook
adds. One row per cycle, handed to the OS at once (the file is unbuffered), so Ctrl-C, a fault or
a kill loses at most the cycle in progress.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from smhw.model.chains import Body
from smhw.model.recording import CsvRecorder, joint_columns, model_columns

MEASURED = ".measured"


def runtime_columns(body: Body, extra: Sequence[str] = ()) -> list[str]:
    return [*model_columns(body), *joint_columns(body, MEASURED), "period", *extra]


class RuntimeRecorder(CsvRecorder):
    """Streams one row per cycle to a CSV file (the file handling is :class:`CsvRecorder`'s).

    ``driven`` marks the joints that can have a measured angle (a servo drives them): the other
    joints' measured cells are always empty, so they are left out of the row's format (their
    values are not formatted, only to be emptied again)."""

    def __init__(
        self,
        path: str | Path,
        body: Body,
        extra: Sequence[str] = (),
        driven: NDArray[np.bool_] | None = None,
    ) -> None:
        n_joints = len(joint_columns(body))
        shown = [True] * n_joints if driven is None else [bool(m) for m in driven]
        if len(shown) != n_joints:
            raise ValueError(f"driven marks {len(shown)} joints, the body has {n_joints}")
        super().__init__(path, runtime_columns(body, extra))
        self._shown = None if all(shown) else np.flatnonzero(shown)
        """Indices of the measured angles the row holds (None: all)."""
        cells = ["%.9g"] * len(model_columns(body)) + ["%.9g" if m else "" for m in shown]
        self._row_fmt = ",".join([*cells, *["%.9g"] * (1 + len(extra))]) + "\n"

    def write_cycle(
        self,
        model_row: NDArray[np.float64],
        measured: NDArray[np.float64],
        period: float,
        extra: Sequence[float] = (),
    ) -> None:
        """One cycle: the model's record row, measured joint angles (NaN: not read), the period."""
        if len(model_row) + len(measured) + 1 + len(extra) != len(self.columns):
            n = len(model_row) + len(measured) + 1 + len(extra)
            raise ValueError(f"a row needs {len(self.columns)} values, got {n}")
        shown = measured if self._shown is None else measured[self._shown]
        line = self._row_fmt % (*model_row.tolist(), *shown.tolist(), period, *extra)
        if "nan" in line:  # empty cells for values not known this cycle ("nan" is no number's text)
            line = line.replace(",nan", ",")
        self._put(line)
        self.rows += 1
