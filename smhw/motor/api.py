"""The Python API: build the same program trees as the text syntax, in code.

>>> from smhw.motor import api as mp
>>> prog = mp.program(
...     "wave",
...     poses=[mp.angles("up", shoulder_flex=1.2, elbow_flex=0.6), mp.angles("down", shoulder_flex=0.1)],
...     machines={"arm": [mp.loop(mp.reach("right_arm", "up", within=0.6),
...                               mp.reach("right_arm", "down"), count=3)]},
... )

Numbers are SI (s, rad, m); a string names a parameter (``within="cycle"``); an expression from
:func:`expr` can combine them. :func:`smhw.motor.format.format_program` writes a tree back as text.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from smhw.motor.syntax import (
    Await,
    BinOp,
    Choose,
    Cond,
    Dim,
    Emit,
    EventRef,
    Expr,
    Hold,
    Loop,
    Machine,
    Name,
    Neg,
    Num,
    Option,
    Parallel,
    Param,
    Pose,
    Program,
    Reach,
    Seq,
    Stmt,
    Tune,
    Wait,
)

Value = float | int | str | Expr
"""A number (SI), a parameter name, or an expression."""
Body = Stmt | Sequence[Stmt]


def value(v: Value, dim: Dim = "") -> Expr:
    """An expression for a number (in SI units of ``dim``), a parameter name, or an expression."""
    if isinstance(v, Num | Name | BinOp | Neg):
        return v
    if isinstance(v, str):
        return Name(v)
    return Num(float(v), dim)


def times(a: Value, b: Value) -> Expr:
    """``a * b`` (e.g. ``times(0.5, "cycle")``)."""
    return BinOp("*", value(a), value(b))


def _seq(body: Body | Iterable[Stmt]) -> Seq:
    if isinstance(body, Seq):
        return body
    if isinstance(body, Reach | Hold | Wait | Await | Emit | Loop | Parallel | Choose):
        return Seq((body,))
    return Seq(tuple(body))


def _cond(events: EventRef | Iterable[EventRef] | None) -> Cond | None:
    if events is None:
        return None
    if isinstance(events, EventRef):
        return (events,)
    return tuple(events)


# ---- events --------------------------------------------------------------------------------------


def contact(foot: str) -> EventRef:
    """``contact(FOOT)``: the foot lands, heel first or toe first onto a higher surface
    (:mod:`smhw.motor.world`)."""
    return EventRef("contact", foot)


def liftoff(foot: str) -> EventRef:
    """``liftoff(FOOT)``: the foot rises more than the world's clearance off the ground."""
    return EventRef("liftoff", foot)


def collision(foot: str) -> EventRef:
    """``collision(FOOT)``: a point of the foot runs into a step's side or an obstacle, or its toe
    scuffs the ground while it swings."""
    return EventRef("collision", foot)


def reached(chain: str | None = None) -> EventRef:
    """The chain's latest target is within tolerance (no chain: the target of the enclosing reach)."""
    return EventRef("reached", chain)


def elapsed() -> EventRef:
    """In ``reach(..., until=...)``: the target's time has come."""
    return EventRef("elapsed")


def signal(name: str) -> EventRef:
    """A user event raised by :func:`emit`."""
    return EventRef("signal", name)


# ---- statements ----------------------------------------------------------------------------------


def reach(
    chain: str,
    pose: str,
    *,
    within: Value | None = None,
    until: EventRef | Iterable[EventRef] | None = None,
    tau: Value | None = None,
    K: Value | None = None,
    mirrored: bool = False,
) -> Reach:
    """``reach CHAIN POSE``: send ``chain`` a target at ``pose`` due ``within`` s from now (default:
    the chain's movement time), and wait until the first of ``until`` (default: :func:`reached`).

    ``tau`` (s) and ``K`` override the target's coarticulation width and gain; ``mirrored`` reflects
    a position pose through the body's sagittal plane (docs/locomotion.md, "Tasks")."""
    return Reach(
        chain,
        pose,
        within=None if within is None else value(within, "s"),
        until=_cond(until),
        tau=None if tau is None else value(tau),
        K=None if K is None else value(K),
        mirrored=mirrored,
    )


