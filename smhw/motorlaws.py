"""Human motor-law metrics on sampled movements: arrays of times ``t`` (s) and positions (n, d).

These are the measurements that say whether generated motion looks human (motor-science.md §3):
the speed profile of a point-to-point movement (one bell, its peak/mean ratio and symmetry, on an
explicit window because the model approaches its target asymptotically) and the continuity of
concatenated movements. The functions work on plain arrays, so they apply equally to model output,
recordings of real servos or motion capture. Positions may be Cartesian (m) or joint angles (rad).
Samples ``(t, positions)`` go to :func:`speed`, :func:`speed_profile` and :func:`min_speed_ratios`;
speeds ``v`` (what :func:`speed` returns) to :func:`movement_window`, :func:`peak_indices` and
:func:`count_peaks`. A wrong input raises :class:`MotorLawError` saying what was expected.
"""

from __future__ import annotations

import itertools
import numbers
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smhw.errors import SmhwError

F64 = NDArray[np.float64]

WINDOW_FRACTION = 0.05
"""The movement window is where speed exceeds this fraction of the movement's peak (issue 4)."""


class MotorLawError(SmhwError, ValueError):
    """An input the metrics cannot measure (wrong shape, too few samples, NaN, a bad parameter)."""


def _array(name: str, value: ArrayLike) -> F64:
    try:
        out: F64 = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise MotorLawError(f"{name}: needs numbers (got {type(value).__name__})") from None
    if not np.all(np.isfinite(out)):
        raise MotorLawError(f"{name}: must be finite (NaN or inf found)")
    return out


def _as_samples(t: ArrayLike, positions: ArrayLike) -> tuple[F64, F64]:
    tt = _array("t", t)
    pp = _array("positions", positions)
    if pp.ndim == 1:
        pp = pp[:, None]
    if tt.ndim != 1 or pp.ndim != 2 or pp.shape[0] != tt.shape[0]:
        raise MotorLawError(
            f"need t of shape (n,) and positions of shape (n, d); got {tt.shape} and {pp.shape}"
        )
    if tt.shape[0] < 3:
        raise MotorLawError(f"need at least 3 samples (got {tt.shape[0]})")
    if np.any(np.diff(tt) <= 0):
        raise MotorLawError("t must be strictly increasing")
    return tt, pp


def _speeds(v: ArrayLike) -> F64:
    vv = _array("v", v)
    if vv.ndim != 1 or vv.size == 0:
        raise MotorLawError(
            f"v: needs a non-empty 1-D array of speeds, as speed(t, positions) returns (got shape {vv.shape})"
        )
    return vv


def _fraction(name: str, value: float, where: str) -> float:
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not 0 <= value < 1:
        got = f"an array of shape {np.shape(value)}" if np.ndim(value) else repr(value)
        raise MotorLawError(f"{name}: needs a number in [0, 1) (got {got}){where}")
    return float(value)


def speed(t: ArrayLike, positions: ArrayLike) -> F64:
    """Tangential speed |dx/dt| by central differences (one-sided at the ends)."""
    tt, pp = _as_samples(t, positions)
    vel = np.gradient(pp, tt, axis=0)
    out: F64 = np.linalg.norm(vel, axis=1)
    return out


def path_length(positions: ArrayLike) -> float:
    """Sum of the distances between successive samples."""
    pp = np.asarray(positions, dtype=float)
    if pp.ndim == 1:
        pp = pp[:, None]
    return float(np.sum(np.linalg.norm(np.diff(pp, axis=0), axis=1)))


def movement_window(
    v: ArrayLike, fraction: float = WINDOW_FRACTION, around: int | None = None
) -> tuple[int, int]:
    """Indices ``(first, last)`` (inclusive) of the contiguous run where ``v > fraction * peak``.

    The run is the one containing sample ``around`` (default: the global speed peak), and the peak
    is that run's own maximum, so each movement of a sequence can be windowed separately.
    """
    vv = _speeds(v)
    level = _fraction(
        "fraction", fraction, ": movement_window takes speeds v, e.g. speed(t, positions), not (t, positions)"
    )
    if around is None:
        k = int(np.argmax(vv))
    elif isinstance(around, numbers.Integral) and not isinstance(around, bool) and 0 <= around < vv.size:
        k = int(around)
    else:
        raise MotorLawError(f"around: needs a sample index in 0..{vv.size - 1} (got {around!r})")
    level *= float(vv[k])
    first = k
    while first > 0 and vv[first - 1] > level:
        first -= 1
    last = k
    while last < len(vv) - 1 and vv[last + 1] > level:
        last += 1
    return first, last


