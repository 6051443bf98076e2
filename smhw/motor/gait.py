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

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from smhw.fileio import save_figure
from smhw.motor.gaittiming import FootTrack, GaitTiming, measure_feet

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
    "ankle": {"min_correlation": 0.8, "min_range_of_motion_deg": 25.0, "max_range_of_motion_deg": 35.0},
}
"""Bands on each joint's mean cycle. Correlation and RMS difference with the normative curve: the
issue's (seed Figs. 8-9). The ankle has no RMS band (the issue sets none) and correlation does not
see amplitude (an ankle moving +-1 deg with the right shape correlates as well as a full one), so
its range of motion (max - min of the mean cycle) is banded from motor-science.md §4.4: peak
dorsiflexion +10-15 deg, peak plantarflexion -15 to -20 deg, a range of 25-35 deg."""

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

    @property
    def range_of_motion_deg(self) -> float:
        return self.range_deg[1] - self.range_deg[0]


def within_band(joint: str, correlation: float, rms_deg: float, range_of_motion_deg: float) -> bool:
    """A mean cycle's numbers inside every band :data:`BANDS` sets for ``joint``."""
    band = BANDS[joint]
    return (
        correlation >= band.get("min_correlation", -1.0)
        and rms_deg <= band.get("max_rms_deg", math.inf)
        and band.get("min_range_of_motion_deg", -math.inf)
        <= range_of_motion_deg
        <= band.get("max_range_of_motion_deg", math.inf)
    )


DRAWN_CYCLES = 64
"""Cycles a :class:`GaitAnalysis` keeps whole for the plot: all of a run with up to this many, else
this many evenly spaced ones (the first included). Means and fits are over every cycle."""


@dataclass
class GaitAnalysis:
    """Cycles of one leg compared with the normative curves."""

    leg: str
    cycles: list[tuple[float, float]]
    """(start, end) heel-strike times of the cycles used."""
    curves: dict[str, F64]
    """joint -> (n_drawn, SAMPLES) degrees: the cycles the plot draws, every cycle up to
    :data:`DRAWN_CYCLES`, else that many evenly spaced ones (a long walk's memory does not grow
    with its cycles)."""
    fits: dict[str, JointFit] = field(default_factory=dict)
    cadence: float = math.nan
    """Steps per minute (two per cycle)."""
    stance_fraction: float = math.nan
    """Mean fraction of the cycle the foot is on the ground."""
    means: dict[str, F64] = field(default_factory=dict)
    """joint -> the mean cycle (SAMPLES degrees) over every cycle used."""

    @property
    def passed(self) -> bool:
        return bool(self.fits) and all(f.passed for f in self.fits.values())

    def mean(self, joint: str) -> F64:
        if joint in self.means:
            return self.means[joint]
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
                    "range_of_motion_deg": round(f.range_of_motion_deg, 1),
                    "passed": f.passed,
                }
                for j, f in self.fits.items()
            },
        }


