"""The signing space of one body: body sites, heights, lateral positions and depths in metres.

Every symbolic place of the language is a fraction of the body's own measures, read from its
kinematic chains (shoulder positions, upper-arm and forearm lengths), so the same gesture fits a
1.75 m human model, a child-sized one or a puppet. The body's stature is estimated from the arm
(upper arm + forearm = 0.332 H, motor-science.md §4.1); heights and depths of the face and trunk
are fractions of that stature measured from the shoulder line (0.818 H), laid out from common
anthropometric proportions [R: design values, not from the seed paper].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from smhw.errors import ConfigError
from smhw.gesture import vocabulary as V
from smhw.gesture.errors import Span
from smhw.gesture.handshapes import HandGeometry
from smhw.gesture.syntax import Location, Size
from smhw.model import kinematics
from smhw.model.chains import Body, Chain

F64 = NDArray[np.float64]
Side = Literal["right", "left"]

ARM_FRACTION = 0.186 + 0.146
"""Upper arm + forearm as a fraction of stature (Drillis & Contini, motor-science.md §4.1)."""
SHOULDER_HEIGHT = 0.818
"""Shoulder height as a fraction of stature; the body frame's origin sits on the shoulder line."""

_SITES: dict[str, tuple[float, float, float]] = {
    # site: (height, front surface, half-width of the pair) as fractions of stature
    "head": (0.935, 0.050, 0.0),
    "forehead": (0.955, 0.055, 0.0),
    "eyes": (0.936, 0.050, 0.0),
    "nose": (0.915, 0.065, 0.0),
    "mouth": (0.895, 0.055, 0.0),
    "chin": (0.870, 0.050, 0.0),
    "neck": (0.845, 0.035, 0.0),
    "shoulders": (0.818, 0.045, 0.0),
    "chest": (0.720, 0.065, 0.0),
    "stomach": (0.630, 0.060, 0.0),
    "waist": (0.580, 0.055, 0.0),
    "ear": (0.925, -0.005, 0.044),
    "cheek": (0.905, 0.040, 0.030),
    "temple": (0.950, 0.030, 0.038),
    "shoulder": (0.818, 0.030, -1.0),
}
"""-1 as a half-width: the shoulder joint's own lateral position."""
HEAD_HEIGHT = _SITES["head"][0]
"""Height of the head site as a fraction of stature (where the stick figure's head is drawn)."""
_LATERAL_NORMAL = ("ear", "temple")
"""Sites whose surface faces sideways: depths are measured outward from the head."""


@dataclass(frozen=True)
class HandSide:
    """One arm and its hand as the compiler uses them."""

    side: Side
    arm: str
    hand: str | None
    shoulder: F64
    rest_position: F64
    rest_rotation: F64
    fingers_local: F64
    """Unit finger direction in the arm's end frame (wrist to palm centre)."""
    palm_local: F64 | None
    """Unit palm normal in the arm's end frame (the way the fingers flex), None without a hand."""
    reach: float
    hand_geometry: HandGeometry | None
    rest_angles: dict[str, float]

    def orientation(self, palm: F64, fingers: F64) -> F64:
        """Rotation of the arm's end frame that puts the palm and fingers along ``palm``, ``fingers``."""
        if self.palm_local is None:
            raise ConfigError(f"{self.arm} has no hand chain: palm orientation is undefined")
        world = _frame(fingers, palm)
        local = _frame(self.fingers_local, self.palm_local)
        out: F64 = world @ local.T
        return out

    def rest_palm_fingers(self) -> tuple[F64, F64]:
        """Palm and finger directions of the rest pose."""
        fingers = self.rest_rotation @ self.fingers_local
        palm = self.rest_rotation @ (
            self.palm_local if self.palm_local is not None else _any_normal(self.fingers_local)
        )
        return palm, fingers


def _frame(fingers: F64, palm: F64) -> F64:
    f = fingers / np.linalg.norm(fingers)
    p = palm - f * float(palm @ f)
    p /= np.linalg.norm(p)
    return np.column_stack([f, p, np.cross(f, p)])


