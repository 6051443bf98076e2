"""The calibration flow: the steps both front ends (interactive, ``--steps`` script) drive.

:class:`Calibrator` works on an opened puppet (its buses, from ``smhw.runtime.buses``). It never
prompts and never waits for a person: a front end calls its steps in order and feeds it samples
while the hand moves the puppet::

    cal = Calibrator(puppet, links)
    cal.check_servos()            # every servo answers (optional: start() checks too)
    cal.start()                   # servos answer, torque off, EEPROM noted
    cal.begin("reference")        # the puppet is in the reference pose
    cal.sample()                  # ... repeatedly: every call reads every servo once
    cal.begin("sweep")            # each joint through its whole range
    cal.sample() ...
    cal.begin("direction")        # each joint a little in its positive direction
    cal.sample() ...
    plan = cal.solve()            # offsets, ranges, directions; CalibrationError lists problems
    calibration = cal.commit(plan, path)   # EEPROM written and verified, then the file

Nothing reaches EEPROM or disk before :meth:`commit`; if committing fails the servos' previous
EEPROM values are written back and no file is written. A servo that stops answering at any step
raises :class:`ServoLostError` naming it.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import ValidationError

from smhw import stop_signals
from smhw.calibration.data import Calibration, ServoCalibration, save
from smhw.calibration.eeprom import expected_registers, write_registers
from smhw.calibration.offsets import Encoder, Placement, PlacementError, encoder_of, place
from smhw.calibration.problems import CalibrationError, Problem, ServoLostError, errors
from smhw.calibration.puppet import REFERENCE_POSE, reference_angle, servo_angle_limits
from smhw.calibration.sweep import DirectionCheck, Track
from smhw.drivers import BusError
from smhw.errors import SmhwError
from smhw.runtime.buses import Link
from smhw.runtime.checks import check_identity
from smhw.runtime.config import Puppet, Servo
from smhw.textsource import closest

Phase = Literal["idle", "reference", "sweep", "direction"]
PHASES: tuple[Phase, ...] = ("reference", "sweep", "direction")


class StepOrderError(SmhwError, RuntimeError):
    """A :class:`Calibrator` step called out of order or by a wrong name (a programming mistake
    of the front end, told as such: which call, and what comes first)."""


@dataclass(frozen=True)
class Settings:
    """Thresholds of the flow, as servo angles (rad)."""

    margin: float = 0.02
    """The safe range stops this far inside the swept extremes (~1°; hard stops are not goals)."""
    min_range: float = 0.1
    """A joint that moved less than this (~6°) during the sweep is reported, not calibrated."""
    min_direction: float = 0.05
    """The direction move must be at least this (~3°), and clearly one way."""
    verify_tolerance: float = 0.05
    """After writing EEPROM, the position read must be this close to the one predicted."""


@dataclass
class ServoState:
    """What the flow knows of one servo being calibrated."""

    servo: Servo
    link: Link
    encoder: Encoder
    reference_angle: float
    limits: tuple[float, float]
    """Servo angles its joints' limits allow (rad)."""
    eeprom: dict[str, int]
    """Calibration's EEPROM items as found at start (restored if committing fails)."""
    track: Track
    reference: int | None = None
    direction: DirectionCheck | None = None
    out_of_range: int | None = None
    """A reading outside the servo's position range (multi-turn mode), if one was seen."""

    @property
    def name(self) -> str:
        return self.servo.name

    def ticks(self, rad: float) -> int:
        return max(1, round(rad / self.servo.model.position_scale))


@dataclass(frozen=True)
class Reading:
    """One servo in one sample, for a live readout."""

    name: str
    raw: int
    value: int
    """Unwrapped reading (ticks since start, in the first reading's space)."""
    low: int
    high: int
    reference: int | None
    direction: int | None
    """+1/-1 once the direction move is clear, else None."""
    scale: float
    """rad per tick."""

    def degrees(self, ticks: int) -> float:
        return math.degrees(ticks * self.scale)


@dataclass(frozen=True)
class Plan:
    """The result of :meth:`Calibrator.solve`: a calibration per servo, not yet written."""

    servos: dict[str, ServoCalibration]
    placements: dict[str, Placement]
    problems: tuple[Problem, ...] = ()
    """Warnings (errors are raised)."""


@dataclass
class Commit:
    """What :meth:`Calibrator.commit` wrote."""

    calibration: Calibration
    path: Path
    backup: Path | None
    written: dict[str, dict[str, int]] = field(default_factory=dict)
    """servo -> EEPROM items written."""


class CommitInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM, SIGHUP: ``smhw.cli.main`` makes them KeyboardInterrupt) while the
    EEPROM was being written: the values found at the start were written back (``restored``: what
    was, as warnings, and what could not be, as errors) and no file was written."""

    def __init__(self, restored: Sequence[Problem]) -> None:
        super().__init__()
        self.restored = tuple(restored)


def stop_signals_noted() -> stop_signals.handling[stop_signals.Noted]:
    """``with stop_signals_noted() as arrived:`` inside, Ctrl-C, SIGTERM and SIGHUP are noted (in
    ``arrived``), not raised: for a step that must not be cut in two, such as the EEPROM rollback (a
    logout sends SIGHUP, then SIGTERM). Signals that are ignored stay ignored; off the main thread
    nothing changes (smhw.stop_signals)."""
    return stop_signals.handling(stop_signals.Noted())


class Calibrator:
    """Calibrates ``servos`` (names; default every servo) of a puppet whose buses are ``links``."""

    def __init__(
        self,
        puppet: Puppet,
        links: Sequence[Link],
        *,
        servos: Sequence[str] | None = None,
        settings: Settings | None = None,
    ) -> None:
        self.puppet = puppet
        self.links = list(links)
        self.settings = settings or Settings()
        names = [s.name for s in puppet.servos] if servos is None else list(servos)
        unknown = [n for n in names if n not in {s.name for s in puppet.servos}]
        if unknown:
            raise KeyError(puppet.unknown_servo_message(unknown[0]))
        self.names = names
        self.phase: Phase = "idle"
        self.states: dict[str, ServoState] = {}
        self._link_of = {puppet.servos[i].name: link for link in self.links for i in link.servos}
        self._started = False
        self._identified = False

    # ---- steps ------------------------------------------------------------------------------

    def check_servos(self) -> None:
        """Every servo answers with its configured model, else a StartupError listing the others
        by name and ID. Touches nothing: a front end calls it before asking the user to support
        the puppet, so a missing servo is reported before any prompt."""
        check_identity(self.puppet, self.links)
        self._identified = True

    def start(self) -> None:
        """Every servo answers with its configured model; torque off on the servos calibrated;
        their operating mode allows position control; their EEPROM items are noted."""
        if not self._identified:
            self.check_servos()
        problems: list[Problem] = []
        selected = [self.puppet.servo(n) for n in self.names]
        for s in selected:
            link = self._link_of[s.name]
            try:
                link.bus.torque_off([s.id])
                mode = (
                    link.bus.read(s.id, "operating_mode") if "operating_mode" in s.model.registers else None
                )
                eeprom = {
                    name: link.bus.read(s.id, name) for name in expected_registers(s.model, s.calibration)
                }
            except BusError as exc:
                raise ServoLostError(f"{s.label} stopped answering while starting: {exc}") from exc
            ok = (3, 4, 5) if s.model.protocol == "dxl2" else (0,)
            if mode is not None and mode not in ok:
                problems.append(
                    Problem(
                        s.name,
                        f"{s.label} is in operating mode {mode}; calibration and position control need mode "
                        f"{' or '.join(map(str, ok))} (write operating_mode with torque off)",
                    )
                )
                continue
            self.states[s.name] = ServoState(
                servo=s,
                link=link,
                encoder=encoder_of(s.model, mode),
                reference_angle=reference_angle(self.puppet, s),
                limits=servo_angle_limits(self.puppet, s),
                eeprom=eeprom,
                track=Track(0),
            )
        if problems:
            raise CalibrationError(f"{self.puppet.name}: cannot calibrate; nothing was written:", problems)
        first = self._read()
        for name, st in self.states.items():
            st.track = Track(first[name], st.encoder.wrap)
            self._note_range(st, first[name])
        self._started = True

    def begin(self, phase: Phase) -> None:
        """Enter the next step (the same step again is allowed: a script may sweep in parts)."""
        if phase not in PHASES:
            close = closest(str(phase), PHASES)
            did = f"; did you mean {close[0]!r}?" if close else ""
            raise StepOrderError(
                f"unknown step {phase!r}: the steps are {', '.join(PHASES)}, in that order{did}"
            )
        self._check_started(f"begin({phase!r})")
        if phase == self.phase:
            return
        order = ("idle", *PHASES)
        if order.index(phase) != order.index(self.phase) + 1:
            raise StepOrderError(
                f"the step after {self.phase!r} is {order[order.index(self.phase) + 1]!r}, not {phase!r}"
            )
        if phase == "sweep":
            for st in self.states.values():
                st.reference = st.track.value
                st.track.restart_extremes()
        elif phase == "direction":
            for st in self.states.values():
                st.track.stop_extremes()  # the range is the sweep's alone (docs/calibration.md)
                st.direction = DirectionCheck(st.track.value)
        self.phase = phase

    def sample(self) -> dict[str, Reading]:
        """Read every servo being calibrated once and record it in the current step."""
        self._check_started("sample()")
        if self.phase == "idle":
            raise StepOrderError(f"sample() comes in a step: call begin({PHASES[0]!r}) first")
        raw = self._read()
        out = {}
        for name, st in self.states.items():
            value = st.track.feed(raw[name])
            self._note_range(st, raw[name])
            direction = None
            if st.direction is not None:
                st.direction.feed(value)
                direction = st.direction.verdict(st.ticks(self.settings.min_direction))[0]
            out[name] = Reading(
                name,
                raw[name],
                value,
                st.track.lo,
                st.track.hi,
                st.reference if st.reference is not None else (value if self.phase == "reference" else None),
                direction,
                st.servo.model.position_scale,
            )
        return out

    def solve(self) -> Plan:
        """Offsets, ranges and directions for every servo; CalibrationError lists every problem."""
        if self.phase != "direction":
            raise StepOrderError(f"solve() comes after the direction step (now at {self.phase!r})")
        problems: list[Problem] = []
        servos: dict[str, ServoCalibration] = {}
        placements: dict[str, Placement] = {}
        for name, st in self.states.items():
            got = self._solve_servo(st, problems)
            if got is not None:
                servos[name], placements[name] = got
        if errors(problems):
            raise CalibrationError(
                f"{self.puppet.name}: calibration not written ({len(errors(problems))} problem(s)); "
                "fix them and calibrate again:",
                problems,
            )
        return Plan(servos, placements, tuple(problems))

    def commit(
        self,
        plan: Plan,
        path: str | Path,
        previous: Calibration | None = None,
        *,
        before_file: Callable[[], None] | None = None,
    ) -> Commit:
        """Write EEPROM (offset, limits) and verify it, then write the calibration file atomically.

        ``previous`` (the file being recalibrated) keeps the servos not calibrated now. On any
        failure, a Ctrl-C included (then :class:`CommitInterrupted`), the EEPROM values found at
        start are written back, with stop signals held off (:func:`stop_signals_noted`), and no
        file is written. ``before_file`` is called once the EEPROM is written and verified, just
        before the file: ``smhw calibrate`` stops taking a Ctrl-C as "roll back" there, since from
        then on the calibration is either complete or not written at all.
        """
        target = Path(path)
        written: dict[str, dict[str, int]] = {}
        try:
            now = self._read()
            for name, cal in plan.servos.items():
                st = self.states[name]
                values = expected_registers(st.servo.model, cal)
                written[name] = values
                write_registers(st.link.bus, st.servo.id, st.servo.model, values)
            self._verify(plan, now)
            if before_file is not None:
                before_file()
            if previous is not None:
                calibration = previous
                for name, cal in plan.servos.items():
                    calibration = calibration.with_servo(name, cal)
            else:
                calibration = Calibration(
                    puppet=self.puppet.name, reference_pose=REFERENCE_POSE, servos=plan.servos
                )
            backup = None
            if target.exists():
                backup = target.with_name(target.name + ".bak")
                shutil.copy2(target, backup)
            save(calibration, target)
        except BaseException as exc:
            with stop_signals_noted():  # a second signal must not cut the rollback short
                restored = self.restore(written)
            if isinstance(exc, CalibrationError | BusError | OSError):
                raise CalibrationError(
                    f"{self.puppet.name}: calibration not written: {exc}", restored
                ) from exc
            if isinstance(exc, KeyboardInterrupt):
                raise CommitInterrupted(restored) from exc
            raise
        return Commit(calibration, target, backup, written)

    def restore(self, touched: Mapping[str, Mapping[str, int]]) -> list[Problem]:
        """Write back the EEPROM values found at start on the servos in ``touched``; returns what
        could not be restored (as problems) and what was (as warnings)."""
        out: list[Problem] = []
        for name in touched:
            st = self.states[name]
            try:
                write_registers(st.link.bus, st.servo.id, st.servo.model, st.eeprom)
                out.append(Problem(name, f"EEPROM restored to {st.eeprom}", "warning"))
            except BusError as exc:
                out.append(Problem(name, f"could not restore its EEPROM {st.eeprom}: {exc}"))
        return out

    # ---- internals --------------------------------------------------------------------------

    def _check_started(self, call: str) -> None:
        if not self._started:
            raise StepOrderError(f"{call} before start(): call start() first (it checks the servos)")

    def _read(self) -> dict[str, int]:
        """Present Position of every servo being calibrated (one group read per bus)."""
        out: dict[str, int] = {}
        lost: list[Problem] = []
        by_link: dict[str, list[Servo]] = {}
        for st in self.states.values():
            by_link.setdefault(st.link.name, []).append(st.servo)
        for link in self.links:
            members = by_link.get(link.name)
            if not members:
                continue
            register = members[0].model.roles["present_position"]
            try:
                got = link.bus.sync_read(register, [s.id for s in members])
            except BusError as exc:
                lost.extend(Problem(s.name, f"{s.label}: {exc}") for s in members)
                continue
            for s in members:
                if s.id in got.failures:
                    lost.append(Problem(s.name, f"{s.label}: {got.failures[s.id]}"))
                else:
                    out[s.name] = got[s.id]
        if lost:
            raise ServoLostError(
                f"{self.puppet.name}: servo(s) stopped answering during the {self.phase} step "
                "(unplugged? power?); calibration stopped, nothing was written:",
                lost,
            )
        return out

    def _note_range(self, st: ServoState, raw: int) -> None:
        m = st.servo.model
        if (
            st.encoder.kind == "wrapping"
            and not m.position_min <= raw <= m.position_max
            and st.out_of_range is None
        ):
            st.out_of_range = raw

    def _solve_servo(
        self, st: ServoState, problems: list[Problem]
    ) -> tuple[ServoCalibration, Placement] | None:
        s, m, cfg = st.servo, st.servo.model, self.settings
        assert st.reference is not None and st.direction is not None
        if st.out_of_range is not None:
            problems.append(
                Problem(
                    s.name,
                    f"it read {st.out_of_range}, outside {m.position_min}..{m.position_max}: the servo is in "
                    "multi-turn mode; switch it to single-turn position feedback (STS: clear bit 4 of the "
                    "phase "
                    "register) and calibrate again",
                )
            )
            return None
        direction, why = st.direction.verdict(st.ticks(cfg.min_direction))
        if direction is None:
            problems.append(
                Problem(
                    s.name,
                    f"direction unclear: during the direction step {why}; move only this joint, a little, "
                    "in its "
                    "positive direction",
                )
            )
        offset_reg = m.role("homing_offset")
        current = st.eeprom.get(offset_reg.name, 0) if offset_reg is not None else 0
        try:
            placed = place(
                m,
                st.encoder,
                current,
                st.track.lo,
                st.track.hi,
                st.reference,
                margin=st.ticks(cfg.margin),
                min_span=st.ticks(cfg.min_range),
            )
        except PlacementError as exc:
            problems.append(Problem(s.name, str(exc)))
            return None
        problems.extend(Problem(s.name, note, "warning") for note in placed.notes)
        if direction is None:
            return None
        try:
            cal = ServoCalibration(
                bus=s.bus,
                id=s.id,
                model=m.name,
                homing_offset=placed.homing_offset if offset_reg is not None else 0,
                direction=1 if direction > 0 else -1,
                range_min=placed.range_min,
                range_max=placed.range_max,
                reference_ticks=placed.reference_ticks,
                reference_angle=st.reference_angle,
            )
        except ValidationError as exc:  # pragma: no cover - place() keeps every field valid
            problems.append(Problem(s.name, f"invalid result: {exc}"))
            return None
        lo, hi = st.limits
        a, b = cal.angle_range()
        if b < lo or a > hi:
            problems.append(
                Problem(
                    s.name,
                    f"its range [{math.degrees(a):.0f}°, {math.degrees(b):.0f}°] (from the reference pose at "
                    f"{math.degrees(st.reference_angle):.0f}°) does not overlap its joints' limits "
                    f"[{math.degrees(lo):.0f}°, {math.degrees(hi):.0f}°]: wrong reference pose or direction?",
                )
            )
            return None
        covered = (min(b, hi) - max(a, lo)) / (hi - lo) if hi > lo else 1.0
        if covered < 0.5:
            problems.append(
                Problem(
                    s.name,
                    f"its range covers only {covered:.0%} of what the model allows "
                    f"([{math.degrees(lo):.0f}°, {math.degrees(hi):.0f}°]); goals beyond are clamped",
                    "warning",
                )
            )
        return cal, placed

    def _verify(self, plan: Plan, before: Mapping[str, int]) -> None:
        """After writing: EEPROM reads back as written, and each position reads where predicted."""
        problems: list[Problem] = []
        after = self._read()
        for name, cal in plan.servos.items():
            st = self.states[name]
            bus, sid, model = st.link.bus, st.servo.id, st.servo.model
            for reg, want in expected_registers(model, cal).items():
                got = bus.read(sid, reg)
                if got != want:
                    problems.append(Problem(name, f"{reg} reads {got} after writing {want}"))
            value = st.track.feed(before[name])
            predicted = value + plan.placements[name].shift
            if abs(after[name] - predicted) > st.ticks(self.settings.verify_tolerance):
                problems.append(
                    Problem(
                        name,
                        f"after writing its homing offset it reads {after[name]}, {predicted} was expected "
                        "(was it moved meanwhile?)",
                    )
                )
        if problems:
            raise CalibrationError("the servos do not read as calibrated:", problems)
