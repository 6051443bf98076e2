"""CsvRecorder when the file cannot be written: a clear RecordingError, never a half row."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from smhw.model.recording import CsvRecorder, RecordingError


def test_a_recording_that_cannot_start_says_so() -> None:
    with pytest.raises(RecordingError, match=r"/dev/full: cannot write the recording .*nothing was recorded"):
        CsvRecorder("/dev/full", ["t", "x"])


def test_after_a_failed_write_every_write_fails_the_same_way(tmp_path: Path) -> None:
    """A caller that writes its last batch in a ``finally`` (``smhw walk``) gets the recording's
    error again, not 'I/O operation on closed file'."""
    path = tmp_path / "r.csv"
    rec = CsvRecorder(path, ["t", "x"])
    rec.write(np.array([[0.0, 1.0], [0.01, 2.0]]))
    full = os.open("/dev/full", os.O_WRONLY)  # from now on the recorder writes to a full device
    os.dup2(full, rec._file.fileno())  # that cannot be cut back either (as a drive that is gone)
    os.close(full)
    says = r"No space left on device.*2 rows were written before it"
    with pytest.raises(RecordingError, match=says) as first:
        rec.write(np.array([[0.02, 3.0]]))
    with pytest.raises(RecordingError) as again:
        rec.write(np.array([[0.03, 4.0]]))
    assert str(again.value) == str(first.value)
    rec.close()
    assert rec.rows == 2
    assert path.read_text() == "t,x\n0,1\n0.01,2\n"  # what was written before stays
