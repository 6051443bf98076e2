"""Gait analysis: sagittal hip, knee and ankle angles over a normalised gait cycle, compared with the
normative curve (seed Figs. 8-9).

The normative curve is drawn through landmark points of the table in motor-science.md §4.4
(Perry 1992; Winter 1991), one value per landmark (the middle of the table's range where it gives
one), joined by a periodic shape-preserving cubic (PCHIP), so it passes through every landmark and
adds no extremum of its own. 0 % is heel strike; angles in degrees, flexion (hip, knee) and
dorsiflexion (ankle) positive.

A cycle runs from one heel strike of a foot to its next; each is resampled on 0-100 % and compared
with the normative curve by Pearson correlation and RMS difference.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from smhw.fileio import save_figure

F64 = NDArray[np.float64]
JOINTS = ("hip", "knee", "ankle")
MODEL_JOINTS = {"hip": "hip_flex", "knee": "knee_flex", "ankle": "ankle_flex"}
"""Gait joint -> the leg chain's joint that holds its sagittal angle."""

NORMATIVE_POINTS: dict[str, tuple[tuple[float, float, str], ...]] = {
    "hip": (
        (0.0, 27.5, "heel strike, +25-30 deg"),
        (10.0, 27.5, "held to ~10 %"),
        (50.0, -10.0, "maximum extension"),
        (60.0, 0.0, "near toe-off"),
        (87.5, 32.5, "peak flexion ~85-90 %, +30-35 deg"),
    ),
    "knee": (
        (0.0, 5.0, "heel strike"),
        (15.0, 17.5, "loading-response peak, 15-20 deg"),
        (40.0, 2.5, "mid/late stance minimum, 0-5 deg"),
        (60.0, 40.0, "toe-off"),
        (72.5, 62.5, "peak swing flexion ~70-75 %, 60-65 deg"),
    ),
    "ankle": (
        (0.0, 0.0, "heel strike"),
        (8.5, -7.5, "early plantarflexion ~7-10 %, -5 to -10 deg"),
        (47.5, 12.5, "peak dorsiflexion ~45-50 %, +10-15 deg"),
        (65.0, -17.5, "peak plantarflexion ~62-68 %, -15 to -20 deg"),
        (85.0, 0.0, "mid-swing, back to ~0 deg"),
    ),
}
"""(percent of cycle, degrees, landmark) per joint; 100 % is the next heel strike (= 0 %)."""

BANDS: dict[str, dict[str, float]] = {
    "hip": {"min_correlation": 0.9, "max_rms_deg": 8.0},
    "knee": {"min_correlation": 0.9, "max_rms_deg": 8.0},
    "ankle": {"min_correlation": 0.8},
}
"""The issue's bands (seed Figs. 8-9): correlation and RMS difference with the normative curve."""

SAMPLES = 101
"""Points per normalised cycle (0, 1, ..., 100 %)."""


def percent() -> F64:
    return np.linspace(0.0, 100.0, SAMPLES)


def normative_curve(joint: str, pct: ArrayLike | None = None) -> F64:
    """The normative angle (deg) of ``joint`` at ``pct`` percent of the cycle (default 0..100)."""
    pts = NORMATIVE_POINTS[joint]
    x = np.array([p for p, _, _ in pts])
    y = np.array([v for _, v, _ in pts])
    xs = np.concatenate([x - 100.0, x, x + 100.0])
    ys = np.concatenate([y, y, y])
    p = percent() if pct is None else np.asarray(pct, dtype=float)
    out: F64 = PchipInterpolator(xs, ys)(np.mod(p, 100.0))
    return out


def heel_strikes(t: ArrayLike, contact: ArrayLike) -> F64:
    """Times where ``contact`` (1 on the ground, 0 in the air) goes from 0 to 1."""
    tt = np.asarray(t, dtype=float)
    c = np.asarray(contact, dtype=float) > 0.5
    idx = np.flatnonzero(~c[:-1] & c[1:]) + 1
    out: F64 = tt[idx]
    return out


def normalise(t: ArrayLike, angle: ArrayLike, start: float, end: float) -> F64:
    """``angle`` over [start, end] resampled on 0..100 % (linear interpolation)."""
    tt = np.asarray(t, dtype=float)
    return np.interp(start + percent() / 100.0 * (end - start), tt, np.asarray(angle, dtype=float))


def correlation(a: ArrayLike, b: ArrayLike) -> float:
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if np.std(x) < 1e-12 or np.std(y) < 1e-12:
        return 0.0
    return float(np.corrcoef(x, y)[0, 1])


def rms(a: ArrayLike, b: ArrayLike) -> float:
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return float(np.sqrt(np.mean(d * d)))


@dataclass(frozen=True)
class JointFit:
    joint: str
    correlation: float
    """Of the mean cycle with the normative curve."""
    rms_deg: float
    worst_cycle_correlation: float
    worst_cycle_rms_deg: float
    passed: bool
    range_deg: tuple[float, float]
    """Min and max of the mean cycle."""


