"""Faults on the simulated bus: a compact SPEC string, parsed once, drawn from a seeded RNG.

SPEC (the same string for ``--faults`` and the config's ``faults`` key) is a comma-separated
list of ``KIND[@IDS]:ARGS`` items; ``IDS`` is ``3`` or ``1+3+5`` (default: every servo; an ID
that is on no bus the SPEC applies to is an error, :func:`check_servo_ids`)::

    drop:P            a reply is lost on its way to the host, with probability P (0.05 or
                      5%); it still takes its time on the wire, and the servos after it in a
                      group read still answer (an unplugged servo is one that stays silent)
    corrupt:P         one byte of a reply is flipped, so its CRC/checksum fails
    truncate:P        a reply is cut off part-way
    noise:P           1-8 random bytes appear on the wire before a reply
    late:P/DELAY      a reply comes DELAY late (late:10%/30ms)
    unplug@IDS:T1-T2  the servos are unplugged from T1 until T2 (no T2: for good)
    brownout:T[/DUR]  at time T the supply sags for DUR (default 100ms): every servo resets
    hold@IDS:T1-T2    the servos' shafts are blocked from T1 until T2 (no T2: for good): the
                      motors strain against it and the firmware flags an overload
    heat:T/CELSIUS    at time T the air around the servos is CELSIUS (heat@3:10s/110C): they
                      warm towards it, and past their temperature limit the firmware flags
                      overheating

Times are seconds since the bus started, written ``1.5``, ``1.5s`` or ``1500ms``; temperatures
``110``, ``110C`` or ``110°C``. ``hold`` and ``heat`` act through the servo itself
(:meth:`SimServo.hold <smhw.sim.servo.SimServo.hold>`, ``release``, ``ambient``: :func:`strike`),
so the firmware's own monitors raise the error bits and shut the torque off. The per-reply
faults are drawn in a fixed order for every reply, so the same seed and the same traffic give the
same faults. :meth:`FaultPlan.once` queues a fault for the next reply, for tests that want one
exactly where they say.
"""

from __future__ import annotations

import math
import operator
import random
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

from smhw.errors import ConfigError

if TYPE_CHECKING:
    from smhw.sim.servo import SimServo

ReplyKind = Literal["drop", "corrupt", "truncate", "noise", "late"]
REPLY_KINDS: tuple[ReplyKind, ...] = ("drop", "late", "corrupt", "truncate", "noise")
SERVO_KINDS = ("hold", "heat")
"""Timed faults on the servos themselves, applied by :func:`strike` (the end of a hold is a
``release`` event)."""
KINDS = (*REPLY_KINDS, "unplug", "brownout", *SERVO_KINDS)
DEFAULT_BROWNOUT = 0.1
NOISE_MAX = 8

_TIME = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*(ms|s)?\s*$")
_CELSIUS = re.compile(r"^\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+))\s*(°?C)?\s*$")


@dataclass(frozen=True)
class Fault:
    """One item of a fault plan. ``ids`` None means every servo."""

    kind: str
    ids: frozenset[int] | None = None
    probability: float = 0.0
    delay: float = 0.0
    start: float = 0.0
    end: float | None = None
    celsius: float = 0.0
    """``heat``: the ambient temperature it sets (°C)."""
    text: str = field(default="", compare=False)
    """The SPEC item it was parsed from, for messages."""
    ends: Fault | None = field(default=None, compare=False, repr=False)
    """``release``: the hold it ends. The release lets go of the servos that hold blocked, whatever
    their IDs are by then (a hand on a shaft does not follow an ID written in between)."""

    def applies_to(self, servo_id: int) -> bool:
        return self.ids is None or servo_id in self.ids


@dataclass
class Mangled:
    """What the faults did to one reply."""

    data: bytes
    delay: float = 0.0
    noise: bytes = b""
    dropped: bool = False
    applied: list[str] = field(default_factory=list)