@dataclass(frozen=True)
class SpeedProfile:
    """Shape of one point-to-point movement measured on its movement window."""

    movement_time: float
    """Duration of the window (s)."""
    peak_speed: float
    mean_speed: float
    """Path length inside the window divided by its duration."""
    peak_to_mean: float
    """v_peak / v_mean: minimum jerk 1.66 and minimum snap 1.75 on the 5 % window."""
    time_to_peak: float
    """(t_peak - t_start) / movement_time: 0.5 for a symmetric bell."""
    peaks: int
    """Number of speed peaks inside the window (1 for a point-to-point movement)."""
    distance: float
    """Straight-line distance between the window's first and last positions."""
    straightness: float
    """Largest distance of the path from the straight line start-end, divided by ``distance``."""


def count_peaks(v: ArrayLike, prominence: float = 0.05) -> int:
    """How many local maxima of ``v`` rise more than ``prominence`` x max(v) above the valleys beside them."""
    return len(peak_indices(v, prominence))


def speed_profile(
    t: ArrayLike, positions: ArrayLike, fraction: float = WINDOW_FRACTION, around: int | None = None
) -> SpeedProfile:
    """Measure one movement (the one holding sample ``around``, default the global speed peak)."""
    tt, pp = _as_samples(t, positions)
    v = speed(tt, pp)
    first, last = movement_window(v, fraction, around)
    if last - first < 2:
        raise MotorLawError("movement window has fewer than 3 samples: sample faster or check the movement")
    k = first + int(np.argmax(v[first : last + 1]))
    duration = float(tt[last] - tt[first])
    seg = pp[first : last + 1]
    mean = path_length(seg) / duration
    chord = seg[-1] - seg[0]
    dist = float(np.linalg.norm(chord))
    if dist > 0:
        u = chord / dist
        rel = seg - seg[0]
        perp = rel - np.outer(rel @ u, u)
        straight = float(np.max(np.linalg.norm(perp, axis=1))) / dist
    else:
        straight = float("inf")
    return SpeedProfile(
        movement_time=duration,
        peak_speed=float(v[k]),
        mean_speed=mean,
        peak_to_mean=float(v[k]) / mean if mean > 0 else float("inf"),
        time_to_peak=float(tt[k] - tt[first]) / duration,
        peaks=count_peaks(v[first : last + 1]),
        distance=dist,
        straightness=straight,
    )


def peak_indices(v: ArrayLike, prominence: float = 0.05) -> list[int]:
    """Sample indices of the speed peaks, ignoring ripples smaller than ``prominence`` x max(v)."""
    vv = _array("v", v)
    if vv.ndim != 1:
        raise MotorLawError(f"v: needs a 1-D array of speeds (got shape {vv.shape})")
    _fraction("prominence", prominence, "")
    floor = prominence * float(np.max(vv)) if vv.size else 0.0
    out: list[int] = []
    valley = float(vv[0]) if vv.size else 0.0
    cand: int | None = None
    for i in range(1, vv.size):
        x = float(vv[i])
        if cand is None:
            if x > valley + floor:
                cand = i
            else:
                valley = min(valley, x)
        elif x > vv[cand]:
            cand = i
        elif x < vv[cand] - floor:
            out.append(cand)
            valley = x
            cand = None
    if cand is not None:
        out.append(cand)
    return out


def min_speed_ratios(t: ArrayLike, positions: ArrayLike, prominence: float = 0.05) -> list[float]:
    """For each pair of successive speed peaks, the lowest speed between them over the smaller peak.

    A sequence of movements blended without a stop keeps every ratio well above zero (issue 4 asks
    for >= 0.2 between appended targets); a stop gives a ratio near zero.
    """
    tt, pp = _as_samples(t, positions)
    v = speed(tt, pp)
    peaks = peak_indices(v, prominence)
    out = []
    for a, b in itertools.pairwise(peaks):
        out.append(float(np.min(v[a : b + 1])) / min(float(v[a]), float(v[b])))
    return out


def minimum_jerk_speed(tau: ArrayLike) -> F64:
    """Normalised minimum-jerk speed 30 tau^2 (1 - tau)^2 on tau in [0, 1] (Flash & Hogan 1985)."""
    x = np.asarray(tau, dtype=float)
    out: F64 = 30.0 * x**2 * (1.0 - x) ** 2
    return out