def _any_normal(v: F64) -> F64:
    a = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    n = np.cross(v, a)
    out: F64 = n / np.linalg.norm(n)
    return out


class SigningSpace:
    """Symbolic places of the language resolved for one body (see the module docstring)."""

    def __init__(self, body: Body) -> None:
        self.body = body
        self.sides: dict[Side, HandSide] = {}
        for side in ("right", "left"):
            arm = f"{side}_arm"
            if arm not in body.chain_names or not body.chain(arm).cartesian:
                continue
            self.sides[side] = _hand_side(body, side)
        if not self.sides:
            raise ConfigError(
                f"body {body.name!r} has no right_arm or left_arm chain with an end point, so it cannot "
                "sign; gestures need arms named like the human model's (e.g. --config signer or human)"
            )
        first = next(iter(self.sides.values()))
        self.arm_length = _arm_length(body.chain(first.arm))
        self.stature = self.arm_length / ARM_FRACTION
        ys = [abs(float(s.shoulder[1])) for s in self.sides.values()]
        self.shoulder_half_width = max(ys) if max(ys) > 0 else 0.13 * self.stature
        self.shoulder_z = float(np.mean([s.shoulder[2] for s in self.sides.values()]))
        self.shoulder_x = float(np.mean([s.shoulder[0] for s in self.sides.values()]))

    def side(self, side: Side, span: Span | None = None) -> HandSide:
        if side not in self.sides:
            msg = f"body {self.body.name!r} has no {side}_arm chain"
            if span is not None:
                raise span.error(msg, "use the other hand, or a body config with both arms")
            raise ConfigError(msg)
        return self.sides[side]

    def ipsi(self, side: Side) -> F64:
        """Unit vector toward the hand's own side."""
        return np.array([0.0, -1.0 if side == "right" else 1.0, 0.0])

    def direction(self, words: tuple[str, ...], side: Side) -> F64:
        """Unit vector of a compound direction for the hand on ``side``."""
        v = np.zeros(3)
        for w in words:
            if w == "ipsi":
                v += self.ipsi(side)
            elif w == "contra":
                v -= self.ipsi(side)
            else:
                v += np.array(V.BASE_DIRECTIONS[w])
        out: F64 = v / np.linalg.norm(v)
        return out

    def length(self, size: Size | None, default: str = "medium") -> float:
        """A path amplitude in m: a size word scaled by the arm's length, or an explicit length."""
        if size is not None and size.value is not None:
            return size.value
        word = size.word if size is not None and size.word else default
        return V.SIZES[word] * self.arm_length

    def medium(self) -> float:
        return V.SIZES["medium"] * self.arm_length

    def site(self, site: str, side: Side, lateral: str | None) -> tuple[F64, F64]:
        """(surface point, outward unit normal) of a body site for the hand on ``side``."""
        h, front, half = _SITES[site]
        H = self.stature
        z = self.shoulder_z + (h - SHOULDER_HEIGHT) * H
        x = self.shoulder_x + front * H
        if site in V.SIDED_SITES:
            which = side
            if lateral is not None:
                sign = self._lateral_factor(lateral, side)
                which = "left" if sign > 0 else "right" if sign < 0 else side
            y_abs = self.shoulder_half_width if half < 0 else half * H
            y = y_abs if which == "left" else -y_abs
            normal = (
                np.array([0.0, 1.0 if y > 0 else -1.0, 0.0])
                if site in _LATERAL_NORMAL
                else np.array([1.0, 0.0, 0.0])
            )
            return np.array([x, y, z]), normal
        y = 0.0 if lateral is None else self._lateral_factor(lateral, side) * self.shoulder_half_width
        return np.array([x, y, z]), np.array([1.0, 0.0, 0.0])

    def _lateral_factor(self, lateral: str, side: Side) -> float:
        if lateral in V.LATERALS:
            return V.LATERALS[lateral]
        f = V.SIDED_LATERALS[lateral]
        return f if side == "left" else -f

    def location(self, loc: Location, side: Side) -> F64:
        """The palm-centre position (m, body frame) for ``at SITE [LATERAL] [DEPTH]``."""
        point, normal = self.site(loc.site, side, loc.lateral)
        depth = loc.depth or (V.DEFAULT_DEPTH if loc.site in V.HEIGHTS else "touching")
        out: F64 = point + normal * V.DEPTHS[depth] * self.arm_length
        return out

    def reachable(self, position: F64, side: Side, margin: float = 0.97) -> bool:
        s = self.sides[side]
        return float(np.linalg.norm(position - s.shoulder)) <= margin * s.reach


