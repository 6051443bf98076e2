"""Start-up checks: everything verified on the servos before any torque is enabled.

First :func:`check_identity` (every mapped servo answers, with the model the config names); a
failure lists every missing or mismatched servo by name, joints, bus and ID. Then each function of
:data:`STARTUP_CHECKS` runs and returns :class:`Finding` objects; any ``error`` finding stops the
start with all of them listed, ``warning`` findings are logged and reported in the summary.

The list is open: other parts (the calibration workflow) add checks with :func:`register_check`,
or a caller passes its own list to the runtime. A check gets a :class:`CheckContext` and may read
registers through it; it must not write.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Literal, TypeVar

from smhw.drivers import BusError, CorruptReplyError, NoReplyError, UnsupportedError
from smhw.errors import SmhwError
from smhw.runtime.buses import Link, wire_time
from smhw.runtime.config import Puppet, Servo

LEVELS = ("error", "warning")
"""A finding's levels: an error stops the start, a warning is reported."""


@dataclass(frozen=True)
class Finding:
    """One result of a start-up check."""

    level: Literal["error", "warning"]
    servo: str | None
    """Servo name (None: the whole puppet)."""
    message: str
    wire_bound: str | None = None
    """The bus :func:`check_wire_budget` found too slow for its rate (None: not that warning), for
    the summary's hint, which must not read it back out of the message."""

    def __post_init__(self) -> None:
        if self.level not in LEVELS:  # a "fatal" finding would pass as a mere warning
            raise SmhwError(
                f"a start-up finding's level must be {' or '.join(map(repr, LEVELS))}, not {self.level!r}"
            )

    def __str__(self) -> str:
        if not self.servo or self.message.startswith((f"{self.servo} ", f"{self.servo}:")):  # named already
            return self.message
        return f"{self.servo}: {self.message}"


class StartupError(SmhwError):
    """The puppet cannot start; nothing was enabled. ``findings`` lists every problem found.

    The errors (what stopped the start) come first; warnings found on the way follow under a
    line of their own, so a long list does not hide the one thing to fix."""

    def __init__(self, summary: str, findings: Sequence[Finding]) -> None:
        self.findings = tuple(findings)
        errors = [f for f in self.findings if f.level == "error"]
        warnings = [f for f in self.findings if f.level != "error"]
        lines = [summary, *(f"  - {f}" for f in errors or warnings)]
        if errors and warnings:
            lines.append(f"  warnings ({len(warnings)}; they alone would not stop the start):")
            lines += [f"  - {f}" for f in warnings]
        super().__init__("\n".join(lines))


class StartupInterrupted(StartupError):
    """Ctrl-C (or SIGTERM) during start-up: nothing was enabled; ``smhw play`` exits 130."""


T = TypeVar("T")

PATIENCE = (0.05, 0.2)
"""s: the pauses before a start-up transaction is asked again, after its own tries all failed (a
servo busy or a bus disturbed for tens of milliseconds; start-up has no cycle deadline)."""


