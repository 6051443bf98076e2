"""Motor-law metrics beyond the movement window: the two-thirds power law, Fitts' law, isochrony.

Definitions follow motor-science.md §3b-3d; the point-to-point window metrics (peak/mean speed,
time to peak, number of peaks, speed ratios between movements) are :mod:`smhw.motorlaws`, used
as they are. All functions take plain arrays (s, m), so they apply to model output, servo
recordings or motion capture alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import savgol_filter

from smhw.motorlaws import MotorLawError

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Kinematics:
    """Smoothed derivatives of a sampled path."""

    velocity: F64
    """(n, d) m/s."""
    acceleration: F64
    """(n, d) m/s^2."""
    speed: F64
    """(n,) m/s."""
    curvature: F64
    """(n,) 1/m: |v x a| / |v|^3."""


def smoothed_kinematics(t: ArrayLike, positions: ArrayLike, window: float = 0.05) -> Kinematics:
    """Velocity, acceleration, speed and curvature by a Savitzky-Golay filter (cubic, ``window`` s).

    The filter smooths and differentiates in one pass (motor-science.md §3b step 1); it needs
    uniform sampling.
    """
    tt = np.asarray(t, dtype=float)
    pp = np.asarray(positions, dtype=float)
    if pp.ndim != 2 or pp.shape[0] != tt.shape[0]:
        raise ValueError(f"need t (n,) and positions (n, d); got {tt.shape} and {pp.shape}")
    dt = float(np.median(np.diff(tt)))
    if dt <= 0 or np.max(np.abs(np.diff(tt) - dt)) > 0.01 * dt:
        raise ValueError("the power-law estimate needs uniformly sampled positions")
    n = max(5, round(window / dt) | 1)
    if n > tt.shape[0]:
        raise ValueError(f"a {window} s smoothing window needs at least {n} samples, got {tt.shape[0]}")
    vel = savgol_filter(pp, n, 3, deriv=1, delta=dt, axis=0)
    acc = savgol_filter(pp, n, 3, deriv=2, delta=dt, axis=0)
    speed = np.linalg.norm(vel, axis=1)
    if pp.shape[1] == 2:
        cross = np.abs(vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0])
    else:
        cross = np.linalg.norm(np.cross(vel, acc), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        curvature = np.where(speed > 0, cross / np.maximum(speed, 1e-300) ** 3, 0.0)
    return Kinematics(vel, acc, speed, curvature)


@dataclass(frozen=True)
class PowerLawFit:
    """log V = log K + beta log R over the samples kept (V = K R^beta; two-thirds law: beta = 1/3)."""

    beta: float
    K: float
    r2: float
    samples: int
    """Samples used in the fit."""


def power_law(
    t: ArrayLike,
    positions: ArrayLike,
    *,
    window: float = 0.05,
    speed_floor: float = 0.25,
    flattest: float = 0.10,
) -> PowerLawFit:
    """Fit the speed-curvature power law (motor-science.md §3b).

    Samples slower than ``speed_floor`` x the peak speed (onsets, stops, cusps) and the
    ``flattest`` fraction with the largest radius of curvature (near inflections, R -> inf) are
    left out; log V is regressed on log R by least squares. The caller passes the steady part
    of a cyclic movement (first and last cycles removed).
    """
    kin = smoothed_kinematics(t, positions, window)
    v, c = kin.speed, kin.curvature
    keep = (v > speed_floor * float(np.max(v))) & (c > 0) & np.isfinite(c)
    radius = np.where(keep, 1.0 / np.where(c > 0, c, 1.0), np.nan)
    if flattest > 0 and np.count_nonzero(keep) > 10:
        cut = float(np.nanquantile(radius, 1.0 - flattest))
        keep &= radius <= cut
    if np.count_nonzero(keep) < 10:
        raise ValueError(
            "fewer than 10 samples left for the power-law fit: the movement is too slow or too straight"
        )
    x = np.log(radius[keep])
    y = np.log(v[keep])
    slope, intercept, r2 = _ols(x, y)
    return PowerLawFit(slope, math.exp(intercept), r2, int(np.count_nonzero(keep)))


@dataclass(frozen=True)
class VivianiSchneiderFit:
    """log V = log K + beta log(R / (1 + alpha R)): the power law with a finite speed at inflections."""

    beta: float
    K: float
    alpha: float
    """1/m; 0 is the plain power law."""
    r2: float
    samples: int


def power_law_viviani_schneider(
    t: ArrayLike, positions: ArrayLike, *, window: float = 0.05, speed_floor: float = 0.25
) -> VivianiSchneiderFit:
    """Fit V = K [R / (1 + alpha R)]^beta (Viviani & Schneider 1991; motor-science.md §3b step 4).

    Near an inflection R grows without bound while speed stays finite; the alpha term lets the
    law bend there instead of leaving those samples out. Samples slower than ``speed_floor`` x the
    peak are left out as in :func:`power_law`. alpha >= 0 is found on a fine logarithmic grid
    (with 0), beta and K by least squares at each alpha; r2 is that of log V.
    """
    kin = smoothed_kinematics(t, positions, window)
    v, c = kin.speed, kin.curvature
    keep = (v > speed_floor * float(np.max(v))) & (c > 0) & np.isfinite(c)
    if np.count_nonzero(keep) < 10:
        raise ValueError(
            "fewer than 10 samples left for the power-law fit: the movement is too slow or too straight"
        )
    radius = 1.0 / c[keep]
    y = np.log(v[keep])
    scale = float(np.median(radius))
    best: tuple[float, float, float, float] | None = None
    for alpha in np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 241) / scale]):
        x = np.log(radius / (1.0 + alpha * radius))
        if float(np.ptp(x)) <= 0:
            continue
        slope, intercept, r2 = _ols(x, y)
        if best is None or r2 > best[3]:
            best = (float(alpha), slope, intercept, r2)
    assert best is not None
    alpha, slope, intercept, r2 = best
    return VivianiSchneiderFit(slope, math.exp(intercept), alpha, r2, int(np.count_nonzero(keep)))


def v_over_r13(t: ArrayLike, positions: ArrayLike, window: float = 0.05) -> F64:
    """V / R^(1/3) along the path (the seed's Fig. 3): constant where the two-thirds law holds."""
    kin = smoothed_kinematics(t, positions, window)
    with np.errstate(divide="ignore", invalid="ignore"):
        out: F64 = kin.speed * np.cbrt(kin.curvature)
    return out


def _ols(x: F64, y: F64) -> tuple[float, float, float]:
    """Slope, intercept and r^2 of y on x."""
    xm, ym = float(np.mean(x)), float(np.mean(y))
    sxx = float(np.sum((x - xm) ** 2))
    if sxx <= 0:
        raise ValueError("all x values are equal: no slope to fit")
    slope = float(np.sum((x - xm) * (y - ym))) / sxx
    intercept = ym - slope * xm
    resid = y - (intercept + slope * x)
    syy = float(np.sum((y - ym) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / syy if syy > 0 else 1.0
    return slope, intercept, r2


def shannon_id(distance: float, width: float) -> float:
    """Fitts' index of difficulty, Shannon form: log2(D / W + 1) bits (MacKenzie 1992)."""
    if distance <= 0 or width <= 0:
        raise ValueError("distance and width must be positive")
    return math.log2(distance / width + 1.0)


def settle_time(t: ArrayLike, positions: ArrayLike, target: ArrayLike, radius: float) -> float:
    """First time after which the end point stays within ``radius`` of ``target`` (inf if it never does).

    ``radius`` is a finite length > 0 (a negative one made every sample 'outside': inf, silently);
    ``positions`` has one point per time."""
    if not (isinstance(radius, int | float) and math.isfinite(radius) and radius > 0):
        raise MotorLawError(f"settle_time: radius must be a finite length > 0 (got {radius!r})")
    tt = np.asarray(t, dtype=float)
    pts = np.asarray(positions, dtype=float)
    if tt.ndim != 1 or tt.size == 0 or pts.ndim != 2 or pts.shape[0] != tt.size:
        raise MotorLawError(
            f"settle_time: needs one position per time (got {tt.size} times, positions {pts.shape})"
        )
    d = np.linalg.norm(pts - np.asarray(target, dtype=float), axis=1)
    outside = np.nonzero(d > radius)[0]
    if outside.size == 0:
        return float(tt[0])
    last = int(outside[-1])
    if last == tt.shape[0] - 1:
        return math.inf
    # interpolate the crossing between the last sample outside and the next one
    d0, d1 = d[last], d[last + 1]
    frac = (d0 - radius) / (d0 - d1) if d0 != d1 else 1.0
    return float(tt[last] + frac * (tt[last + 1] - tt[last]))


@dataclass(frozen=True)
class LinearFit:
    slope: float
    intercept: float
    r2: float


def fitts_fit(ids: Sequence[float], movement_times: Sequence[float]) -> LinearFit:
    """MT = a + b ID by least squares (b in s/bit)."""
    slope, intercept, r2 = _ols(np.asarray(ids, dtype=float), np.asarray(movement_times, dtype=float))
    return LinearFit(slope, intercept, r2)


def isochrony_exponent(lengths: Sequence[float], durations: Sequence[float]) -> LinearFit:
    """Slope of log(duration) on log(path length): 1 = constant speed, ~0 = isochronous."""
    slope, intercept, r2 = _ols(
        np.log(np.asarray(lengths, dtype=float)), np.log(np.asarray(durations, dtype=float))
    )
    return LinearFit(slope, intercept, r2)