class GaitCycles:
    """One leg's gait taken sample by sample, as a run produces it (:meth:`add` once a control
    cycle), so a walk of any length is analysed without keeping its trajectory: only the samples
    since the last heel strike, per cycle its times, stance and fits, the running sum of the
    cycles (for the mean) and :data:`DRAWN_CYCLES` cycles for the plot. :func:`analyse` is the same
    over arrays (a recording read back). The heel strikes that bound the cycles are :attr:`track`'s
    (:class:`smhw.motor.gaittiming.FootTrack`, fed the same samples), so the joint curves and the
    gait timing cut the walk at the same instants."""

    def __init__(self, leg: str = "left_leg", skip: int = 1, foot: str = "") -> None:
        self.leg = leg
        self.track = FootTrack(foot or leg.removesuffix("_leg") + "_foot")
        """The foot's heel strikes and foot-offs, with the heel's position at each strike."""
        self.skip = skip
        """The first cycles (starting from standing) left out."""
        self._norm = {j: normative_curve(j) for j in JOINTS}
        self._since: list[list[float]] | None = None
        """Samples (t, hip, knee, ankle, contact) from the last heel strike on (None before it)."""
        self._seen = 0
        """Whole cycles ended, skipped ones included."""
        self.cycles: list[tuple[float, float]] = []
        self._stance: list[float] = []
        self._sum = {j: np.zeros(SAMPLES) for j in JOINTS}
        self._worst = {j: (math.inf, -math.inf) for j in JOINTS}
        self._drawn: list[dict[str, F64]] = []
        self._stride = 1
        """Every stride-th cycle is drawn; doubled whenever DRAWN_CYCLES would be passed."""

    def add(
        self, t: float, hip: float, knee: float, ankle: float, contact: float, x: float = math.nan
    ) -> None:
        """One sample: angles (rad), the foot's contact (1 on the ground, 0 in the air) and its
        heel's forward position (m; NaN: unknown)."""
        struck = self.track.add(t, contact, x)
        sample = [t, hip, knee, ankle, contact]
        if self._since is not None:
            self._since.append(sample)
        if struck:
            if self._since is not None:
                self._cycle(np.array(self._since))
            self._since = [sample]

    def _cycle(self, samples: F64) -> None:
        """A whole cycle, heel strike to heel strike (both samples included)."""
        self._seen += 1
        if self._seen <= self.skip:
            return
        tt = samples[:, 0]
        a, b = float(tt[0]), float(tt[-1])
        curves = {j: np.degrees(normalise(tt, samples[:, 1 + k], a, b)) for k, j in enumerate(JOINTS)}
        index = len(self.cycles)
        self.cycles.append((a, b))
        self._stance.append(float(np.mean(normalise(tt, samples[:, 4], a, b)[:-1] > 0.5)))
        for j, cyc in curves.items():
            self._sum[j] += cyc
            r, e = correlation(cyc, self._norm[j]), rms(cyc, self._norm[j])
            worst = self._worst[j]
            self._worst[j] = (min(worst[0], r), max(worst[1], e))
        if index % self._stride == 0:
            self._drawn.append(curves)
            if len(self._drawn) > DRAWN_CYCLES:
                self._drawn = self._drawn[::2]
                self._stride *= 2

    def analysis(self) -> GaitAnalysis:
        """The cycles so far against the normative curves; ValueError if there is no whole one."""
        if not self.cycles:
            strikes = len(self.track.strikes)
            raise ValueError(
                f"{self.leg}: {strikes} heel strikes give no whole gait cycle after skipping {self.skip}"
            )
        n = len(self.cycles)
        drawn = {j: np.array([c[j] for c in self._drawn]) for j in JOINTS}
        out = GaitAnalysis(self.leg, list(self.cycles), drawn)
        out.cadence = 120.0 / float(np.mean([b - a for a, b in self.cycles]))
        out.stance_fraction = float(np.mean(self._stance))
        for j in JOINTS:
            norm = self._norm[j]
            mean = self._sum[j] / n
            out.means[j] = mean
            r, e = correlation(mean, norm), rms(mean, norm)
            lo, hi = float(mean.min()), float(mean.max())
            worst_r, worst_e = self._worst[j]
            out.fits[j] = JointFit(j, r, e, worst_r, worst_e, within_band(j, r, e, hi - lo), (lo, hi))
        return out