class CheckContext:
    """What a check sees: the puppet, its buses, and register reads that remember their values.

    ``pause(seconds)`` waits on the session's clock; with it, a read or write whose tries all fail
    is asked again after each of the :data:`PATIENCE` pauses."""

    def __init__(
        self, puppet: Puppet, links: Sequence[Link], pause: Callable[[float], None] | None = None
    ) -> None:
        self.puppet = puppet
        self.links = list(links)
        self._pause = pause
        self._link_of: dict[str, Link] = {}
        for link in self.links:
            for i in link.servos:
                self._link_of[puppet.servos[i].name] = link
        self._cache: dict[tuple[str, str], int] = {}

    def servo(self, servo: Servo | str) -> Servo:
        """The puppet's servo of that name (a Servo is taken as it is); an unknown name is an
        SmhwError naming the closest (:meth:`Puppet.unknown_servo_message`)."""
        if not isinstance(servo, str):
            return servo
        try:
            return self.puppet.servo(servo)
        except KeyError:
            raise SmhwError(self.puppet.unknown_servo_message(servo)) from None

    def link(self, servo: Servo | str) -> Link:
        return self._link_of[self.servo(servo).name]

    def read(self, servo: Servo | str, register: str) -> int:
        """One register of one servo (a Servo or its name; raw signed value), read once per start."""
        servo = self.servo(servo)
        key = (servo.name, register)
        if key not in self._cache:
            bus = self.link(servo).bus
            self._cache[key] = patiently(lambda: bus.read(servo.id, register), self._pause)
        return self._cache[key]

    def write(self, servo: Servo | str, register: str, value: int) -> None:
        """Write one register of one servo (acknowledged), patiently like :meth:`read`."""
        servo = self.servo(servo)
        bus = self.link(servo).bus
        patiently(lambda: bus.write(servo.id, register, value), self._pause)
        self._cache[(servo.name, register)] = value

    def read_role(self, servo: Servo | str, role: str) -> int | None:
        """The register playing ``role`` (smhw.servos ROLES), or None if the model has none."""
        servo = self.servo(servo)
        reg = servo.model.role(role)
        return None if reg is None else self.read(servo, reg.name)


def patiently(transaction: Callable[[], T], pause: Callable[[float], None] | None) -> T:
    """``transaction()``; while it fails for want of a good reply, asked again after each of the
    :data:`PATIENCE` pauses (``pause(seconds)``; None: no second round)."""
    for wait in (*PATIENCE, None) if pause is not None else (None,):
        try:
            return transaction()
        except (NoReplyError, CorruptReplyError):
            if wait is None or pause is None:
                raise
            pause(wait)
    raise AssertionError("unreachable")


Check = Callable[[CheckContext], Iterable[Finding]]


def check_identity(
    puppet: Puppet, links: Sequence[Link], pause: Callable[[float], None] | None = None
) -> None:
    """Every mapped servo answers a ping with the configured model; else a StartupError listing all.
    A servo the broadcast ping missed is pinged on its own, patiently when ``pause`` is given."""
    findings: list[Finding] = []
    for link in links:
        servos = [puppet.servos[i] for i in link.servos]
        try:
            found = link.bus.broadcast_ping([s.id for s in servos])
        except BusError:
            found = {}
        for s in servos:
            info = found.get(s.id)
            if info is None:
                try:
                    info = patiently(lambda: link.bus.ping(s.id), pause)  # noqa: B023 - called at once
                except CorruptReplyError:
                    findings.append(
                        Finding(
                            "error",
                            s.name,
                            f"{s.label} answers garbled: two servos probably share ID {s.id}, or the cable "
                            "is loose (`smhw doctor` names shared IDs)",
                        )
                    )
                    continue
                except BusError:
                    findings.append(
                        Finding(
                            "error",
                            s.name,
                            f"{s.label} does not answer (check power, cable, ID and baud rate; `smhw scan`)",
                        )
                    )
                    continue
            if info.model is None or info.model.name != s.model.name:
                findings.append(
                    Finding(
                        "error",
                        s.name,
                        f"{s.label}: the config says {s.model.name}, the servo found is {info.model_name}",
                    )
                )
    if findings:
        missing = sum("does not answer" in f.message for f in findings)
        garbled = sum("answers garbled" in f.message for f in findings)
        wrong = len(findings) - missing - garbled
        parts = []
        if missing:
            parts.append(f"{missing} servo(s) missing")
        if garbled:
            parts.append(f"{garbled} with garbled replies")
        if wrong:
            parts.append(f"{wrong} of the wrong model")
        raise StartupError(f"{puppet.name}: {', '.join(parts)}; no torque was enabled:", findings)


WIRE_WARN = 0.6
"""Share of the period a cycle's own bus traffic may take before the start warns of overruns."""


