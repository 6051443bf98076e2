"""A stick figure of a body in one pose: its chains, where they are mounted, and the torso and head
of a body that has them.

Chains come from the body's own kinematics (:mod:`smhw.model.kinematics`), so a puppet is drawn
with its own geometry. A torso and a head are drawn only for a body whose config gives a stature
(:attr:`smhw.model.chains.Body.stature`: the human model and the configs built on it), from the
human proportions at that height; any other body (a pair of arms, a lamp, a biped frame) is
drawn as what it has: its chains, and a dot where each is fixed to the body frame.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smhw.gesture.space import HEAD_HEIGHT, SHOULDER_HEIGHT
from smhw.model import kinematics
from smhw.model.chains import Body

F64 = NDArray[np.float64]

# the human figure's own parts, as fractions of the stature; its shoulders are the body's arm
# mounts and its head and shoulder heights those of smhw.gesture.space
HIPS_HEIGHT = 0.530
HIP_HALF_WIDTH = 0.0955
HEAD_RADIUS = 0.065


@dataclass(frozen=True)
class Skeleton:
    """Line strips (each an (n, 3) array, m, body frame), the chains' mounts, the head if any."""

    strips: list[tuple[str, F64]]
    """(kind, points): kind is 'torso', 'arm', 'hand' or 'leg'."""
    mounts: F64
    """(k, 3): where the chains hung from the body frame are fixed to it."""
    head: tuple[F64, float] | None
    """Centre and radius; None for a body without a head."""

    def points(self) -> F64:
        """Every point the figure covers (the head as its bounding box), for the axes' limits."""
        parts = [pts for _, pts in self.strips] + [self.mounts]
        if self.head is not None:
            centre, r = self.head
            parts.append(np.array([centre - r, centre + r]))
        out: F64 = np.vstack(parts) if parts else np.zeros((0, 3))
        return out


def chain_points(body: Body, name: str, poses: Mapping[str, F64]) -> list[F64]:
    """Strips of one chain for joint vectors ``poses``: one per branch (a finger), root to tip."""
    chain = body.chain(name)
    root = kinematics.chain_root(body, name, dict(poses))
    pose = kinematics.joint_frames(chain, poses[name], root)
    positions = pose.before[:, :3, 3]
    children: dict[int, list[int]] = {}
    for i, j in enumerate(chain.joints):
        children.setdefault(j.parent, []).append(i)
    leaves = [i for i in range(chain.dof) if i not in children]
    strips = []
    base = (root @ chain.root_origin)[:3, 3]
    for leaf in leaves:
        path = kinematics.ancestors(chain, leaf)[::-1]
        pts = [base, *(positions[j] for j in path)]
        if chain.cartesian and leaf == chain.end_joint:
            frame = pose.after[chain.end_joint]
            pts.append(frame[:3, :3] @ chain.end_offset + frame[:3, 3])
        elif len(path) >= 2:
            # a finger ends past its last joint: extend by 0.7 of its last segment, along it
            pts.append(pts[-1] + 0.7 * (pts[-1] - pts[-2]))
        strips.append(_dedupe(np.array(pts)))
    return strips


def _dedupe(pts: F64) -> F64:
    keep = [0]
    for i in range(1, len(pts)):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) > 1e-6:
            keep.append(i)
    out: F64 = pts[keep]
    return out


def _kind(body: Body, name: str) -> str:
    chain = body.chain(name)
    if not chain.cartesian or name.endswith("_hand"):
        return "hand"
    return "leg" if name.endswith("_leg") else "arm"


def skeleton(body: Body, poses: Mapping[str, F64]) -> Skeleton:
    """The figure of ``body`` with joint vectors ``poses`` (see the module docstring)."""
    strips: list[tuple[str, F64]] = []
    for chain in body.chains:
        kind = _kind(body, chain.name)
        for pts in chain_points(body, chain.name, poses):
            strips.append((kind, pts))
    mounts = np.array([c.root_origin[:3, 3] for c in body.chains if c.root_chain is None]).reshape(-1, 3)
    head: tuple[F64, float] | None = None
    if body.stature is not None:
        torso, head = human_torso(body, body.stature)
        strips.extend(("torso", pts) for pts in torso)
    return Skeleton(strips, mounts, head)


def human_torso(body: Body, stature: float) -> tuple[list[F64], tuple[F64, float]]:
    """Shoulder bar, spine, hips and neck strips and the head (centre, radius) of the human figure
    of height ``stature``, in the human model's body frame (origin on the shoulder line). The
    shoulder bar runs from arm mount to arm mount through the neck: the shoulders are where the
    body's arms are (its config), not a second copy of the proportion here; no arm, no bar."""
    h = stature
    neck = np.zeros(3)
    pelvis = np.array([0.0, 0.0, (HIPS_HEIGHT - SHOULDER_HEIGHT) * h])
    arms = [c for c in body.chains if c.root_chain is None and _kind(body, c.name) == "arm"]
    mounts = sorted((c.root_origin[:3, 3] for c in arms), key=lambda p: float(p[1]))
    bar: list[F64] = []  # no arm, no bar; one arm: mount to neck; two: mount to mount through it
    if mounts:
        bar.append(np.array([mounts[0], neck, mounts[-1]] if len(mounts) > 1 else [mounts[0], neck]))
    hips = np.array([0.0, HIP_HALF_WIDTH * h, 0.0])
    centre = np.array([0.0, 0.0, (HEAD_HEIGHT - SHOULDER_HEIGHT) * h])
    radius = HEAD_RADIUS * h
    strips = [
        *bar,
        np.array([neck, pelvis]),
        np.array([pelvis - hips, pelvis, pelvis + hips]),
        np.array([neck, centre - [0.0, 0.0, radius]]),
    ]
    return strips, (centre, radius)
