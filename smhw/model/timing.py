"""How long the loop takes to make a movement: the same for every amplitude (isochrony).

The gain is driven by the error normalised by the movement's amplitude, so a chain's movement
time depends only on its loop parameters. :func:`movement_time` measures it on the loop reduced
to one dimension (exact for angle targets; for position targets the damped-least-squares metric
makes every direction behave alike, away from joint limits). Holds use it to know when a chain
has arrived; gesture compilers use it to schedule onsets.
"""

from __future__ import annotations

import functools
import math

from smhw.model.layout import filter_coefficients
from smhw.model.params import LoopParams
from smhw.motorlaws import WINDOW_FRACTION


def _gain(eps: float, p: LoopParams, g_hi: float) -> float:
    z = min(50.0, max(-50.0, (p.gain_knee - eps) / p.gain_width))
    return p.gain_low + (g_hi - p.gain_low) / (1.0 + math.exp(-z))


@functools.lru_cache(maxsize=64)
def movement_time(p: LoopParams, fraction: float = WINDOW_FRACTION, gain_high: float | None = None) -> float:
    """Seconds from a target's onset (a step of the virtual target) until the filtered output's
    speed has fallen below ``fraction`` of its peak: the end of the movement window.

    ``gain_high``: the gain at the target if not the loop's own (a target asked with an accuracy,
    :func:`smhw.model.coarticulation.homing_gain`)."""
    g_hi = p.gain_high if gain_high is None else gain_high
    dt = 1.0 / p.rate
    f11, f12, f21, f22 = filter_coefficients(p.filter_frequency, dt)
    x, y, v = 1.0, 1.0, 0.0  # error of the state, of the output, output velocity; target at 0
    peak = 0.0
    for n in range(1, int(30.0 / dt)):
        x -= dt * _gain(abs(x), p, g_hi) * x
        y, v = f11 * y + f12 * v + (1.0 - f11) * x, f21 * y + f22 * v - f21 * x
        peak = max(peak, abs(v))
        past_peak = y < 0.5
        if past_peak and abs(v) < fraction * peak:
            return n * dt
    return 30.0