def check_wire_budget(puppet: Puppet, links: Sequence[Link], period: float) -> list[Finding]:
    """A warning for each bus whose SYNC_READ + SYNC_WRITE take more than :data:`WIRE_WARN` of the
    period on the wire alone: the adapter's latency and the host come on top, so such a loop
    overruns (at 1 Mbps and 500 Hz: 4 X servos take 46 %; 11 take 95 % with Fast Sync Read)."""
    findings = []
    for link in links:
        n = len(link.servos)
        if n == 0:
            continue
        model = puppet.servos[link.servos[0]].model
        read = model.register(model.roles["present_position"]).size
        write = model.register(model.roles["goal_position"]).size
        try:
            nbytes = link.bus.group_read_bytes(list(link.ids), read) + link.bus.group_write_bytes(n, write)
        except UnsupportedError:  # a plugin driver that does not say
            continue
        wire = wire_time(puppet, link, nbytes, n)
        share = wire / period
        if share <= WIRE_WARN:
            continue
        baud = puppet.buses[link.name].baud
        verdict = "more than the period: every cycle will overrun" if share > 1 else "expect overruns"
        findings.append(
            Finding(
                "warning",
                None,
                f"bus {link.name!r}: each cycle's position read and goal write of {n} servos take "
                f"{wire * 1e3:.2f} ms on the wire at {baud} bps, {share:.0%} of the {period * 1e3:.2f} ms "
                f"period ({1 / period:g} Hz), before the adapter's latency and the host's own time; "
                f"{verdict}. Raise the servos' baud rate, split them over more buses, or lower the rate",
                wire_bound=link.name,
            )
        )
    return findings


def check_operating_mode(ctx: CheckContext) -> Iterable[Finding]:
    """Goal Position only moves a servo in a position mode."""
    for s in ctx.puppet.servos:
        if "operating_mode" not in s.model.registers:
            continue
        mode = ctx.read(s, "operating_mode")
        ok = (3, 4, 5) if s.model.protocol == "dxl2" else (0,)
        if mode not in ok:
            yield Finding(
                "error",
                s.name,
                f"{s.label} is in operating mode {mode}; position control needs mode {ok[0]} "
                "(write operating_mode with torque off)",
            )


def eeprom_position_limits(ctx: CheckContext, s: Servo) -> tuple[int | None, int | None]:
    """The servo's position limits when they bound Goal Position (None where they do not)."""
    dxl2_mode = "operating_mode" in s.model.registers and s.model.protocol == "dxl2"
    if dxl2_mode and ctx.read(s, "operating_mode") != 3:  # only single-turn position mode is limited
        return None, None
    lo, hi = ctx.read_role(s, "min_position_limit"), ctx.read_role(s, "max_position_limit")
    if lo is None or hi is None or (lo == 0 and hi == 0):
        return None, None
    return lo, hi


def _calibration_eeprom(ctx: CheckContext) -> Iterable[Finding]:
    """The calibration against the servos' EEPROM: :func:`smhw.calibration.eeprom.check_eeprom`
    (a differing homing offset is an error, differing position limits a warning)."""
    from smhw.calibration.eeprom import check_eeprom

    return check_eeprom(ctx)


STARTUP_CHECKS: list[Check] = [check_operating_mode, _calibration_eeprom]
"""The checks run on every start, in order (after :func:`check_identity`)."""


def register_check(check: Check) -> Check:
    """Add a check to every start (usable as a decorator); returns it."""
    if check not in STARTUP_CHECKS:
        STARTUP_CHECKS.append(check)
    return check


def run_checks(ctx: CheckContext, checks: Sequence[Check]) -> list[Finding]:
    """Run ``checks``; raise StartupError if any finds an error (a check that cannot read a servo is one)."""
    findings: list[Finding] = []
    for check in checks:
        try:
            findings.extend(check(ctx))
        except BusError as exc:
            name = getattr(check, "__name__", repr(check))
            findings.append(Finding("error", None, f"{name} could not read a servo: {exc}"))
    errors = [f for f in findings if f.level == "error"]
    if errors:
        raise StartupError(f"{ctx.puppet.name}: start-up checks failed; no torque was enabled:", findings)
    return findings