def seed_number(seed: object, key: str = "seed") -> int:
    """A random seed as an int: any integer (a numpy one too), not a float or a bool; the one
    check for every seed (a fault plan's, ``simulated_buses``' and ``--seed``)."""
    if isinstance(seed, bool):
        raise ConfigError(f"must be an integer, not {seed!r}", key=key)
    try:
        return operator.index(seed)  # type: ignore[arg-type]
    except TypeError:
        raise ConfigError(f"must be an integer, not {seed!r}", key=key) from None


class FaultPlan:
    """The faults of one bus, with its RNG. Empty plans cost nothing."""

    def __init__(self, faults: Iterable[Fault] = (), seed: int = 0) -> None:
        self.faults = tuple(faults)
        self.rng = random.Random(seed_number(seed))
        self.bus_ids: Callable[[], Mapping[str, Iterable[int]]] | None = None
        """The IDs on the bus this plan belongs to, by bus name, now (set by the bus, which
        checks the plan against them): what :meth:`once` aims at must be there."""
        self._once: list[tuple[str, int | None, float]] = []
        self._reply = [f for f in self.faults if f.kind in REPLY_KINDS]

    @classmethod
    def parse(cls, spec: str | None, seed: int = 0, *, where: str = "--faults") -> FaultPlan:
        return cls(parse_spec(spec or "", where=where), seed)

    def __bool__(self) -> bool:
        return bool(self.faults or self._once)

    def once(self, kind: str, servo_id: int | None = None, delay: float = 0.03) -> None:
        """Apply ``kind`` to the next reply (of ``servo_id``, which must be on the bus, or of any
        servo)."""
        if kind not in REPLY_KINDS:
            raise ConfigError(f"once() takes a reply fault ({', '.join(REPLY_KINDS)}), not {kind!r}")
        if servo_id is not None and self.bus_ids is not None:
            ids = {name: sorted(got) for name, got in self.bus_ids().items()}
            if not any(servo_id in got for got in ids.values()):
                raise ConfigError(
                    f"once({kind!r}, {servo_id!r}): no servo {servo_id!r} on the bus; {_have(ids)}"
                )
        self._once.append((kind, servo_id, delay))

    def check_servo_ids(self, buses: Mapping[str, Iterable[int]], *, where: str = "faults") -> None:
        """:func:`check_servo_ids` for this plan on the bus(es) it belongs to."""
        ids = {name: sorted(set(got)) for name, got in buses.items()}
        _check_targets(self.faults, {i for got in ids.values() for i in got}, "", ids, where)

    def events(self) -> list[Fault]:
        """The timed faults, in time order: unplug, brownout, hold (and the release that ends it)
        and heat; the bus applies the last three to its servos with :func:`strike`."""
        timed: list[Fault] = []
        for f in self.faults:
            if f.kind in ("unplug", "brownout") or f.kind in SERVO_KINDS:
                timed.append(f)
                if f.kind == "hold" and f.end is not None:
                    timed.append(Fault("release", f.ids, start=f.end, text=f.text, ends=f))
        return sorted(timed, key=lambda f: f.start)  # stable: a release before a hold at its time

    def mangle(self, servo_id: int, data: bytes) -> Mangled:
        """Apply the per-reply faults for a reply of ``servo_id``."""
        out = Mangled(data)
        kinds: list[tuple[str, float]] = []
        for i, (kind, sid, delay) in enumerate(self._once):
            if sid is None or sid == servo_id:
                kinds.append((kind, delay))
                del self._once[i]
                break
        rng = self.rng
        for f in self._reply:
            if f.applies_to(servo_id) and rng.random() < f.probability:
                kinds.append((f.kind, f.delay))
        for kind, delay in kinds:
            out.applied.append(kind)
            if kind == "drop":
                out.dropped = True
            elif kind == "late":
                out.delay += delay
            elif kind == "corrupt" and out.data:
                i = rng.randrange(len(out.data))
                b = bytearray(out.data)
                b[i] ^= rng.randrange(1, 256)
                out.data = bytes(b)
            elif kind == "truncate" and len(out.data) > 1:
                out.data = out.data[: rng.randrange(1, len(out.data))]
            elif kind == "noise":
                out.noise += bytes(rng.randrange(256) for _ in range(rng.randrange(1, NOISE_MAX + 1)))
        return out


