"""Arm postures for a hand placement: the joint angles that put the palm centre at a point with the
palm and fingers along given directions, comfortably inside every joint limit.

Why the compiler needs this: a hand orientation is reached through the whole arm (the upper arm's
rotation, pronation, the wrist), and the human ranges of motion leave only some palm/finger
directions reachable at each place. Driving the loop with an orientation target from the rest pose
lets its gradient descent run into joint limits for many combinations (docs/gestures.md,
"Orientation"), so the compiler solves a bounded least-squares inverse kinematics once per key
(position exact when reachable, orientation as close as the limits allow, a small pull toward the
rest pose to choose among redundant arms) and hands the model both the Cartesian position and the
joint angles. At a key the two agree, so the loop converges to the posture; between keys the
position target keeps the hand's path and speed profile the model's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from smhw.model import kinematics
from smhw.model.chains import Body

F64 = NDArray[np.float64]

POSITION_SCALE = 0.0005
"""m: a position residual of this size costs as much as ORIENTATION_SCALE of orientation."""
ORIENTATION_SCALE = 0.03
"""rad."""
COMFORT = 0.05
"""Weight (per rad) of the pull toward the rest pose; only decides among postures that fit equally."""
EXTRA_MARGIN = 0.03
"""rad kept inside the loop's limit barrier zone, so a resolved posture never touches the barrier."""


@dataclass(frozen=True)
class ArmPose:
    angles: F64
    position_error: float
    """m between the requested and the achieved palm centre."""
    orientation_error: float
    """rad between the requested and the achieved hand orientation."""


def rotation_vector(r: F64) -> F64:
    """Axis * angle of a rotation matrix (robust near 0 and pi)."""
    c = max(-1.0, min(1.0, (float(np.trace(r)) - 1.0) / 2.0))
    angle = math.acos(c)
    if angle < 1e-9:
        return np.zeros(3)
    if angle < math.pi - 1e-4:
        w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2.0 * math.sin(angle))
    else:
        b = (r + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(b)))
        w = b[:, k] / math.sqrt(max(b[k, k], 1e-12))
        w /= np.linalg.norm(w)
    out: F64 = w * angle
    return out


class ArmPoser:
    """Solves postures for one arm chain of a body."""

    def __init__(self, body: Body, arm: str) -> None:
        self.chain = body.chain(arm)
        poses = {c.name: c.rest for c in body.chains}
        self.root = kinematics.chain_root(body, arm, poses)
        margin = self.chain.loop.limit_margin + EXTRA_MARGIN
        lo, hi = self.chain.lower + margin, self.chain.upper - margin
        mid = 0.5 * (self.chain.lower + self.chain.upper)
        self.lower = np.where(lo < hi, lo, mid - 1e-6)
        self.upper = np.where(lo < hi, hi, mid + 1e-6)
        self.rest = np.clip(self.chain.rest, self.lower, self.upper)
        n = self.chain.dof
        self._seeds = [self.rest]
        # a few spread-out starting postures for a first key (the solver is local)
        rng = np.random.default_rng(12345)
        for _ in range(4):
            self._seeds.append(self.lower + rng.uniform(0.25, 0.75, n) * (self.upper - self.lower))

    def _residual(self, q: F64, position: F64, rotation: F64 | None) -> F64:
        ej = kinematics.end_jacobian(self.chain, q, self.root)
        turn = [] if rotation is None else [rotation_vector(ej.rotation @ rotation.T) / ORIENTATION_SCALE]
        return np.concatenate([(ej.position - position) / POSITION_SCALE, *turn, COMFORT * (q - self.rest)])

    def _jacobian(self, q: F64, position: F64, rotation: F64 | None) -> F64:
        ej = kinematics.end_jacobian(self.chain, q, self.root)
        turn = [] if rotation is None else [ej.angular / ORIENTATION_SCALE]
        return np.vstack([ej.linear / POSITION_SCALE, *turn, COMFORT * np.eye(self.chain.dof)])

    def _solve_from(self, seed: F64, position: F64, rotation: F64 | None) -> tuple[F64, float]:
        res = least_squares(
            self._residual,
            np.clip(seed, self.lower, self.upper),
            jac=self._jacobian,
            bounds=(self.lower, self.upper),
            args=(position, rotation),
            method="trf",
            xtol=1e-9,
            ftol=1e-9,
            max_nfev=100,
        )
        return np.asarray(res.x, dtype=float), float(res.cost)

    def solve(self, position: F64, rotation: F64 | None, seed: F64 | None = None) -> ArmPose:
        """The best posture near ``seed`` (the previous key's posture keeps a movement continuous).

        ``rotation`` None: the position alone (an arm without a hand has no palm to orient)."""
        best_q, best_cost = self._solve_from(self.rest if seed is None else seed, position, rotation)
        pose = self.pose(best_q, position, rotation)
        if seed is None or pose.orientation_error > math.radians(10) or pose.position_error > 0.005:
            for s in self._seeds:
                q, cost = self._solve_from(s, position, rotation)
                if cost < best_cost - 1e-9:
                    best_q, best_cost = q, cost
            pose = self.pose(best_q, position, rotation)
        return pose

    def pose(self, q: F64, position: F64, rotation: F64 | None) -> ArmPose:
        ej = kinematics.end_jacobian(self.chain, q, self.root)
        return ArmPose(
            q,
            float(np.linalg.norm(ej.position - position)),
            0.0 if rotation is None else float(np.linalg.norm(rotation_vector(ej.rotation @ rotation.T))),
        )
