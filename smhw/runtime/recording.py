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


def _format(n: int) -> str:
    return ",".join(["%.9g"] * n) + "\n"


class RuntimeRecorder(CsvRecorder):
    """Streams one row per cycle to a CSV file (the file handling is :class:`CsvRecorder`'s)."""

    def __init__(self, path: str | Path, body: Body, extra: Sequence[str] = ()) -> None:
        super().__init__(path, runtime_columns(body, extra))
        self._row_fmt = _format(len(self.columns))

    def write_cycle(
        self,
        model_row: NDArray[np.float64],
        measured: NDArray[np.float64],
        period: float,
        extra: Sequence[float] = (),
    ) -> None:
        """One cycle: the model's record row, measured joint angles (NaN: not read), the period."""
        values = (*model_row.tolist(), *measured.tolist(), period, *extra)
        if len(values) != len(self.columns):
            raise ValueError(f"a row needs {len(self.columns)} values, got {len(values)}")
        line = self._row_fmt % values
        if "nan" in line:  # empty cells for values not known this cycle ("nan" is no number's text)
            line = line.replace(",nan", ",")
        self._put(line)
        self.rows += 1