class LegGaits:
    """The gait of every leg whose columns (``<chain>.hip_flex|knee_flex|ankle_flex``,
    ``world.<foot>.contact``, ``t``) a recording has, fed one row at a time (:meth:`add`): what a
    run or a recording read back needs to analyse its walk, whatever its length. The heel's
    ``world.<foot>.x``, when recorded, gives the timing's strides and steps."""

    def __init__(self, columns: Sequence[str], feet: Mapping[str, str], skip: int = 1) -> None:
        self.legs: dict[str, GaitCycles] = {}
        """leg chain -> its cycles, in the order of ``feet`` (foot -> leg chain)."""
        self._where: list[tuple[GaitCycles, list[int]]] = []
        index = {name: k for k, name in enumerate(columns)}
        for foot, chain in feet.items():
            names = ["t", *(f"{chain}.{MODEL_JOINTS[j]}" for j in JOINTS), f"world.{foot}.contact"]
            if all(n in index for n in names):
                cycles = GaitCycles(chain, skip, foot)
                self.legs[chain] = cycles
                x = index.get(f"world.{foot}.x")
                self._where.append((cycles, [index[n] for n in names] + ([x] if x is not None else [])))

    def add(self, row: Sequence[float]) -> None:
        """One recorded row (all columns, in the order given)."""
        for cycles, where in self._where:
            cycles.add(*(row[k] for k in where))


def timing(legs: Iterable[GaitCycles]) -> list[GaitTiming]:
    """Each foot's gait timing against the other's (:func:`smhw.motor.gaittiming.measure_feet`), on
    the cycles the legs' analyses compare: none unless there are exactly two legs."""
    cycles = list(legs)
    tracks = {c.track.name: c.track for c in cycles}
    return measure_feet(tracks, min((c.skip for c in cycles), default=1))


def read_gaits(path: str | Path, feet: Mapping[str, str], skip: int = 1) -> LegGaits:
    """:class:`LegGaits` of a CSV recording, read row by row (a long recording is never held in
    memory; an empty cell is NaN)."""
    import csv

    with Path(path).open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, [])
        gaits = LegGaits(header, feet, skip)
        for cells in reader:
            if len(cells) == len(header):  # a row cut short by a kill is left out
                gaits.add([float(c) if c else math.nan for c in cells])
    return gaits


def analyse(
    t: ArrayLike,
    angles: Mapping[str, ArrayLike],
    contact: ArrayLike,
    *,
    leg: str = "left_leg",
    skip: int = 1,
) -> GaitAnalysis:
    """Compare one leg's cycles with the normative curves (:class:`GaitCycles` over arrays).

    ``angles`` maps ``hip``/``knee``/``ankle`` to angle arrays (rad); ``contact`` is the foot's
    contact (1/0) on the same times. The first ``skip`` cycles (starting from standing) are left
    out. Raises ValueError if fewer than one whole cycle remains.
    """
    cycles = GaitCycles(leg, skip)
    columns = [np.asarray(t, dtype=float)] + [np.asarray(angles[j], dtype=float) for j in JOINTS]
    columns.append(np.asarray(contact, dtype=float))
    for row in np.column_stack(columns).tolist():
        cycles.add(*row)
    return cycles.analysis()


def plot(analyses: Sequence[GaitAnalysis], path: str | Path, title: str = "") -> Path:
    """Hip, knee and ankle over the normalised cycle: each cycle (of a long walk, the
    :data:`DRAWN_CYCLES` it kept), their mean over every cycle, the normative curve and its
    landmark points (seed Figs. 8-9); dashed, each leg's foot-off, dotted, the normative one at 60 %.
    Writes a PNG."""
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
            drawn = len(a.curves[j])
            some = f", {drawn} of {len(a.cycles)} cycles drawn" if drawn < len(a.cycles) else ""
            if "min_range_of_motion_deg" in BANDS[j]:
                some = f", range {f.range_of_motion_deg:.1f} deg" + some
            ax.plot(
                pct,
                a.mean(j),
                color=col,
                lw=2,
                label=f"{a.leg}: r = {f.correlation:.3f}, RMS = {f.rms_deg:.1f} deg{some}",
            )
            ax.axvline(100 * a.stance_fraction, color=col, lw=0.8, ls="--")  # this leg's foot-off
        ax.axvline(60, color="grey", lw=0.8, ls=":")  # the normative foot-off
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