def strike(fault: Fault, servos: Iterable[SimServo]) -> None:
    """Apply a servo fault (hold, release, heat; :meth:`FaultPlan.events`) at its time to
    ``servos``, those it names (:meth:`SimBus` picks them: by ID, or for a release the servos its
    hold blocked), through the servo's own API, as a test in process would: the physics and the
    firmware's monitors (overload, overheating, their shutdown) are the servo's."""
    t = fault.start
    for s in servos:
        if fault.kind == "hold":
            s.hold(t)
        elif fault.kind == "release":
            s.release(t)
        elif fault.kind == "heat":
            s.advance(t)  # the heat up to t at the old ambient
            s.ambient = fault.celsius
        else:
            raise ValueError(f"strike() applies hold, release and heat, not {fault.kind!r}")


def parse_time(text: str, *, where: str = "--faults") -> float:
    m = _TIME.match(text)
    if not m:
        raise ConfigError(f"bad time {text!r}: write seconds like 1.5, 1.5s or 1500ms", key=where)
    value = float(m.group(1))
    return value / 1000.0 if m.group(2) == "ms" else value


def _probability(text: str, where: str) -> float:
    t = text.strip()
    try:
        p = float(t[:-1]) / 100.0 if t.endswith("%") else float(t)
    except ValueError:
        raise ConfigError(f"bad probability {text!r}: write 0.05 or 5%", key=where) from None
    if not 0.0 <= p <= 1.0:
        raise ConfigError(f"probability {text!r} is outside 0..1", key=where)
    return p


def _celsius(item: str, text: str, where: str) -> float:
    from smhw.sim.servo import AMBIENT_RANGE  # the range SimServo.ambient accepts

    m = _CELSIUS.match(text)
    if not m:
        raise ConfigError(
            f"{item!r}: bad temperature {text!r}: write degrees Celsius like 110, 110C or 110°C", key=where
        )
    value = float(m.group(1))
    lo, hi = AMBIENT_RANGE
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(f"{item!r}: an ambient of {value:g} °C is outside {lo:g}..{hi:g} °C", key=where)
    return value


def parse_spec(spec: str, *, where: str = "--faults") -> list[Fault]:
    """Parse a SPEC string (see the module docstring); errors name the item and what is allowed."""
    faults: list[Fault] = []
    for raw in spec.split(","):
        item = raw.strip()
        if item:
            try:
                faults.append(_parse_item(item, where))
            except ConfigError as exc:
                if exc.reason.startswith(repr(item)):
                    raise
                raise ConfigError(f"{item!r}: {exc.reason}", key=where) from None  # a bad time or P
    return faults


def _parse_item(item: str, where: str) -> Fault:
    """One item of a SPEC (:func:`parse_spec`)."""
    head, sep, args = item.partition(":")
    if not sep:
        raise ConfigError(f"{item!r}: expected KIND[@IDS]:ARGS, e.g. drop:0.05 or unplug@2:1s-2s", key=where)
    kind, _, ids_text = head.strip().partition("@")
    kind = kind.strip().lower()
    if kind not in KINDS:
        raise ConfigError(f"{item!r}: unknown fault {kind!r}; known: {', '.join(KINDS)}", key=where)
    ids: frozenset[int] | None = None
    if ids_text.strip():
        try:
            ids = frozenset(int(x) for x in ids_text.split("+"))
        except ValueError:
            raise ConfigError(f"{item!r}: servo IDs must be numbers joined by '+'", key=where) from None
    args = args.strip()
    if kind in ("drop", "corrupt", "truncate", "noise"):
        return Fault(kind, ids, probability=_probability(args, where), text=item)
    elif kind == "late":
        p, slash, d = args.partition("/")
        if not slash:
            raise ConfigError(f"{item!r}: late needs P/DELAY, e.g. late:0.1/30ms", key=where)
        return Fault(
            kind, ids, probability=_probability(p, where), delay=parse_time(d, where=where), text=item
        )
    elif kind in _SPANS:
        start, end = _span(item, kind, ids, args, where)
        return Fault(kind, ids, start=start, end=end, text=item)
    elif kind == "heat":
        t, slash, c = args.partition("/")
        if not slash:
            raise ConfigError(
                f"{item!r}: heat needs T/CELSIUS, the time and the ambient it sets, e.g. heat@3:10s/110C",
                key=where,
            )
        start = parse_time(t, where=where)
        return Fault(kind, ids, start=start, celsius=_celsius(item, c, where), text=item)
    else:  # brownout
        if ids is not None:
            raise ConfigError(f"{item!r}: a brown-out resets every servo; drop the @IDS", key=where)
        t, slash, d = args.partition("/")
        start = parse_time(t, where=where)
        duration = parse_time(d, where=where) if slash else DEFAULT_BROWNOUT
        return Fault(kind, None, start=start, end=start + duration, text=item)


