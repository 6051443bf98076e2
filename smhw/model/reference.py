"""The servo loop written plainly with numpy: the readable definition the compiled kernel must match.

:class:`ReferenceController` is a :class:`~smhw.model.controller.Controller` whose steps run here
instead of in :mod:`smhw.model.kernel`; everything else (targets, outputs) is shared. It is about
two orders of magnitude slower, and exists for the tests and for reading.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from smhw.model import kinematics
from smhw.model.chains import Chain
from smhw.model.controller import Controller
from smhw.model.layout import (
    ANGLES,
    CS_CURSOR,
    CS_DOMINANT,
    CS_HAS_MEAS,
    CS_STEPS,
    CSF_ERROR,
    CSF_T0,
    KERNELS,
    ORIENTATION,
    POSITION,
    ROW_D,
    ROW_G_HI,
    ROW_KERNEL,
    ROW_MID,
    ROW_VALUE,
    ROW_WIDTH,
    WINDOW,
    filter_coefficients,
)
from smhw.model.rotations import quat_matrix

F64 = NDArray[np.float64]


def gain(eps: float, chain: Chain, g_hi: float) -> float:
    """The sigmoid g(eps): g_lo far from the target, rising to g_hi (the blended targets' gain at the
    target) as the normalised error goes to 0."""
    p = chain.loop
    z = min(50.0, max(-50.0, (p.gain_knee - eps) / p.gain_width))
    return p.gain_low + (g_hi - p.gain_low) / (1.0 + math.exp(-z))


def spline_step(u: float) -> float:
    """Distribution function of the centred quadratic B-spline (support [-1.5, 1.5]), a C2 step.

    Its steps at unit spacing add up to the weights of a uniform cubic B-spline, which sum to one
    at every instant: the virtual target keeps moving through evenly spaced targets."""
    if u <= -1.5:
        return 0.0
    if u >= 1.5:
        return 1.0
    if u < -0.5:
        return (u + 1.5) ** 3 / 6.0
    if u > 0.5:
        return 1.0 - (1.5 - u) ** 3 / 6.0
    return 0.5 + 0.75 * u - u**3 / 3.0


def crossover(row: F64, t: float) -> float:
    """Share of the step from the previous row to ``row`` at time t (a logistic or a spline step;
    see coarticulation)."""
    if row[ROW_KERNEL] == KERNELS["spline"]:
        return spline_step((t - row[ROW_MID]) / row[ROW_WIDTH])
    z = min(50.0, max(-50.0, (t - row[ROW_MID]) / row[ROW_WIDTH]))
    return 1.0 / (1.0 + math.exp(-z))


def blend(
    rows: list[F64], cursor: int, t: float, width: int, quaternion: bool
) -> tuple[F64, int, int, float, float]:
    """Eq. 2.2 as a virtual target: (value, cursor, dominant row, blended amplitude, blended gain
    at the target).

    The value is the last completed row's plus every step under way, each weighted by its crossover:
    at most WINDOW of them; when more are under way, whichever end has less share left is left out.
    """
    done = 1.0 - 1e-12
    while cursor + 1 < len(rows) and crossover(rows[cursor + 1], t) >= done:
        cursor += 1
    while cursor + WINDOW + 1 < len(rows):
        # more steps under way than the window holds: leave out whichever end has less share left
        # (the oldest counts as done only once the newest outside the window has more share)
        newest = crossover(rows[cursor + WINDOW + 1], t)
        # a tie (targets evenly spaced put it exactly on a tick): the newest waits, here and in
        # the kernel, whatever the last bit of the exponentials
        if newest <= 1e-12 or newest <= 1.0 - crossover(rows[cursor + 1], t) + 1e-12:
            break
        cursor += 1
    value = rows[cursor][ROW_VALUE : ROW_VALUE + width].copy()
    amplitude = float(rows[cursor][ROW_D])
    g_hi = float(rows[cursor][ROW_G_HI])
    dominant = cursor
    for r in range(cursor + 1, min(len(rows), cursor + WINDOW + 1)):
        f = crossover(rows[r], t)
        if f <= 1e-12:
            break
        new = rows[r][ROW_VALUE : ROW_VALUE + width]
        if quaternion:  # q and -q are one rotation: lerp toward the nearer, then normalise
            side = -1.0 if float(value @ new) < 0.0 else 1.0
            value = (1.0 - f) * value + f * side * new
            value /= np.linalg.norm(value)
        else:
            value += f * (new - rows[r - 1][ROW_VALUE : ROW_VALUE + width])
        amplitude += f * float(rows[r][ROW_D] - rows[r - 1][ROW_D])
        g_hi += f * float(rows[r][ROW_G_HI] - rows[r - 1][ROW_G_HI])
        if f >= 0.5:
            dominant = r
    return value, cursor, dominant, amplitude, g_hi


class ReferenceController(Controller):
    """Same model and API as :class:`Controller`, stepped in numpy."""

    def _run(self, t: float) -> int:
        done = 0
        chains = self.body.chains
        while True:
            nexts = [
                (self.cstate_f[c, CSF_T0] + (self.cstate_i[c, CS_STEPS] + 1) / chains[c].loop.rate, c)
                for c in range(len(chains))
            ]
            due = [(tn, c) for tn, c in nexts if tn <= t + 1e-9 / chains[c].loop.rate]
            if not due:
                return done
            best = min(tn for tn, _ in due)
            c = next(c for tn, c in due if tn <= best + 1e-12)  # the earliest; ties: body order
            t_step = self.cstate_f[c, CSF_T0] + self.cstate_i[c, CS_STEPS] / chains[c].loop.rate
            if self._chain_active(c):
                self._step(c, t_step)
            self.cstate_i[c, CS_STEPS] += 1
            done += 1

    def _chain_active(self, c: int) -> bool:
        if any(self._seg[c, kind, 1] > 1 for kind in range(3)):
            return True
        return self.body.chains[c].loop.observe == "measured" and bool(self.cstate_i[c, CS_HAS_MEAS])

    def _rows(self, c: int, kind: int) -> list[F64]:
        start, count = self._seg[c, kind]
        return [self._tgt[start + k] for k in range(count)]

    def _blend(
        self, c: int, kind: int, t: float, width: int, quaternion: bool = False
    ) -> tuple[F64, float, float]:
        value, cursor, dominant, amplitude, g_hi = blend(
            self._rows(c, kind), int(self.cstate_i[c, CS_CURSOR + kind]), t, width, quaternion
        )
        self.cstate_i[c, CS_CURSOR + kind] = cursor
        self.cstate_i[c, CS_DOMINANT + kind] = dominant
        return value, amplitude, g_hi

    def _step(self, c: int, t: float) -> None:
        chain = self.body.chains[c]
        p = chain.loop
        sl = self._slices[chain.name]
        dt = 1.0 / p.rate
        measured = p.observe == "measured" and bool(self.cstate_i[c, CS_HAS_MEAS])
        qo = (self.qm if measured else self.q)[sl].copy()
        pos_on, ori_on, ang_on = (self._seg[c, kind, 1] > 1 for kind in (POSITION, ORIENTATION, ANGLES))
        dq = np.zeros(chain.dof)
        if pos_on or ori_on:
            poses = self._poses(self.qm if measured else self.q)
            root = kinematics.chain_root(self.body, chain.name, poses)
            ej = kinematics.end_jacobian(chain, qo, root)
            rows: list[F64] = []
            errors: list[F64] = []
            if pos_on:
                target, amp, g_hi = self._blend(c, POSITION, t, 3)
                e = ej.position - target
                self.cstate_f[c, CSF_ERROR + POSITION] = np.linalg.norm(e)
                g = gain(float(np.linalg.norm(e)) / max(amp, p.min_distance), chain, g_hi)
                rows.append(ej.linear)
                errors.append(g * e)
            if ori_on:
                quat, amp, g_hi = self._blend(c, ORIENTATION, t, 4, quaternion=True)
                rt = quat_matrix(quat)
                e_o: F64 = 0.5 * np.sum(np.cross(rt.T, ej.rotation.T), axis=0)
                self.cstate_f[c, CSF_ERROR + ORIENTATION] = np.linalg.norm(e_o)
                g = gain(float(np.linalg.norm(e_o)) / max(amp, p.min_angle), chain, g_hi)
                rows.append(p.orientation_scale * ej.angular)
                errors.append(g * p.orientation_scale * e_o)
            jac = np.vstack(rows)
            err = np.concatenate(errors)
            if p.position_metric == "dls":
                mu = p.damping * max(chain.reach, 1e-3)
                dq -= jac.T @ np.linalg.solve(jac @ jac.T + mu * mu * np.eye(len(err)), err)
            else:
                k = 0
                if pos_on:
                    dq -= jac[0:3].T @ err[0:3] / max(chain.reach, 1e-3) ** 2
                    k = 3
                if ori_on:
                    dq -= jac[k : k + 3].T @ err[k : k + 3] / p.orientation_scale**2
        if ang_on:
            target, amp, g_hi = self._blend(c, ANGLES, t, chain.dof)
            mask = self.tracks.angle_mask[sl] > 0
            diff = np.where(mask, qo - target, 0.0)
            self.cstate_f[c, CSF_ERROR + ANGLES] = np.linalg.norm(diff)
            dq -= gain(float(np.linalg.norm(diff)) / max(amp, p.min_angle), chain, g_hi) * diff
        q = self.q[sl]
        lo, hi = chain.lower, chain.upper
        over = q > hi - p.limit_margin
        under = ~over & (q < lo + p.limit_margin)
        dq -= np.where(over, p.limit_gain * (q - (hi - p.limit_margin)), 0.0)
        dq -= np.where(under, p.limit_gain * (q - (lo + p.limit_margin)), 0.0)
        q_new = np.clip(q + dt * dq, lo, hi)
        f11, f12, f21, f22 = filter_coefficients(p.filter_frequency, dt)
        y, v = self.y[sl], self.v[sl]
        y_new = f11 * y + f12 * v + (1.0 - f11) * q_new
        v_new = f21 * y + f22 * v - f21 * q_new
        clamped = (y_new > hi) | (y_new < lo)
        self.q[sl] = q_new
        self.y[sl] = np.clip(y_new, lo, hi)
        self.v[sl] = np.where(clamped, 0.0, v_new)