@dataclass
class GaitAnalysis:
    """Cycles of one leg compared with the normative curves."""

    leg: str
    cycles: list[tuple[float, float]]
    """(start, end) heel-strike times of the cycles used."""
    curves: dict[str, F64]
    """joint -> (n_cycles, SAMPLES) degrees."""
    fits: dict[str, JointFit] = field(default_factory=dict)
    cadence: float = math.nan
    """Steps per minute (two per cycle)."""
    stance_fraction: float = math.nan
    """Mean fraction of the cycle the foot is on the ground."""

    @property
    def passed(self) -> bool:
        return bool(self.fits) and all(f.passed for f in self.fits.values())

    def mean(self, joint: str) -> F64:
        out: F64 = np.mean(self.curves[joint], axis=0)
        return out

    def as_json(self) -> dict[str, Any]:
        return {
            "leg": self.leg,
            "cycles": len(self.cycles),
            "cycle_s": [round(b - a, 4) for a, b in self.cycles],
            "cadence_steps_per_min": round(self.cadence, 1),
            "stance_fraction": round(self.stance_fraction, 3),
            **{
                j: {
                    "correlation": round(f.correlation, 4),
                    "rms_deg": round(f.rms_deg, 2),
                    "worst_cycle_correlation": round(f.worst_cycle_correlation, 4),
                    "worst_cycle_rms_deg": round(f.worst_cycle_rms_deg, 2),
                    "range_deg": [round(f.range_deg[0], 1), round(f.range_deg[1], 1)],
                    "passed": f.passed,
                }
                for j, f in self.fits.items()
            },
        }


def analyse(
    t: ArrayLike,
    angles: Mapping[str, ArrayLike],
    contact: ArrayLike,
    *,
    leg: str = "left_leg",
    skip: int = 1,
) -> GaitAnalysis:
    """Compare one leg's cycles with the normative curves.

    ``angles`` maps ``hip``/``knee``/``ankle`` to angle arrays (rad); ``contact`` is the foot's
    contact (1/0) on the same times. The first ``skip`` cycles (starting from standing) are left
    out. Raises ValueError if fewer than one whole cycle remains.
    """
    tt = np.asarray(t, dtype=float)
    strikes = heel_strikes(tt, contact)
    pairs = list(itertools.pairwise(strikes))[skip:]
    if not pairs:
        raise ValueError(f"{leg}: {len(strikes)} heel strikes give no whole gait cycle after skipping {skip}")
    c = np.asarray(contact, dtype=float)
    curves = {j: np.array([np.degrees(normalise(tt, angles[j], a, b)) for a, b in pairs]) for j in JOINTS}
    stance = [float(np.mean(normalise(tt, c, a, b)[:-1] > 0.5)) for a, b in pairs]
    out = GaitAnalysis(leg, [(float(a), float(b)) for a, b in pairs], curves)
    out.cadence = 120.0 / float(np.mean([b - a for a, b in pairs]))
    out.stance_fraction = float(np.mean(stance))
    for j in JOINTS:
        norm = normative_curve(j)
        mean = out.mean(j)
        per = [(correlation(cyc, norm), rms(cyc, norm)) for cyc in curves[j]]
        r, e = correlation(mean, norm), rms(mean, norm)
        band = BANDS[j]
        ok = r >= band.get("min_correlation", -1.0) and e <= band.get("max_rms_deg", math.inf)
        out.fits[j] = JointFit(
            j,
            r,
            e,
            min(p[0] for p in per),
            max(p[1] for p in per),
            ok,
            (float(mean.min()), float(mean.max())),
        )
    return out


def plot(analyses: Sequence[GaitAnalysis], path: str | Path, title: str = "") -> Path:
    """Hip, knee and ankle over the normalised cycle: each cycle, their mean, the normative curve
    and its landmark points (seed Figs. 8-9). Writes a PNG."""
    from smhw.viz.mpl import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    pct = percent()
    colors = ["tab:blue", "tab:orange", "tab:green"]
    for ax, j in zip(axes, JOINTS, strict=True):
        ax.plot(pct, normative_curve(j), color="black", lw=2, label="normative (motor-science.md §4.4)")
        pts = NORMATIVE_POINTS[j]
        ax.plot([p for p, _, _ in pts], [v for _, v, _ in pts], "ko", ms=5)
        for k, a in enumerate(analyses):
            col = colors[k % len(colors)]
            for cyc in a.curves[j]:
                ax.plot(pct, cyc, color=col, lw=0.6, alpha=0.35)
            f = a.fits[j]
            ax.plot(
                pct,
                a.mean(j),
                color=col,
                lw=2,
                label=f"{a.leg}: r = {f.correlation:.3f}, RMS = {f.rms_deg:.1f} deg",
            )
        ax.axvline(60, color="grey", lw=0.8, ls=":")
        ax.set_title(f"{j} ({'dorsiflexion' if j == 'ankle' else 'flexion'} +)")
        ax.set_xlabel("% of gait cycle (0 = heel strike)")
        ax.set_ylabel("deg")
        ax.set_xlim(0, 100)
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    save_figure(fig, out, dpi=110)
    plt.close(fig)
    return out
