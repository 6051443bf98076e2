"""Compile gestures into spatio-temporal targets for one body (the GeSSyCa step of the seed, §3.2.1).

Each hand follows a timeline of BML phases: preparation (start -> ready), an optional pre-stroke
hold (ready -> stroke_start), the stroke (stroke_start -> stroke_end), an optional post-stroke hold
(stroke_end -> relax) and the retraction (relax -> end). Every phase becomes *keys*: a hand state
(palm-centre position, palm and finger directions, handshape) to be reached at a time ``t`` after
moving for ``move`` seconds. Keys become :class:`~smhw.model.targets.Target` s: arm keys give the
palm-centre position plus the arm's joint angles for that hand orientation
(:mod:`smhw.gesture.armpose`), hand keys the finger angles. A key stays until the next key of its
chain has to start moving (an explicit dwell key), and its Gaussian width follows the moves around
it. Gestures of an utterance are appended key after key: the model's coarticulation blends them,
nothing else does. Only the last gesture retracts (or a hand the next gesture does not use, or an
explicit ``rest``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from smhw.gesture import vocabulary as V
from smhw.gesture.armpose import ArmPoser
from smhw.gesture.errors import Span
from smhw.gesture.follow import needed_stretch
from smhw.gesture.handshapes import Handshape, hand_angles
from smhw.gesture.space import HandSide, Side, SigningSpace, angle_of, isochronous
from smhw.gesture.syntax import Direction, Gesture, Location, Posture, Repeat, Step
from smhw.gesture.widths import MIN_SIGMA, widths
from smhw.model import kinematics
from smhw.model.rotations import axis_angle
from smhw.model.targets import Target

F64 = NDArray[np.float64]
_MIRROR = np.array([1.0, -1.0, 1.0])
CIRCLE_POINTS = 8
"""Targets per turn of a circle, on it: at the top, bottom and sides (the targets span the size both
ways; 6 spanned only 0.87 of it across), few enough to leave the rounding to the model."""
ARC_POINTS = 3
MIN_MOVE = 0.05
"""s: the shortest move between two keys (a key's Gaussian needs room)."""
POINT_AT_MIN = 0.01
"""m: ``point at`` a place closer to the hand than this has no direction to point in."""
JUNCTION = 2.0
"""Moves more than this many times longer than their neighbour's get a split key between them."""
LONG_MOVE = 0.45
"""s: preparations and retractions at least this long are subdivided in joint space."""
SUBSTEPS = 3
READY_LEAD = 0.4
"""s: the preparation's targets reach the ready posture this long before the ``ready`` sync point
(at most :data:`MAX_LEAD` of the preparation). The arm follows its targets through the loop about
that much later (a target's step takes the loop's movement time, 0.75 s, to be made; on the lexicon
the hand is closest to its ready posture 0.3-0.6 s after the preparation's last target), so the
arm itself, not only its target, is at the ready posture by ``ready``: the phases' durations are
the arm's, and a stroke does not pull the target away before the arm has arrived."""
MAX_LEAD = 0.5
ORIENTATION_WARNING = math.radians(20)
"""A hand orientation the arm cannot reach closer than this is reported."""
POSITION_WARNING = 0.01


@dataclass
class HandState:
    """Where one hand is: palm-centre position (m), unit palm normal and finger direction, shape."""

    position: F64
    palm: F64
    fingers: F64
    shape: Handshape | None
    """None: the hand chain's rest angles."""
    at_rest: bool = False
    shape_span: Span | None = None
    """The statement that asked for ``shape`` (for the handshape's warnings)."""

    def copy(self, **changes: object) -> HandState:
        out = replace(self, **changes)  # type: ignore[arg-type]
        out.position = np.array(out.position, dtype=float)
        out.palm = np.array(out.palm, dtype=float)
        out.fingers = np.array(out.fingers, dtype=float)
        return out

    def mirrored(self) -> HandState:
        return self.copy(
            position=self.position * _MIRROR, palm=self.palm * _MIRROR, fingers=self.fingers * _MIRROR
        )


@dataclass
class Key:
    """One state of one hand to reach at ``t`` (s) after moving for ``move`` (s)."""

    t: float
    move: float
    state: HandState
    arm: bool
    hand: bool
    style: float
    label: str = ""
    dwell: bool = False
    """A copy of the previous key at the time the next move starts (the hand stays until then)."""
    sigma: float = MIN_SIGMA
    """s: standard deviation of its Gaussian weight; tau = 2 sigma^2."""
    orientation_error: float = 0.0
    """rad between the asked and the reachable hand orientation (set when the arm posture is solved)."""
    position_error: float = 0.0
    angles: F64 | None = None
    """The arm's joint angles for this key (arm keys, once solved)."""
    span: Span | None = None
    """The statement or step it comes from (for messages)."""
    asked: str = ""
    """The orientation as the user wrote it, for messages ('' for a step's intermediate keys)."""

    def shifted(self, dt: float) -> Key:
        return replace(self, t=self.t + dt)


@dataclass(frozen=True)
class Timeline:
    """The sync points (absolute s) of one hand in one gesture of the utterance."""

    gesture: str
    side: Side
    points: dict[str, float]
    performance: int = 0
    """Index of the performance (the gesture's place in the utterance)."""


@dataclass
class Score:
    """The compiled utterance: targets for the model plus what produced them."""

    targets: list[Target]
    timelines: list[Timeline]
    keys: dict[Side, list[Key]]
    duration: float
    """s: the end of the last phase (the last retraction, or the last hold)."""
    warnings: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    """The gesture files read (given, imported, found in a lexicon): what an output must not replace."""


@dataclass(frozen=True)
class Performance:
    """One gesture to perform in an utterance, with its options."""

    gesture: Gesture
    tempo: float = 1.0
    dominant: Literal["right", "left"] = "right"
    pause_before: float = 0.0
    rest_before: bool = False
    slower: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Stretch of the preparation, the stroke and the retraction (>= 1), set by the speed budget
    (:mod:`smhw.gesture.pace`)."""


# ---- directions and orientation helpers ----------------------------------------------------------


def _unit(v: F64) -> F64:
    n = float(np.linalg.norm(v))
    out: F64 = v / n
    return out


def _orthogonal(v: F64, to: F64) -> F64 | None:
    """``v`` made perpendicular to the unit vector ``to``; None if they are (nearly) parallel."""
    w = v - to * float(v @ to)
    n = float(np.linalg.norm(w))
    if n < 0.2:
        return None
    out: F64 = w / n
    return out


def _fallback_perpendicular(to: F64) -> F64:
    for cand in (np.array([0.0, 0.0, -1.0]), np.array([-1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        w = _orthogonal(cand, to)
        if w is not None:
            return w
    raise AssertionError("unreachable")


def _orient(state: HandState, palm: F64 | None = None, fingers: F64 | None = None) -> tuple[F64, F64]:
    """New (palm, fingers): the given directions, the others kept as close to the current ones as possible."""
    if palm is not None and fingers is not None:
        f = _unit(fingers)
        p0 = _orthogonal(palm, f)
        return (p0 if p0 is not None else _fallback_perpendicular(f)), f
    if palm is not None:
        p = _unit(palm)
        f1 = _orthogonal(state.fingers, p)
        if f1 is None:
            f1 = _orthogonal(-state.palm, p)
        return p, f1 if f1 is not None else _fallback_perpendicular(p)
    if fingers is not None:
        f = _unit(fingers)
        p1 = _orthogonal(state.palm, f)
        if p1 is None:
            p1 = _orthogonal(-state.fingers, f)
        return p1 if p1 is not None else _fallback_perpendicular(f), f
    return state.palm, state.fingers


# ---- one hand's context ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Context:
    """How to read the words of a step for the hand that performs it.

    ``word_side`` is the side ``ipsi``/``contra`` are read for; a hand derived from the dominant
    hand by symmetry reads them as the dominant hand does, then ``derived`` mirrors placements and
    ``reflect`` mirrors movements (mirrored and alternating; not symmetric).
    """

    space: SigningSpace
    side: Side
    word_side: Side
    derived: bool
    reflect: bool
    tempo: float
    style: float
    label: str

    def motion(self, v: F64) -> F64:
        out: F64 = v * _MIRROR if self.reflect else v
        return out

    def direction(self, d: Direction) -> F64:
        return self.motion(self.space.direction(d.words, self.word_side))

    def place(self, loc: Location) -> F64:
        p = self.space.location(loc, self.word_side)
        out: F64 = p * _MIRROR if self.derived else p
        return out

    def placed_direction(self, d: Direction) -> F64:
        """A posture direction (palm, fingers): mirrored for a derived hand in every two-hand mode."""
        v = self.space.direction(d.words, self.word_side)
        out: F64 = v * _MIRROR if self.derived else v
        return out

    def time(self, seconds: float) -> float:
        return max(MIN_MOVE, seconds / self.tempo)


# ---- steps ---------------------------------------------------------------------------------------


def _path_keys(
    ctx: _Context,
    state: HandState,
    offsets: Sequence[F64],
    fractions: Sequence[float],
    duration: float,
    style: float,
) -> tuple[list[Key], HandState]:
    keys = []
    for off, frac in zip(offsets, fractions, strict=True):
        s = state.copy(position=state.position + ctx.motion(off), at_rest=False)
        keys.append(Key(frac * duration, 0.0, s, True, False, style, ctx.label))
    prev = 0.0
    for k in keys:
        k.move, prev = k.t - prev, k.t
    return keys, keys[-1].state if keys else state


def _there_and_back(
    keys: list[Key], start: HandState, duration: float, times: int
) -> tuple[list[Key], float]:
    """The keys forth, then back through them in reverse to ``start``, ``times`` times."""
    out: list[Key] = []
    t0 = 0.0
    back_states = [k.state for k in reversed(keys[:-1])] + [start]
    back_t = [duration - k.t for k in reversed(keys[:-1])] + [duration]
    for _ in range(times):
        for k in keys:
            out.append(replace(k, t=t0 + k.t))
        t0 += duration
        for s, t in zip(back_states, back_t, strict=True):
            out.append(replace(keys[0], t=t0 + t, state=s))
        t0 += duration
    prev = 0.0
    for k in out:
        k.move, prev = k.t - prev, k.t
    return out, t0


def _perpendicular_default(u: F64, ctx: _Context) -> F64:
    if abs(float(u[2])) < 0.7:
        return np.array([0.0, 0.0, 1.0])
    return ctx.space.ipsi(ctx.word_side)


def _expand_step(step: Step, state: HandState, ctx: _Context) -> tuple[list[Key], float, HandState]:
    """Keys of one step (times from the step's start), its duration, and the state it ends in."""
    space = ctx.space
    kind = step.kind
    if kind == "pause":
        assert step.duration is not None
        return [], step.duration / ctx.tempo, state
    if kind == "point" and step.location is not None:
        return _point_at(step, state, ctx)
    if kind in ("straight", "arc", "zigzag", "wave", "point"):
        assert step.direction is not None
        u_words = space.direction(step.direction.words, ctx.word_side)
        d = space.length(step.size)
        base = V.MOVE_TIME * (V.ARC_FACTOR if kind == "arc" else 1.0)
        if kind in ("zigzag", "wave"):
            base = V.WIGGLE_TIME
        duration = ctx.time(
            step.duration if step.duration is not None else isochronous(base, d, space.medium())
        )
        style = ctx.style
        if kind in ("straight", "point"):
            offsets, fractions = [u_words * d], [1.0]
        elif kind == "arc":
            if step.bulge is not None:
                b = _orthogonal(space.direction(step.bulge.words, ctx.word_side), u_words)
                if b is None:
                    raise step.bulge.span.error(
                        "the bulge must point across the arc's direction, not along it"
                    )
            else:
                b = _perpendicular_default(u_words, ctx)
                b = (
                    _orthogonal(b, u_words)
                    if _orthogonal(b, u_words) is not None
                    else _fallback_perpendicular(u_words)
                )
            assert b is not None
            offsets, fractions = _arc_offsets(u_words, b, d)
        else:
            w = _orthogonal(_perpendicular_default(u_words, ctx), u_words)
            assert w is not None
            amp = (0.2 if kind == "zigzag" else 0.15) * d
            fractions = [0.125, 0.375, 0.625, 0.875, 1.0]
            signs = [1.0, -1.0, 1.0, -1.0, 0.0]
            offsets = [u_words * d * f + w * amp * s for f, s in zip(fractions, signs, strict=True)]
            style = V.STYLES["crisp"] if kind == "zigzag" else V.STYLES["fluid"]
        keys, end = _path_keys(ctx, state, offsets, fractions, duration, style)
        if kind == "point":
            palm, fingers = _orient(state, fingers=ctx.motion(u_words))
            end = end.copy(palm=palm, fingers=fingers)
            keys[-1].state = end
        if step.times:
            keys, total = _there_and_back(keys, state, duration, step.times)
            return keys, total, state
        return keys, duration, end
    if kind == "circle":
        return _circle(step, state, ctx)
    if kind == "to":
        assert step.location is not None
        goal = ctx.place(step.location)
        dist = float(np.linalg.norm(goal - state.position))
        duration = ctx.time(
            step.duration
            if step.duration is not None
            else isochronous(V.MOVE_TIME, max(dist, 0.01), space.medium())
        )
        end = state.copy(position=goal, at_rest=False)
        keys = [Key(duration, duration, end, True, False, ctx.style, ctx.label)]
        if step.times:
            keys, total = _there_and_back(keys, state, duration, step.times)
            return keys, total, state
        return keys, duration, end
    if kind in V.WRIST_MOVES:
        return _wrist(step, state, ctx)
    if kind == "shape":
        assert step.shape is not None
        duration = ctx.time(step.duration if step.duration is not None else V.CHANGE_TIME)
        new = state.copy(shape=step.shape, shape_span=step.span)
        if step.times:
            keys = []
            for i in range(step.times):
                keys.append(Key((2 * i + 1) * duration, duration, new, False, True, ctx.style, ctx.label))
                keys.append(Key((2 * i + 2) * duration, duration, state, False, True, ctx.style, ctx.label))
            return keys, 2 * step.times * duration, state
        return [Key(duration, duration, new, False, True, ctx.style, ctx.label)], duration, new
    if kind in ("palm", "fingers"):
        assert step.direction is not None
        v = ctx.direction(step.direction)
        palm, fingers = _orient(state, palm=v) if kind == "palm" else _orient(state, fingers=v)
        duration = ctx.time(step.duration if step.duration is not None else V.CHANGE_TIME)
        new = state.copy(palm=palm, fingers=fingers)
        if step.times:
            keys = []
            for i in range(step.times):
                keys.append(Key((2 * i + 1) * duration, duration, new, True, False, ctx.style, ctx.label))
                keys.append(Key((2 * i + 2) * duration, duration, state, True, False, ctx.style, ctx.label))
            return keys, 2 * step.times * duration, state
        return [Key(duration, duration, new, True, False, ctx.style, ctx.label)], duration, new
    raise step.span.error(f"movement '{kind}' is not implemented")  # pragma: no cover - the parser checks


def _point_at(step: Step, state: HandState, ctx: _Context) -> tuple[list[Key], float, HandState]:
    """``point at PLACE``: a straight move toward the place, the fingers ending pointed at it.

    The place is where ``at PLACE`` would put the palm. The move is the step's size (medium by
    default) but at most half the way there, so the hand ends pointing at the place from short of
    it rather than on or past it.
    """
    assert step.location is not None
    goal = ctx.place(step.location)
    to_goal = goal - state.position
    dist = float(np.linalg.norm(to_goal))
    if dist < POINT_AT_MIN:
        raise step.location.span.error(
            f"the hand is already at '{_place_words(step.location)}': there is nothing to point at",
            "point at a place away from the hand (its previous 'at' or 'to'), or use point DIRECTION",
        )
    u = to_goal / dist
    d = min(ctx.space.length(step.size), dist / 2)
    duration = ctx.time(
        step.duration if step.duration is not None else isochronous(V.MOVE_TIME, d, ctx.space.medium())
    )
    palm, fingers = _orient(state, fingers=u)
    end = state.copy(position=state.position + u * d, palm=palm, fingers=fingers, at_rest=False)
    keys = [Key(duration, duration, end, True, False, ctx.style, ctx.label)]
    if step.times:
        keys, total = _there_and_back(keys, state, duration, step.times)
        return keys, total, state
    return keys, duration, end


def _place_words(loc: Location) -> str:
    return " ".join(w for w in (loc.site, loc.lateral, loc.depth) if w)


def _arc_offsets(u: F64, b: F64, d: float) -> tuple[list[F64], list[float]]:
    """Points along a circular arc from 0 to ``u*d`` bulging toward ``b`` by 0.3 d."""
    h = 0.3 * d
    radius = (d * d / 4 + h * h) / (2 * h)
    th0 = math.atan2(radius - h, -d / 2)
    th1 = math.atan2(radius - h, d / 2)
    offsets, fractions = [], []
    for k in range(1, ARC_POINTS + 1):
        s = k / ARC_POINTS
        th = th0 + s * (th1 - th0)
        x = d / 2 + radius * math.cos(th)
        y = (h - radius) + radius * math.sin(th)
        offsets.append(u * x + b * y)
        fractions.append(s)
    return offsets, fractions


_VIEW = {
    "frontal": np.array([1.0, 0.0, 0.0]),
    "horizontal": np.array([0.0, 0.0, -1.0]),
    "sagittal": np.array([0.0, 1.0, 0.0]),
}
"""The signer's line of sight for each plane: clockwise is a positive turn about it."""


def _circle(step: Step, state: HandState, ctx: _Context) -> tuple[list[Key], float, HandState]:
    plane = step.plane or "frontal"
    view = _VIEW[plane]
    radius = ctx.space.length(step.size) / 2
    start_dir = np.array([1.0, 0.0, 0.0]) if plane == "horizontal" else np.array([0.0, 0.0, 1.0])
    centre = -start_dir * radius
    sign = 1.0 if (step.sense or "cw") == "cw" else -1.0
    turns = max(step.times, 1)
    per_turn = ctx.time(
        step.duration
        if step.duration is not None
        else isochronous(V.CIRCLE_TIME, 2 * radius, ctx.space.medium())
    )
    keys = []
    n = CIRCLE_POINTS * turns
    for k in range(1, n + 1):
        rot = axis_angle(view, sign * 2 * math.pi * k / CIRCLE_POINTS)
        off = centre + rot @ (start_dir * radius)
        s = state.copy(position=state.position + ctx.motion(off), at_rest=False)
        keys.append(
            Key(per_turn * k / CIRCLE_POINTS, per_turn / CIRCLE_POINTS, s, True, False, ctx.style, ctx.label)
        )
    return keys, per_turn * turns, keys[-1].state


def _wrist(step: Step, state: HandState, ctx: _Context) -> tuple[list[Key], float, HandState]:
    theta = angle_of(step.size)
    half = ctx.time(step.duration if step.duration is not None else V.WRIST_TIME)
    cycles = max(step.times, 1)
    if step.kind == "nod":
        axis = np.cross(state.fingers, state.palm)
        angles = [theta, 0.0] * cycles
    else:
        axis = state.palm if step.kind == "swing" else state.fingers
        if ctx.reflect:
            theta = -theta
        angles = [theta, -theta] * cycles + [0.0]
    keys = []
    for i, a in enumerate(angles):
        rot = axis_angle(_unit(axis), a)
        s = state.copy(palm=rot @ state.palm, fingers=rot @ state.fingers)
        keys.append(Key((i + 1) * half, half, s, True, False, ctx.style, ctx.label))
    return keys, len(angles) * half, state


def _steps_for(nodes: Sequence[Step | Repeat], hand: Side, inherited: str | None) -> list[tuple[Step, bool]]:
    """The steps hand ``hand`` performs, flattened, each with True if written for it explicitly."""
    out: list[tuple[Step, bool]] = []
    for node in nodes:
        own = node.hand or inherited
        if own not in (None, "both", hand):
            continue
        if isinstance(node, Repeat):
            for _ in range(node.count):
                out.extend(_steps_for(node.steps, hand, own))
        else:
            out.append((node, own == hand))
    return out


# ---- the compiler ---------------------------------------------------------------------------------


class Compiler:
    """Turns performances (gestures with options) into a :class:`Score` for one body."""

    def __init__(self, space: SigningSpace) -> None:
        self.space = space
        self.warnings: list[str] = []
        self._angles_cache: dict[tuple[Side, str], dict[str, float]] = {}
        self._posers: dict[str, ArmPoser] = {}
        self._asked: dict[Side, tuple[str, Span]] = {}
        self._asked_for: dict[Side, tuple[str, Span]] = {}
        self._dropped: set[tuple[str, str, int, int]] = set()
        """(arm, file, line, col) of the statements reported left out, or out of reach."""
        self._short: set[tuple[str, str, int, int]] = set()

    # -- hand states

    def rest_state(self, side: Side) -> HandState:
        s = self.space.sides[side]
        palm, fingers = s.rest_palm_fingers()
        return HandState(s.rest_position.copy(), palm, fingers, None, at_rest=True)

    def angles(
        self, side: Side, shape: Handshape | None, span: Span | None = None, gesture: str = ""
    ) -> dict[str, float]:
        """The hand chain's angles for ``shape``; the first time a shape does not fit this hand's
        limits, a warning at ``span`` (the statement that asked for it, in ``gesture``)."""
        s = self.space.sides[side]
        if shape is None:
            return dict(s.rest_angles)
        key = (side, shape.name)
        if key not in self._angles_cache:
            assert s.hand_geometry is not None
            resolved = hand_angles(shape, s.hand_geometry)
            if resolved.adjusted:
                where = f"{span.where}: " if span is not None else ""
                named = f"gesture {gesture!r}: " if gesture else ""
                self.warnings.append(
                    f"{where}{named}{side} hand: handshape {shape.name!r} on {s.hand}: "
                    f"{', '.join(resolved.adjusted)} brought inside the joint limits"
                )
            self._angles_cache[key] = resolved.angles
        return self._angles_cache[key]

    # -- one gesture

    def _ready(self, g: Gesture, side: Side, state: HandState, ctx: _Context) -> HandState:
        """The posture the preparation moves to: the gesture's shape, orientation and location."""
        chosen: dict[str, tuple[Posture, bool]] = {}
        for p in g.postures:
            if p.hand in (None, "both"):
                chosen.setdefault(p.kind, (p, False))
            elif p.hand == side:
                chosen[p.kind] = (p, True)
        new = state.copy(at_rest=False)
        explicit_ctx = replace(ctx, word_side=side, derived=False, reflect=False)
        if "shape" in chosen:
            new.shape, new.shape_span = chosen["shape"][0].shape, chosen["shape"][0].span
        written: dict[str, tuple[F64, Direction]] = {}
        for kind in ("palm", "fingers"):
            if kind in chosen:
                p, own = chosen[kind]
                assert p.direction is not None
                written[kind] = ((explicit_ctx if own else ctx).placed_direction(p.direction), p.direction)
        if "palm" in written and "fingers" in written:
            (palm, pd), (fingers, fd) = written["palm"], written["fingers"]
            _check_across(palm, pd, fingers, fd)
            new.palm, new.fingers = _orient(new, palm, fingers)
        elif "palm" in written:
            palm = written["palm"][0]
            if state.at_rest:  # the default fingers (forward, or up for a palm facing forward or back)
                new.fingers = np.array([1.0, 0.0, 0.0] if abs(palm[0]) < 0.71 else [0.0, 0.0, 1.0])
            new.palm, new.fingers = _orient(new, palm=palm)
        elif "fingers" in written:
            fingers = written["fingers"][0]
            if state.at_rest:  # the default palm (contra, or down for fingers pointing sideways)
                new.palm = -self.space.ipsi(side) if abs(fingers[1]) < 0.71 else np.array([0.0, 0.0, -1.0])
            new.palm, new.fingers = _orient(new, fingers=fingers)
        elif state.at_rest:
            new.palm, new.fingers = -self.space.ipsi(side), np.array([1.0, 0.0, 0.0])
        asked, span = _asked(written, new, state.at_rest), _orientation_span(chosen, g)
        self._asked[side] = (asked, span)
        if "turned to" in asked and not (ctx.derived and side == "left"):  # once, for the hand as written
            self.warnings.append(
                f"{span.where}: gesture {g.name!r}: {side} hand {asked}: the palm faces at right angles "
                "to the fingers"
            )
        if "at" in chosen:
            p, own = chosen["at"]
            assert p.location is not None
            new.position = (explicit_ctx if own else ctx).place(p.location)
            self._check_reach(new.position, side, p.location.span, g.name)
        elif state.at_rest:
            new.position = self.space.location(Location("chest", "ipsi", "mid", g.span), side)
        return new

    def _check_reach(self, position: F64, side: Side, span: Span, gesture: str) -> None:
        if not self.space.reachable(position, side):
            s = self.space.sides[side]
            dist = float(np.linalg.norm(position - s.shoulder))
            self.warnings.append(
                f"{span.source.path}:{span.line}:{span.col}: gesture {gesture!r}: {side} hand location is "
                f"{dist:.2f} m from the shoulder, beyond {s.arm}'s comfortable reach "
                f"({0.97 * s.reach:.2f} m); it will stop short"
            )

    def _hand_plan(
        self, g: Gesture, side: Side, state: HandState, tempo: float
    ) -> tuple[HandState, list[Key], float, HandState]:
        """(ready state, stroke keys from stroke_start, stroke length, end state) for one hand."""
        derived = g.hands == "both" and side == "left"
        word_side: Side = "right" if derived else side
        reflect = derived and g.two_hand in ("mirrored", "alternating")
        ctx = _Context(self.space, side, word_side, derived, reflect, tempo, V.STYLES[g.style], g.name)
        ready = self._ready(g, side, state, ctx)
        keys: list[Key] = []
        t = 0.0
        current = ready
        for step, own in _steps_for(g.steps, side, None):
            sctx = replace(ctx, word_side=side, derived=False, reflect=False) if own else ctx
            step_keys, duration, current = _expand_step(step, current, sctx)
            asked = self._asked[side][0] if step.kind in _KEEPS_ORIENTATION else ""
            keys.extend(replace(k, t=k.t + t, span=k.span or step.span, asked=asked) for k in step_keys)
            t += duration
        if g.stroke_duration is not None and t > 0:
            _scale(keys, (g.stroke_duration / tempo) / t)
            t = g.stroke_duration / tempo
        return ready, keys, t, current

    def _follow(self, g: Gesture, plans: dict[Side, tuple[HandState, list[Key], float, HandState]]) -> None:
        """Stretch a stroke the model cannot follow as asked (:mod:`smhw.gesture.follow`), both
        hands alike, with a warning at the stroke's duration (if written) or the step."""
        worst = None
        for ready, keys, _, _ in plans.values():
            arm = [k for k in keys if k.arm]
            if not arm:
                continue
            states = [ready, *(k.state for k in arm)]
            need = needed_stretch(
                [0.0, *(k.t for k in arm)],
                np.array([s.position for s in states]),
                np.array([np.concatenate([s.palm, s.fingers]) for s in states]),
                [g.stroke_span, *(k.span for k in arm)],
            )
            if need is not None and (worst is None or need.factor > worst.factor):
                worst = need
        if worst is None:
            return
        length = max(p[2] for p in plans.values())
        for side, (ready, keys, n, end) in plans.items():
            _scale(keys, worst.factor)
            plans[side] = (ready, keys, n * worst.factor, end)
        span = g.stroke_span if g.stroke_duration is not None else worst.span
        where = f"{span.where}: " if span is not None else ""
        written = f"'{span.source.line_text(span.line).strip()}'" if span is not None else "the stroke"
        self.warnings.append(
            f"{where}gesture {g.name!r}: {written} is too fast for the hand to follow: {worst.reason}; "
            f"the stroke is stretched from {length:.2f} s to {length * worst.factor:.2f} s "
            "(docs/gestures.md, 'What the hand can follow')"
        )

    def gesture(
        self, perf: Performance, start: float, states: dict[Side, HandState]
    ) -> tuple[dict[Side, list[Key]], dict[Side, dict[str, float]], dict[Side, HandState]]:
        """Keys and sync points of one gesture starting at ``start``; ``states`` are where the hands are."""
        g = perf.gesture
        tempo = g.tempo * perf.tempo
        flip = perf.dominant == "left"
        written: tuple[Side, ...] = ("right", "left") if g.hands == "both" else (g.hands,)

        # work in the gesture's own (right-handed) frame, then mirror back for a left-handed signer
        def actual(side: Side) -> Side:
            return ("left" if side == "right" else "right") if flip else side

        plans = {}
        starts: dict[Side, HandState] = {}
        for side in written:
            self.space.side(actual(side), g.span)
            st = states[actual(side)]
            starts[side] = st.mirrored() if flip else st
            plans[side] = self._hand_plan(g, side, starts[side], tempo / perf.slower[1])
            self._report_dropped(g, side, self.space.sides[actual(side)])
            self._asked_for[side] = self._asked[side]
        self._follow(g, plans)
        if g.hands == "both" and g.two_hand == "alternating" and plans["right"][1]:
            unit = plans["right"][1][0].move
            ready, keys, length, end = plans["left"]
            plans["left"] = (ready, [k.shifted(unit) for k in keys], length + unit, end)
        reference = V.PHASE_DISTANCE * self.space.arm_length
        if g.preparation is not None:
            prep = g.preparation / tempo * perf.slower[0]
        else:  # longer preparations take a little longer (isochrony), as strokes do
            far = max(float(np.linalg.norm(plans[s][0].position - starts[s].position)) for s in written)
            prep = isochronous(V.PREPARATION, max(far, 0.01), reference) / tempo * perf.slower[0]
        pre_hold = g.pre_hold / tempo
        stroke_len = max(p[2] for p in plans.values())
        post = g.post_hold if g.post_hold is not None else (V.STATIC_HOLD if stroke_len == 0 else 0.0)
        post /= tempo
        if g.retraction is not None:
            retraction = g.retraction / tempo * perf.slower[2]
        else:
            home = {
                s: self.rest_state(actual(s)).mirrored() if flip else self.rest_state(actual(s))
                for s in written
            }
            far = max(float(np.linalg.norm(plans[s][3].position - home[s].position)) for s in written)
            retraction = isochronous(V.RETRACTION, max(far, 0.01), reference) / tempo * perf.slower[2]
        points: dict[Side, dict[str, float]] = {}
        for side in written:
            ss = prep + pre_hold
            points[side] = {
                "start": 0.0,
                "ready": prep,
                "stroke_start": ss,
                "stroke": ss + stroke_len / 2,
                "stroke_end": ss + stroke_len,
                "relax": ss + stroke_len + post,
                "end": ss + stroke_len + post + retraction,
            }
        shift = {side: 0.0 for side in written}
        for sync in g.syncs:
            ref = points[sync.reference.hand][sync.reference.point] + shift[sync.reference.hand]
            want = ref + sync.offset
            shift[sync.target.hand] = want - points[sync.target.hand][sync.target.point]
        lead = -min(shift.values())
        early = min(READY_LEAD, MAX_LEAD * prep)  # the targets arrive early, the arm by ``ready``
        out_keys: dict[Side, list[Key]] = {}
        out_points: dict[Side, dict[str, float]] = {}
        ends: dict[Side, HandState] = {}
        for side in written:
            ready, keys, _, end = plans[side]
            t0 = start + lead + shift[side]
            asked, span = self._asked_for[side]
            ready_key = Key(
                t0 + prep - early,
                prep - early,
                ready,
                True,
                True,
                V.STYLES[g.style],
                f"{g.name}:ready",
                span=span,
                asked=asked,
            )
            ks = [ready_key] + [k.shifted(t0 + prep + pre_hold) for k in keys]
            if flip:
                ks = [replace(k, state=k.state.mirrored()) for k in ks]
                end = end.mirrored()
            out_keys[actual(side)] = ks
            out_points[actual(side)] = {k: v + t0 for k, v in points[side].items()}
            ends[actual(side)] = end
        for pts in out_points.values():
            pts["_retraction"] = retraction
            pts["_retract"] = 1.0 if g.retract else 0.0
        return out_keys, out_points, ends

    # -- an utterance

    def compile(self, performances: Iterable[Performance]) -> Score:
        states: dict[Side, HandState] = {side: self.rest_state(side) for side in self.space.sides}
        keys: dict[Side, list[Key]] = {side: [] for side in self.space.sides}
        timelines: list[Timeline] = []
        t = 0.0
        last_points: dict[Side, dict[str, float]] = {}
        for index, perf in enumerate(performances):
            if perf.rest_before and last_points:
                t = self._retract_all(keys, states, last_points, t)
                last_points = {}
            t += perf.pause_before
            gk, gp, ends = self.gesture(perf, t, states)
            # hands not used by this gesture go to rest when it starts
            for side, pts in list(last_points.items()):
                if side not in gk and not states[side].at_rest and pts["_retract"]:
                    keys[side].append(self._rest_key(side, t + pts["_retraction"], pts["_retraction"]))
                    states[side] = self.rest_state(side)
            for side, ks in gk.items():
                if not keys[side] and ks[0].t - ks[0].move > 1e-9:
                    # a hand that starts later stays at rest until then: a static first key
                    anchor = Key(
                        ks[0].t - ks[0].move, ks[0].move, states[side], True, True, ks[0].style, "anchor"
                    )
                    anchor.dwell = True
                    keys[side].append(anchor)
                keys[side].extend(ks)
                states[side] = ends[side]
                points = {k: v for k, v in gp[side].items() if not k.startswith("_")}
                timelines.append(Timeline(perf.gesture.name, side, points, index))
            last_points = gp
            t = max(p["relax"] for p in gp.values())
        end = t
        for side, pts in last_points.items():
            if pts["_retract"]:
                keys[side].append(self._rest_key(side, pts["relax"] + pts["_retraction"], pts["_retraction"]))
                end = max(end, pts["relax"] + pts["_retraction"])
        return self._score(keys, timelines, end)

    def _rest_key(self, side: Side, t: float, move: float) -> Key:
        return Key(t, move, self.rest_state(side), True, True, V.STYLES["smooth"], "rest")

    def _retract_all(
        self,
        keys: dict[Side, list[Key]],
        states: dict[Side, HandState],
        points: dict[Side, dict[str, float]],
        t: float,
    ) -> float:
        end = t
        for side, pts in points.items():
            if not states[side].at_rest:
                keys[side].append(self._rest_key(side, pts["relax"] + pts["_retraction"], pts["_retraction"]))
                states[side] = self.rest_state(side)
                end = max(end, pts["relax"] + pts["_retraction"])
        return end

    def _score(self, keys: dict[Side, list[Key]], timelines: list[Timeline], end: float) -> Score:
        targets: list[Target] = []
        for side, ks in keys.items():
            hs = self.space.sides[side]
            # a key may drive both chains: each chain gets its own copy (dwells differ per chain)
            arm = _dwells([replace(k) for k in ks if k.arm])
            self._solve_postures(hs, arm)
            arm = _widths(_junctions(self._subdivide(hs, arm)))
            hand = (
                _widths(_junctions(_dwells([replace(k) for k in ks if k.hand])))
                if hs.hand is not None
                else []
            )
            targets.extend(self._arm_targets(hs, arm))
            for k in hand:
                assert hs.hand is not None
                angles = self.angles(side, k.state.shape, k.state.shape_span or k.span, k.label.split(":")[0])
                targets.append(Target(hs.hand, k.t, angles=angles, tau=_tau(k)))
        targets.sort(key=lambda tg: (tg.t, tg.chain))
        return Score(targets, timelines, keys, end, list(self.warnings))

    def _poser(self, hs: HandSide) -> ArmPoser:
        if hs.arm not in self._posers:
            self._posers[hs.arm] = ArmPoser(self.space.body, hs.arm)
        return self._posers[hs.arm]

    def _solve_postures(self, hs: HandSide, keys: list[Key]) -> None:
        """Each arm key's joint angles, solved near the previous key's (a movement stays continuous);
        for the position alone on an arm without a palm to orient (the statements that turn the
        hand were reported left out, :meth:`Compiler._report_dropped`)."""
        poser = self._poser(hs)
        q: F64 | None = None
        for k in keys:
            if k.state.at_rest:
                k.angles = poser.chain.rest.copy()
                k.state = k.state.copy(position=hs.rest_position.copy())
            elif k.dwell and q is not None:
                k.angles = q
            else:
                rotation = None if hs.palm_local is None else hs.orientation(k.state.palm, k.state.fingers)
                pose = poser.solve(k.state.position, rotation, q)
                k.orientation_error, k.position_error = pose.orientation_error, pose.position_error
                k.angles = pose.angles
                self._posture_warnings(hs, k)
            q = k.angles

    def _subdivide(self, hs: HandSide, keys: list[Key]) -> list[Key]:
        """Long moves (preparations, retractions) get keys along the joint-space path between their
        postures, with the positions those postures put the hand at: the position and the angle
        tracks then agree all the way (blended separately they part mid-way, and the lagging
        joints snap at the end)."""
        chain, root = self._poser(hs).chain, self._poser(hs).root
        # the model starts from the rest pose: the first move starts there
        start_pose = replace(keys[0], angles=chain.rest.copy()) if keys else None
        out: list[Key] = []
        for k in keys:
            prev = out[-1] if out else start_pose
            transport = k.label.endswith(":ready") or k.label == "rest"  # preparations and retractions
            if (
                not transport
                or prev is None
                or k.dwell
                or k.move < LONG_MOVE
                or prev.angles is None
                or k.angles is None
            ):
                out.append(k)
                continue
            step = k.move / SUBSTEPS
            start = k.t - k.move
            for i in range(1, SUBSTEPS):
                s = 0.5 - 0.5 * math.cos(math.pi * i / SUBSTEPS)  # eased: set off and arrive gently
                q = prev.angles + s * (k.angles - prev.angles)
                x = kinematics.end_point(chain, q, root)
                out.append(
                    replace(k, t=start + i * step, move=step, state=k.state.copy(position=x), angles=q)
                )
            k.move = step
            out.append(k)
        return out

    def _arm_targets(self, hs: HandSide, keys: list[Key]) -> list[Target]:
        """Position + joint-angle targets of the arm keys."""
        chain = self.space.body.chain(hs.arm)
        out = []
        for k in keys:
            x = k.state.position
            named = (
                None if k.angles is None else dict(zip(chain.joint_names, map(float, k.angles), strict=True))
            )
            out.append(
                Target(
                    hs.arm, k.t, position=(float(x[0]), float(x[1]), float(x[2])), angles=named, tau=_tau(k)
                )
            )
        return out

    def _posture_warnings(self, hs: HandSide, k: Key) -> None:
        where = f"{k.span.where}: " if k.span is not None else ""
        what = k.asked or (
            f"palm {describe(k.state.palm)}, fingers {describe(k.state.fingers)}"
            + (f" during '{k.span.source.line_text(k.span.line).strip()}'" if k.span is not None else "")
        )
        head = f"{where}gesture {k.label.split(':')[0]!r} (t = {k.t:.2f} s): {hs.side} hand"
        if k.orientation_error > ORIENTATION_WARNING:
            self.warnings.append(
                f"{head} {what} is out of {hs.arm}'s joint ranges at that place; "
                f"the nearest posture is {math.degrees(k.orientation_error):.0f} deg off"
            )
        reach = (hs.arm, k.span.source.path, k.span.line, k.span.col) if k.span is not None else None
        if k.position_error > POSITION_WARNING and reach not in self._short:  # once a statement
            if reach is not None:
                self._short.add(reach)
            with_what = "" if hs.palm_local is None else f" with {what}"
            self.warnings.append(
                f"{head} place is out of reach{with_what}; it stops {100 * k.position_error:.1f} cm short"
            )

    def _report_dropped(self, g: Gesture, side: Side, hs: HandSide) -> None:
        """A warning at each statement of ``g`` that ``side``'s arm cannot perform: a handshape
        without a hand chain, a palm or finger direction without a palm (the position is kept)."""
        if hs.palm_local is not None:
            return
        if hs.hand is None:
            lacks = f"{hs.arm} has no hand chain ({side}_hand)"
        else:
            lacks = f"{hs.hand} has no finger flexion joints to tell its palm's direction"
        orienting = ("palm", "fingers", *V.WRIST_MOVES)
        written: list[tuple[str, Span | None]] = [
            (p.kind, p.span) for p in g.postures if p.hand in (None, "both", side)
        ]
        written += [(step.kind, step.span) for step, _ in _steps_for(g.steps, side, None)]
        for kind, span in written:
            if span is None or not (
                kind in orienting or kind == "point" or (kind == "shape" and hs.hand is None)
            ):
                continue
            if (hs.arm, span.source.path, span.line, span.col) in self._dropped:
                continue
            self._dropped.add((hs.arm, span.source.path, span.line, span.col))
            text = span.source.line_text(span.line).strip()
            if kind == "point":
                what = f"'{text}' moves the arm, but the fingers' direction is left out"
            elif kind in V.WRIST_MOVES:
                what = f"'{text}' is left out (the arm holds its place for the step's time)"
            else:
                what = f"'{text}' is left out"
            self.warnings.append(f"{span.where}: gesture {g.name!r}: {lacks}: {what}")


_KEEPS_ORIENTATION = ("straight", "arc", "circle", "zigzag", "wave", "to")
"""Steps that move the hand without turning it: their keys keep the ready posture's orientation."""
ACROSS = 0.71
"""|cos| between a written palm and finger direction above which they contradict each other (the
palm normal is perpendicular to the fingers; 45 deg apart, e.g. palm forward-up, fingers up, is
the most that is turned across them)."""


def _written(d: Direction) -> str:
    """A direction as the user spelled it."""
    line = d.span.source.line_text(d.span.line)
    return line[d.span.col - 1 : d.span.col - 1 + d.span.length] or "-".join(d.words)


def _check_across(palm: F64, pd: Direction, fingers: F64, fd: Direction) -> None:
    """A palm direction along the finger direction is impossible: an error at the later of them."""
    c = float(palm @ fingers)
    if abs(c) <= ACROSS:
        return
    later = max(pd, fd, key=lambda d: (d.span.line, d.span.col))
    how = "along" if c > 0 else "against"
    raise later.span.error(
        f"palm {_written(pd)} with fingers {_written(fd)} is impossible: the palm would face {how} "
        "the fingers, and it faces at right angles to them",
        f"with fingers {_written(fd)}, the palm may face {_across_words(fingers)}; "
        f"with palm {_written(pd)}, the fingers may point {_across_words(palm)} "
        "(ipsi and contra are sideways; or a direction between two of these)",
    )


def _across_words(v: F64) -> str:
    words = [w for w, u in V.BASE_DIRECTIONS.items() if abs(float(np.dot(u, v))) < 0.3]
    return ", ".join(words) if words else "across it"


def _asked(written: dict[str, tuple[F64, Direction]], new: HandState, from_rest: bool) -> str:
    """The orientation for messages: as written, else where it comes from, and what a written
    direction was turned into to sit across the other."""
    parts = []
    for kind, got in (("palm", new.palm), ("fingers", new.fingers)):
        if kind in written:
            v, d = written[kind]
            text = f"{kind} {_written(d)}"
            if float(v @ got) < math.cos(math.radians(5)):
                text += f" (turned to {describe(got)}, across the {'fingers' if kind == 'palm' else 'palm'})"
        else:
            source = "the default from rest" if from_rest else "kept from before"
            text = f"{kind} {describe(got)} ({source})"
        parts.append(text)
    return ", ".join(parts)


def _orientation_span(chosen: dict[str, tuple[Posture, bool]], g: Gesture) -> Span:
    for kind in ("palm", "fingers", "at"):
        if kind in chosen and chosen[kind][0].span is not None:
            span = chosen[kind][0].span
            assert span is not None
            return span
    return g.span


def describe(v: F64) -> str:
    """A direction vector in the language's words (its main components joined by '-')."""
    names = [
        ("forward", 0, 1),
        ("back", 0, -1),
        ("left", 1, 1),
        ("right", 1, -1),
        ("up", 2, 1),
        ("down", 2, -1),
    ]
    parts = [(abs(float(v[i])), n) for n, i, s in names if float(v[i]) * s > 0.38]
    parts.sort(reverse=True)
    return "-".join(n for _, n in parts) or "?"


def _scale(keys: list[Key], factor: float) -> None:
    """Stretch a stroke's keys (times from the stroke's start) by ``factor``."""
    for k in keys:
        k.t *= factor
        k.move *= factor


def _dwells(keys: list[Key]) -> list[Key]:
    """A key stays until the next one has to start moving: written as a second key with the same
    state at the departure time (not as the model's ``hold``, which guarantees a rest by pushing
    later targets back by a movement time, and would move the sync points)."""
    out: list[Key] = []
    for a, b in itertools.pairwise(keys):
        out.append(a)
        depart = b.t - b.move
        if depart - a.t > MIN_MOVE:
            out.append(replace(a, t=depart, move=depart - a.t, label=a.label + ":dwell", dwell=True))
    if keys:
        out.append(keys[-1])
    return out


def _junctions(keys: list[Key]) -> list[Key]:
    """Where a long move meets a short one, a second key just after it, so that each crossover gets
    its own width (one tau per target would make the long one abrupt). For the arm it lies a little
    along the next move (the virtual target keeps moving); for a hand it repeats the shape."""
    out: list[Key] = []
    for a, b in itertools.pairwise(keys):
        out.append(a)
        if a.dwell or b.dwell or a.move <= 0 or b.move <= 0:
            continue
        if max(a.move, b.move) > JUNCTION * min(a.move, b.move):
            gap = min(MIN_MOVE, 0.3 * b.move)
            if a.angles is not None and b.angles is not None:  # an arm key: a little along the next move
                w = gap / b.move
                st = a.state.copy(position=a.state.position + w * (b.state.position - a.state.position))
                q = a.angles + w * (b.angles - a.angles)
                out.append(replace(a, t=a.t + gap, move=gap, state=st, angles=q, label=a.label + ":junction"))
            else:
                out.append(replace(a, t=a.t + gap, move=gap, label=a.label + ":junction", dwell=True))
            b.move -= gap
    if keys:
        out.append(keys[-1])
    return out


def _widths(keys: list[Key]) -> list[Key]:
    """The Gaussian width of each key of one chain (:func:`smhw.gesture.widths.widths`)."""
    sigmas = widths([k.move for k in keys], [k.style for k in keys], [k.dwell for k in keys])
    for k, sigma in zip(keys, sigmas, strict=True):
        k.sigma = sigma
    return keys


def _tau(k: Key) -> float:
    return 2.0 * k.sigma * k.sigma