_SPANS = {
    "unplug": ("1s-2s", "the replug time", "the unplug time"),
    "hold": ("1s-3s", "the release time", "the hold time"),
}
"""The faults with a start and an optional end on named servos (``KIND@IDS:T1-T2``, no T2: for
good): an example span for the error text, and what the two times are called."""


def _span(
    item: str, kind: str, ids: frozenset[int] | None, args: str, where: str
) -> tuple[float, float | None]:
    """The start and end (None: for good) of an ``unplug``/``hold`` item; its servos are required."""
    example, end_name, start_name = _SPANS[kind]
    if ids is None:
        raise ConfigError(f"{item!r}: say which servos, e.g. {kind}@2:{example}", key=where)
    t1, dash, t2 = args.partition("-")
    start = parse_time(t1, where=where)
    end = parse_time(t2, where=where) if dash and t2.strip() else None
    if end is not None and end <= start:
        raise ConfigError(f"{item!r}: {end_name} must come after {start_name}", key=where)
    return start, end


def check_servo_ids(
    spec: str | Mapping[str, str], buses: Mapping[str, Iterable[int]], *, where: str = "--faults"
) -> None:
    """Every servo a fault names must be on a bus it applies to, or the fault would silently do
    nothing. ``buses`` maps each simulated bus to its servo IDs; ``spec`` is one SPEC for every bus
    or one per bus name. The error names the ID, the SPEC item and the IDs each bus has."""
    ids = {name: sorted(set(got)) for name, got in buses.items()}
    if isinstance(spec, str):
        plans: list[tuple[str, Iterable[Fault], set[int]]] = [
            ("", parse_spec(spec, where=where), {i for got in ids.values() for i in got})
        ]
    else:
        unknown = [name for name in spec if name not in ids]
        if unknown:
            raise ConfigError(
                f"faults for bus {unknown[0]!r}, which is not simulated; the buses are {', '.join(ids)}",
                key=where,
            )
        plans = [(name, parse_spec(text, where=where), set(ids[name])) for name, text in spec.items()]
    for bus, faults, known in plans:
        _check_targets(faults, known, bus, ids, where)


def _check_targets(
    faults: Iterable[Fault], known: set[int], bus: str, ids: Mapping[str, list[int]], where: str
) -> None:
    """The rule of :func:`check_servo_ids` for parsed faults against the IDs ``known``."""
    for fault in faults:
        missing = sorted((fault.ids or frozenset()) - known)
        if missing:
            which = ", ".join(map(str, missing))
            servo = "servo" if len(missing) == 1 else "servos"
            on = f"bus {bus!r}" if bus else ("the simulated bus" if len(ids) == 1 else "any simulated bus")
            raise ConfigError(f"{fault.text!r}: no {servo} {which} on {on}; {_have(ids)}", key=where)


def _have(ids: Mapping[str, Iterable[int]]) -> str:
    return "; ".join(
        f"bus {name!r} has IDs {', '.join(map(str, sorted(got))) or '(none)'}" for name, got in ids.items()
    )
