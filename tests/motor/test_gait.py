"""Gait metrics: the normative curve from the table points, cycles between heel strikes, normalised
cycles, bands."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from smhw.motor import gait


def test_normative_curve_passes_through_the_table_points_and_is_periodic() -> None:
    for joint, points in gait.NORMATIVE_POINTS.items():
        for pct, deg, _ in points:
            assert gait.normative_curve(joint, [pct])[0] == pytest.approx(deg, abs=1e-9)
        curve = gait.normative_curve(joint)
        assert curve[0] == pytest.approx(curve[-1])
        lo, hi = min(v for _, v, _ in points), max(v for _, v, _ in points)
        assert lo - 1e-9 <= curve.min() and curve.max() <= hi + 1e-9  # PCHIP adds no extremum


def test_landmarks_match_the_reference_table() -> None:
    hip = gait.normative_curve("hip")
    knee = gait.normative_curve("knee")
    ankle = gait.normative_curve("ankle")
    assert int(np.argmin(hip)) == 50 and int(np.argmax(hip)) in range(85, 91)
    assert int(np.argmax(knee)) in range(70, 76) and 60 <= knee.max() <= 65
    assert int(np.argmax(ankle)) in range(45, 51) and int(np.argmin(ankle)) in range(62, 69)


def test_cycles_run_between_the_foot_tracks_heel_strikes_and_normalisation() -> None:
    t = np.arange(0, 3.0, 0.01)
    contact = ((t % 1.0) < 0.6).astype(float)
    contact[:5] = 0.0
    cycles = gait.GaitCycles("left_leg", skip=0)
    for ti, ci in zip(t.tolist(), contact.tolist(), strict=True):
        cycles.add(ti, 0.0, 0.0, 0.0, ci)
    assert cycles.track.strikes == pytest.approx([0.05, 1.0, 2.0])  # 0 -> 1; the start is no strike
    assert cycles.cycles == list(itertools.pairwise(cycles.track.strikes))
    cyc = gait.normalise(t, t, 1.0, 2.0)
    assert cyc.shape == (gait.SAMPLES,) and cyc[0] == pytest.approx(1.0) and cyc[-1] == pytest.approx(2.0)


def _synthetic(
    period: float, shift_pct: float = 0.0, scale: float = 1.0
) -> tuple[np.ndarray, dict, np.ndarray]:
    t = np.arange(0, 5 * period, 0.005)
    pct = (t / period * 100.0 + shift_pct) % 100.0
    angles = {j: np.radians(scale * gait.normative_curve(j, pct)) for j in gait.JOINTS}
    contact = (((t / period) % 1.0) < 0.6).astype(float)
    return t, angles, contact


def test_a_curve_equal_to_the_normative_one_fits_exactly() -> None:
    t, angles, contact = _synthetic(1.1)
    a = gait.analyse(t, angles, contact, skip=1)
    assert len(a.cycles) == 2 and a.cadence == pytest.approx(
        120 / 1.1, rel=1e-3
    )  # 4 strikes, first cycle skipped
    assert a.stance_fraction == pytest.approx(0.6, abs=0.015)
    for f in a.fits.values():
        assert f.correlation > 0.999 and f.rms_deg < 0.2
    assert a.passed


def test_bands_fail_for_a_shifted_or_scaled_gait() -> None:
    t, angles, contact = _synthetic(1.0, shift_pct=15.0)
    a = gait.analyse(t, angles, contact)
    assert not a.passed and a.fits["knee"].correlation < 0.9
    t, angles, contact = _synthetic(1.0, scale=0.5)
    a = gait.analyse(t, angles, contact)
    assert a.fits["hip"].correlation > 0.99  # same shape ...
    assert a.fits["hip"].rms_deg > 8 and not a.fits["hip"].passed  # ... but half the amplitude


def test_too_few_cycles_is_an_error() -> None:
    t = np.arange(0, 1.0, 0.01)
    with pytest.raises(ValueError, match="no whole gait cycle"):
        gait.analyse(t, {j: np.zeros_like(t) for j in gait.JOINTS}, np.ones_like(t))


def test_plot_writes_a_png(tmp_path) -> None:  # type: ignore[no-untyped-def]
    t, angles, contact = _synthetic(1.1)
    a = gait.analyse(t, angles, contact)
    out = gait.plot([a], tmp_path / "gait.png", title="synthetic")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert math.isfinite(a.fits["ankle"].rms_deg)
