"""The runtime's CSV rows: a virtual joint's measured cells are left out of the row's format."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smhw.runtime import load_puppet
from smhw.runtime.jointmap import JointMap
from smhw.runtime.recording import RuntimeRecorder

from .conftest import SIGNER


def test_leaving_the_virtual_joints_out_writes_the_same_bytes(tmp_path: Path) -> None:
    """The signer has virtual joints (wrist deviation): their cells are empty with or without the
    mask; a driven joint that was not read this cycle (NaN) is still an empty cell."""
    puppet = load_puppet(SIGNER)
    driven = JointMap(puppet.body, puppet.servos).driven
    assert not driven.all()
    rng = np.random.default_rng(1)
    n_model = 1 + 3 * sum(c.cartesian for c in puppet.body.chains) + len(driven)
    plain = RuntimeRecorder(tmp_path / "plain.csv", puppet.body)
    masked = RuntimeRecorder(tmp_path / "masked.csv", puppet.body, driven=driven)
    for k in range(20):
        row = rng.normal(size=n_model)
        measured = np.where(driven, rng.normal(size=len(driven)), np.nan)
        if k % 3 == 0:
            measured[np.flatnonzero(driven)[k % driven.sum()]] = np.nan  # a joint not read
        for rec in (plain, masked):
            rec.write_cycle(row, measured, 0.01 + k * 1e-7)
    plain.close()
    masked.close()
    text = (tmp_path / "masked.csv").read_bytes()
    assert text == (tmp_path / "plain.csv").read_bytes()
    assert b"nan" not in text and text.count(b"\n") == 21


def test_a_mask_of_the_wrong_length_is_refused(tmp_path: Path) -> None:
    puppet = load_puppet(SIGNER)
    with pytest.raises(ValueError, match="driven marks 3 joints"):
        RuntimeRecorder(tmp_path / "x.csv", puppet.body, driven=np.ones(3, dtype=bool))
    assert not (tmp_path / "x.csv").exists()  # refused before the file is made