def _arm_length(chain: Chain) -> float:
    """Shoulder to wrist: the reach less the wrist-to-palm-centre offset."""
    offset = float(np.linalg.norm(chain.end_offset))
    return chain.reach - offset


def _hand_side(body: Body, side: Side) -> HandSide:
    arm = body.chain(f"{side}_arm")
    poses = {c.name: c.rest for c in body.chains}
    rest_x, rest_r = kinematics.end_frame(body, arm.name, poses)
    root = kinematics.chain_root(body, arm.name, poses)
    first = kinematics.ancestors(arm, arm.end_joint)[-1]
    shoulder = kinematics.joint_frames(arm, arm.rest, root).before[first][:3, 3].copy()
    offset = arm.end_offset
    fingers_local = (
        offset / np.linalg.norm(offset) if np.linalg.norm(offset) > 1e-9 else np.array([0.0, 0.0, -1.0])
    )
    hand_name = f"{side}_hand" if f"{side}_hand" in body.chain_names else None
    palm_local = None
    geometry = None
    rest_angles: dict[str, float] = {}
    if hand_name is not None:
        hand = body.chain(hand_name)
        palm_local = _palm_local(body, arm, hand, fingers_local)
        margin = hand.loop.limit_margin + 0.01
        geometry = HandGeometry({j.name: (j.lower, j.upper) for j in hand.joints}, margin)
        rest_angles = {j.name: j.rest for j in hand.joints}
    return HandSide(
        side,
        arm.name,
        hand_name,
        shoulder,
        rest_x,
        rest_r,
        fingers_local,
        palm_local,
        arm.reach,
        geometry,
        rest_angles,
    )


def _palm_local(body: Body, arm: Chain, hand: Chain, fingers_local: F64) -> F64 | None:
    """The palm normal in the arm's end frame: the way a long finger's tip moves when it flexes."""
    names = hand.joint_names
    for finger in ("middle", "index", "ring", "little"):
        flex, nxt = f"{finger}_mcp_flex", f"{finger}_pip"
        if flex not in names or nxt not in names:
            continue
        pose = kinematics.joint_frames(hand, np.zeros(hand.dof))
        j, k = hand.joint_index(flex), hand.joint_index(nxt)
        axis = pose.before[j][:3, :3] @ hand.joints[j].axis
        lever = pose.before[k][:3, 3] - pose.before[j][:3, 3]
        motion = np.cross(axis, lever)
        if np.linalg.norm(motion) < 1e-9:
            continue
        # the hand's base frame is its root frame (the arm's joint hand.root_joint) after root_origin;
        # express the motion in the arm's end frame
        poses = {c.name: np.zeros(c.dof) for c in body.chains}
        root = kinematics.chain_root(body, hand.name, poses)
        _, end_r = kinematics.end_frame(body, arm.name, poses)
        world = root[:3, :3] @ motion
        local = end_r.T @ world
        local = local - fingers_local * float(local @ fingers_local)
        if np.linalg.norm(local) < 1e-9:
            continue
        out: F64 = local / np.linalg.norm(local)
        return out
    return None


def angle_of(size: Size | None, default: str = "medium") -> float:
    """A wrist-movement amplitude (rad)."""
    if size is not None and size.value is not None:
        return size.value
    word = size.word if size is not None and size.word else default
    return V.ANGLE_SIZES[word]


def isochronous(duration: float, amplitude: float, reference: float) -> float:
    """``duration`` for the reference amplitude, scaled to ``amplitude`` by the isochrony exponent."""
    if amplitude <= 0 or reference <= 0:
        return duration
    return duration * math.pow(amplitude / reference, V.ISOCHRONY)