def hold(chain: str, seconds: Value) -> Hold:
    """``hold CHAIN for T``: the chain's last target again (or its present angles), held ``seconds``."""
    return Hold(chain, value(seconds, "s"))


def wait(seconds: Value) -> Wait:
    """``wait T``: send nothing for ``seconds``."""
    return Wait(value(seconds, "s"))


def await_(*events: EventRef) -> Await:
    """``await EVENTS``: wait until one of ``events`` happens (``await`` is a Python keyword)."""
    return Await(tuple(events))


def emit(name: str) -> Emit:
    """``emit NAME``: raise the user event ``name`` for every machine (:func:`signal` waits for it)."""
    return Emit(name)


def seq(*body: Stmt) -> Seq:
    """The statements one after the other (a list of statements means the same)."""
    return Seq(tuple(body))


def loop(*body: Stmt, count: Value | None = None) -> Loop:
    """``loop [N]``: the statements again and again, ``count`` times (a number or a parameter's
    name), or forever when None (the machine then ends only when its program is stopped)."""
    return Loop(Seq(tuple(body)), None if count is None else value(count))


def all_of(*branches: Body) -> Parallel:
    """Run the branches together until every one has ended."""
    return Parallel("all", tuple(_seq(b) for b in branches))


def first_of(*branches: Body) -> Parallel:
    """Run the branches together until one has ended; the others are stopped."""
    return Parallel("first", tuple(_seq(b) for b in branches))


def when(events: EventRef | Iterable[EventRef], *body: Stmt) -> Option:
    """A :func:`choose` option taken when one of ``events`` happens first."""
    return Option(Seq(tuple(body)), when=_cond(events))


def after(seconds: Value, *body: Stmt) -> Option:
    """A :func:`choose` option taken when ``seconds`` pass before any other option's event."""
    return Option(Seq(tuple(body)), after=value(seconds, "s"))


def choose(*options: Option) -> Choose:
    """Wait for the first option (:func:`when`, :func:`after`) to fire and run its statements."""
    return Choose(tuple(options))


# ---- declarations --------------------------------------------------------------------------------


def angles(name: str, **joints: Value) -> Pose:
    """A pose of joint angles (rad), by joint name."""
    return Pose(name, angles=tuple((j, value(v, "rad")) for j, v in joints.items()))


def position(name: str, xyz: Sequence[Value], rpy: Sequence[Value] | None = None) -> Pose:
    """A pose of the chain's end point (m, body frame), with an optional orientation (rad)."""
    if len(xyz) != 3 or (rpy is not None and len(rpy) != 3):
        raise ValueError("position needs (x, y, z) and, optionally, (roll, pitch, yaw)")
    p = (value(xyz[0], "m"), value(xyz[1], "m"), value(xyz[2], "m"))
    r = None if rpy is None else (value(rpy[0], "rad"), value(rpy[1], "rad"), value(rpy[2], "rad"))
    return Pose(name, position=p, rpy=r)


def tune(chains: Sequence[str], **settings: Value) -> Tune:
    """Loop parameters (``LoopParams`` fields) for ``chains`` while the program runs."""
    return Tune(tuple(chains), tuple((k, value(v)) for k, v in settings.items()))


def program(
    name: str,
    machines: Mapping[str, Body],
    *,
    poses: Iterable[Pose] = (),
    params: Mapping[str, Value] | None = None,
    tunes: Iterable[Tune] = (),
) -> Program:
    """A motor program ``name``: ``machines`` (name -> statements) run in parallel from t = 0 and
    the program ends when all have ended. ``poses`` (:func:`angles`, :func:`position`) are what
    :func:`reach` names; ``params`` are named values (SI) expressions may use and
    ``compile_program(..., params=...)`` can override; ``tunes`` set loop parameters while it runs.
    Compile it for a body with :func:`smhw.motor.compiler.compile_program`."""
    return Program(
        name,
        tuple(Machine(n, _seq(b)) for n, b in machines.items()),
        tuple(poses),
        tuple(Param(k, value(v)) for k, v in (params or {}).items()),
        tuple(tunes),
    )
