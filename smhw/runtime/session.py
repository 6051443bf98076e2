"""One run of a puppet: start-up, the ramp in, the show, the stop policy, and a torque-safe end.

Lifecycle (docs/runtime.md):

1. open the buses; every mapped servo must answer with the configured model (else a list of the
   missing ones by servo, joints, bus and ID), then the start-up checks run (:mod:`.checks`);
2. read the present pose; a servo too far outside its safe range is an error; the servos' own
   motion profiles are turned off (the runtime streams goals), goal = present, torque on;
3. ramp in: a minimum-jerk move in servo space from the present pose to the show's start pose
   (the body's rest pose, the pose ``smhw generate`` starts from), at least ``ramp_time`` long;
4. the show: each cycle reads (slow registers too when the cycle has time for them), steps the
   model to the cycle's time, writes (:meth:`Session.cycle`);
5. stop (end of the show, Ctrl-C, a fault): the policy ``rest`` ramps to the rest pose and turns
   torque off, ``hold`` keeps the last pose, ``off`` turns torque off at once; a Ctrl-C once the
   show has stopped (the ramp to rest after its end or a fault) lets that ramp go on, and a second
   Ctrl-C, during a ramp or later, turns torque off at once; the ports are closed.

Every cycle of every phase goes through the same read -> command -> limit -> write -> record path,
so the limits and the watchdog are never bypassed.
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from smhw import stop_signals
from smhw.arguments import argument, on_command_line
from smhw.drivers import BusError, CorruptReplyError, GroupRead, NoReplyError, PortError, TorqueError
from smhw.drivers.results import ServoHealth
from smhw.errors import ConfigError, SmhwError
from smhw.fileio import check_output, refuse_recording_over
from smhw.model.chains import Body
from smhw.model.config import body_inputs
from smhw.model.controller import Controller
from smhw.model.generate import check_default_length, default_duration, warn_unreached
from smhw.model.recording import RecordingError
from smhw.model.targets import Target
from smhw.realtime import PRIORITY_MAX, RealtimeScheduling
from smhw.runtime.buses import BusTarget, Link, LockStep, Outcome, clock_for, open_links
from smhw.runtime.checks import (
    PATIENCE,
    STARTUP_CHECKS,
    Check,
    CheckContext,
    Finding,
    StartupError,
    StartupInterrupted,
    check_identity,
    check_wire_budget,
    eeprom_position_limits,
    run_checks,
)
from smhw.runtime.clock import Clock, VirtualClock
from smhw.runtime.config import RATE_MAX, RATE_MIN, Policy, Puppet
from smhw.runtime.gcpause import GcPacer
from smhw.runtime.jointmap import GoalLimiter, JointMap, Ramp, ramp_duration
from smhw.runtime.loop import Ticker, TimingSummary
from smhw.runtime.recording import RuntimeRecorder, runtime_columns
from smhw.runtime.settings import apply_return_delay
from smhw.runtime.slowreads import SLOW_GUARD, Recent, SlowQueue, due_slot, fold_runs, slow_schedule
from smhw.runtime.watchdog import TEMPERATURE_MARGIN, FaultEvent, Thresholds, Watchdog
from smhw.sim.clock import VirtualClock as SimClock

log = logging.getLogger("smhw.runtime")

F64 = NDArray[np.float64]
BOOL = NDArray[np.bool_]
Phase = Literal["ramp-in", "show", "ramp-out", "done"]
StopReason = Literal["finished", "interrupted", "fault", "recording", "error"]
STOP_REQUESTS: tuple[StopReason, ...] = ("finished", "interrupted", "fault", "recording")
"""The reasons :meth:`Session.request_stop` takes ("error" is the runtime's own: an exception)."""


class SessionError(SmhwError):
    """A Session used out of order: run before start, a second run, use after close."""


ONE_SHOW = "a Session runs one show: make a new Session"

PRESENT_READ_TRIES = 3
START_RETRIES = 4
"""Extra tries of each start-up transaction (the show's own ``retries`` are bounded by its cycle)."""
TORQUE_OFF_PATIENCE = 0.5
"""s: how long the final torque-off keeps retrying servos that did not acknowledge (a brown-out)."""
HOLD_GRACE_S = 0.5
"""s: after a Ctrl-C ended a show holding its pose (``hold``), how long :func:`play` waits for a
second one (torque off at once) before it leaves the puppet holding: a double press is one gesture,
and its second press must not land after the handlers are gone (it would kill the process)."""


@dataclass
class CycleInfo:
    """What a cycle hook sees (a motor program, a logger): the show time and the model."""

    t: float
    cycle: int
    controller: Controller
    measured: F64
    """Measured joint angles (rad, global joint order; NaN where not known this cycle)."""
    session: Session


class CycleHook(Protocol):
    """Called every show cycle before the model steps; may add targets or stop the show.

    ``columns`` names extra recording columns; the call returns their values for the cycle.
    """

    columns: Sequence[str]

    def __call__(self, cycle: CycleInfo) -> Sequence[float]: ...


@dataclass(frozen=True)
class ServoReport:
    """How one servo did."""

    name: str
    label: str
    joints: tuple[str, ...]
    """``<chain>.<joint>`` of each joint it drives."""
    bus: str
    id: int
    worst_tracking: float
    """rad: largest |measured - goal written the cycle before| during the show."""
    range_clamps: int
    velocity_clamps: int
    missed_reads: int
    fault: FaultEvent | None
    retries: int = 0
    """Tries after the first, in every exchange with the servo since its bus was opened: a reply
    lost, late or corrupt and asked again (a noisy cable, a loose connector, a baud at its edge)."""
    timeouts: int = 0
    """Tries with no reply."""
    corrupt: int = 0
    """Tries with a corrupt reply (checksum, truncated)."""


@dataclass(frozen=True)
class PlayResult:
    """The summary of a run."""

    puppet: str
    reason: StopReason
    policy: Policy
    """The end the run took (the stop or fault policy, or ``off`` after a second Ctrl-C)."""
    show_time: float
    """s of the show played (its time when it stopped)."""
    duration: float
    """s the show was planned to last."""
    ramp_in: float
    timing: TimingSummary
    servos: tuple[ServoReport, ...]
    faults: tuple[FaultEvent, ...]
    findings: tuple[Finding, ...]
    """Start-up warnings."""
    torque_on_at_end: tuple[str, ...]
    """Servos that may still have torque on: with ``hold``, the servos left holding; otherwise those
    whose torque-off was not acknowledged (empty: a torque-safe end)."""
    wall: float
    recording: Path | None
    rows: int
    slow_postponed: int = 0
    """Cycles in which a due slow-register read waited because the cycle had no time left for it."""
    recording_error: str | None = None
    """Why the recording stopped being written (the show was then stopped by the stop policy)."""
    virtual: bool = False
    """Run on the simulator's virtual clock: periods and work are simulated time (wire, servos),
    not the host's."""
    ramp_cut: bool = False
    """The ramp to rest ended early: no servo was left in the show, every one had failed (a lost
    adapter, a brown-out; they may answer again, rebooted with torque off)."""
    priority: int = 0
    """The real-time priority (SCHED_FIFO) the loop ran at; 0: the normal scheduler."""
    priority_refused: str | None = None
    """Why the real-time priority asked for was not set."""
    show_started: bool = True
    """False: the run stopped during the ramp in, before the show's first cycle."""
    interrupted_in: Phase | None = None
    """The phase the first Ctrl-C (SIGINT, SIGTERM) or hang-up arrived in; None: none arrived.
    ``"ramp-out"`` or ``"done"``: the show had stopped already (it finished, or the watchdog or the
    recording stopped it; ``reason`` says which), and that end went on (``policy``: ``off`` if a
    second one turned torque off at once). ``smhw play`` exits 130 whenever one arrived."""
    exchanges_retried: int = 0
    """Exchanges the buses tried again, each once (a group read asked again of several servos is
    one); each servo's ``retries`` counts only its own failed replies."""

    @property
    def clamps(self) -> int:
        return sum(s.range_clamps + s.velocity_clamps for s in self.servos)


@dataclass
class _Read:
    """What one bus read gave in one cycle."""

    positions: dict[int, int] = field(default_factory=dict)
    failed: dict[int, str] = field(default_factory=dict)
    alarms: dict[int, tuple[str, ...]] = field(default_factory=dict)
    slow: _Slow | None = None


@dataclass
class _Live:
    """One bus's servos still in the show, as the cycle uses them (rebuilt when one fails)."""

    index: NDArray[np.intp]
    """Their joint-map indices."""
    ids: tuple[int, ...]
    pairs: tuple[tuple[int, int], ...]
    """(joint-map index, ID) of each."""


@dataclass(frozen=True)
class _SlowChecks:
    """Where one servo's slow-register values go in the watchdog (its model's registers)."""

    i: int
    id: int
    power: tuple[tuple[str, str, float | None], ...]
    """(watchdog check, register, scale) for temperature and voltage, in that order."""
    torque: str | None


@dataclass
class _Slow:
    """What one bus's slow read gave (registers by name, by ID)."""

    values: dict[str, dict[int, int]] = field(default_factory=dict)
    error: BaseException | None = None
    """A failure of the slow read itself (the position read went through)."""


class Session:
    """A puppet on its buses for one run. Use :func:`smhw.runtime.play` unless you need the steps."""

    def __init__(
        self,
        puppet: Puppet,
        buses: Mapping[str, BusTarget],
        *,
        rate: float | None = None,
        checks: Sequence[Check] | None = None,
        clock: Clock | None = None,
        pace: float = 0.0,
        priority: int | None = None,
    ) -> None:
        self.puppet = puppet
        self.body = puppet.body
        self.spec = puppet.runtime
        self.rate = float(rate if rate is not None else self.spec.rate)
        if not (math.isfinite(self.rate) and RATE_MIN <= self.rate <= RATE_MAX):
            raise ConfigError(
                f"the cycle rate must be within {RATE_MIN:g}..{RATE_MAX:g} Hz, not {rate}",
                key=argument("rate"),
            )
        self.dt = 1.0 / self.rate
        self.priority = self.spec.priority if priority is None else priority
        if not 0 <= self.priority <= PRIORITY_MAX:
            raise ConfigError(
                f"the real-time priority must be 0 (normal scheduling) or 1..{PRIORITY_MAX}, not {priority}",
                key=argument("priority"),
            )
        self.priority_refused: str | None = None
        """Why the real-time priority asked for was not set (the show ran with the normal scheduler)."""
        self.priority_used = 0
        """The real-time priority the loop ran at (0: the normal scheduler, or not run yet)."""
        self.checks = list(STARTUP_CHECKS if checks is None else checks)
        check_pace(pace)
        if clock is not None and not isinstance(clock, Clock):  # checked before any torque is on
            raise ConfigError(
                "must be a smhw.runtime.Clock (realtime, now, sleep_until, sync): "
                "smhw.runtime.MonotonicClock, smhw.runtime.VirtualClock, or None (the buses choose), not "
                f"{type(clock).__module__}.{type(clock).__qualname__}"
                + (", a simulated bus's own clock" if isinstance(clock, SimClock) else ""),
                key="clock",
            )
        self.jmap = JointMap(self.body, puppet.servos)
        self.limiter = GoalLimiter(self.jmap)
        n = len(self.jmap)
        self.active = np.ones(n, dtype=bool)
        """Servos still in the show (not failed); cleared only by ``_failed``, which keeps the
        per-bus tables of the servos still in the show (``_live``) in step."""
        self.ticks = np.zeros(n)
        self.fresh = np.zeros(n, dtype=bool)
        self._all_fresh = False
        """Every servo's position was read this cycle (the usual cycle: masks by :attr:`fresh` are
        all-true and skipped)."""
        self.age = np.zeros(n, dtype=np.int64)
        """Cycles since each servo's position was last read."""
        self.worst = np.zeros(n)
        self.missed_reads = np.zeros(n, dtype=np.int64)
        self.findings: list[Finding] = []
        self.phase: Phase = "ramp-in"
        self.reason: StopReason = "finished"
        self.policy: Policy = self.spec.stop
        self._stop_request: StopReason | None = None
        self._interrupted = False
        self._hung_up = False
        self._interrupted_in: Phase | None = None
        """The phase the first Ctrl-C or hang-up arrived in (the result's ``interrupted_in``)."""
        self._said_going_on = False
        """The ramp-out going on after a Ctrl-C has been said (once)."""
        self._ports_failed: set[str] = set()
        """Buses whose port failed (a pulled adapter): torque-off tries them last."""
        self._off_now = False
        self._ramp_cut = False
        self._disable: dict[str, list[int]] = {}
        self._links = open_links(puppet, buses)
        try:
            if clock is None:
                clock = clock_for(self._links, pace=pace, spin=self.spec.spin)
            self.clock = clock
            self._check_register_names()
        except BaseException:
            for link in self._links:
                link.close()
            raise
        self._virtual = isinstance(self.clock, VirtualClock)
        self.lockstep = LockStep(self._links, self.clock, threaded=not self._virtual)
        self.ticker = Ticker(self.clock, self.dt)
        self.watchdog: Watchdog | None = None
        self.controller = Controller(self.body)
        self._poser = Controller(self.body)
        """Only for the end points of ramp poses (the model does not run during ramps)."""
        self._drives = (self.jmap.coupling.T != 0.0).astype(float)
        """joints x servos: 1 where the servo drives the joint."""
        self._joint_servo: NDArray[np.intp] | None = None
        """The servo of each joint when no joint has two (the config's rule; 0 for virtual joints)."""
        if not (self._drives.sum(axis=1) > 1).any():
            self._joint_servo = np.argmax(self._drives, axis=1)
        self._rest = self.controller.y.copy()
        self._names = {
            link.name: (
                puppet.servos[link.servos[0]].model.roles["present_position"],
                puppet.servos[link.servos[0]].model.roles["goal_position"],
            )
            for link in self._links
        }
        self._slow = {link.name: slow_schedule(puppet, link, self.dt) for link in self._links}
        self._slow_slots = max((len(g) for g in self._slow.values()), default=0)
        """Slots in the slow-register schedule: the most chunks any bus has."""
        self._due = _due_table(self.spec.slow_every, self._slow_slots)
        """The slow-schedule slot of each cycle, by cycle modulo the table's length."""
        self._slow_queue = {link.name: SlowQueue(self.spec.slow_every) for link in self._links}
        self._fold = {
            link.name: fold_runs(puppet, link, self._slow[link.name], self._names[link.name][0])
            for link in self._links
        }
        """Per bus and slot, the run read in place of Present Position when the slot is folded."""
        self._live = {link.name: self._live_on(link) for link in self._links}
        self._some_failed = False
        self._link_order = np.concatenate(
            [np.zeros(0, np.intp), *(self._live[lk.name].index for lk in self._links)]
        )
        """Every bus's servos, in link order (the order :meth:`_take_reads` lists their ticks)."""
        self._slow_checks = {link.name: self._slow_checks_of(link) for link in self._links}
        self._fold_now: dict[str, int] = {}
        """The slot each bus folds into this cycle's position read."""
        self._rest_of_cycle = Recent()
        """What a cycle takes after its read phase (model, write, record)."""
        self.recorder: RuntimeRecorder | None = None
        self.recording_error: str | None = None
        self.hooks: list[CycleHook] = []
        self._targets: Sequence[Target] = ()
        self._target_ids: list[int] = []
        """The show's targets and their ids in the controller (for the end-of-show warnings)."""
        self._show_k0 = 0
        self._ramp: Ramp | None = None
        self._prev_goal_angles: F64 | None = None
        self._last: tuple[F64, F64] | None = None
        """The last cycle's model row and commanded joint pose."""
        self._k_read = 0
        self._measured = self.jmap.angles(self.ticks)
        """This cycle's measured servo angles (rad), from :attr:`ticks` once they are read."""
        self._observed = [c for c in self.body.chains if c.loop.observe == "measured"]
        """Chains whose model observes the measured pose (the others their own state)."""
        self._started = False
        self._torque_left: list[str] = []
        self.ramp_in = 0.0
        self.show_time = 0.0
        self._show_started = False
        self.duration = 0.0
        self._closed = False
        self._ran = False
        """run() was called (a Session runs one show)."""

    def _live_on(self, link: Link) -> _Live:
        pairs = tuple((i, sid) for i, sid in zip(link.servos, link.ids, strict=True) if self.active[i])
        return _Live(np.array([i for i, _ in pairs], dtype=np.intp), tuple(s for _, s in pairs), pairs)

    def _slow_checks_of(self, link: Link) -> list[_SlowChecks]:
        out = []
        for i, sid in zip(link.servos, link.ids, strict=True):
            model = self.puppet.servos[i].model
            power = []
            for role, check in (("present_temperature", "temperature"), ("present_voltage", "voltage")):
                reg = model.role(role)
                if reg is not None:
                    power.append((check, reg.name, reg.scale))
            torque = model.role("torque_enable")
            out.append(_SlowChecks(i, sid, tuple(power), torque.name if torque is not None else None))
        return out

    def _check_register_names(self) -> None:
        for link in self._links:
            names = {
                (
                    self.puppet.servos[i].model.roles["present_position"],
                    self.puppet.servos[i].model.roles["goal_position"],
                )
                for i in link.servos
            }
            if len(names) > 1:
                raise ConfigError(
                    f"bus {link.name!r} mixes servo models whose position registers differ "
                    f"({sorted(names)}); put them on separate buses",
                    file=self.puppet.path,
                )

    # ---- requests (signal handlers, motor programs) --------------------------------------

    def slack(self) -> float:
        """Seconds left before the next cycle's deadline (negative: the cycle is late)."""
        return self.ticker.deadline(self.ticker.k + 1) - self.clock.now()

    def request_stop(self, reason: StopReason = "interrupted") -> None:
        """End the show at the next cycle with the stop policy (a fault: with the fault policy).

        ``reason`` (one of :data:`STOP_REQUESTS`) is the result's ``reason``; the first request wins."""
        if reason not in STOP_REQUESTS:
            raise SmhwError(
                "request_stop: the reason must be one of "
                f"{', '.join(map(repr, STOP_REQUESTS))}, not {reason!r}"
            )
        if self._stop_request is None:
            self._stop_request = reason

    def request_off(self) -> None:
        """Turn torque off at the next cycle, whatever the phase."""
        self._off_now = True

    def interrupt(self) -> None:
        """Ctrl-C: the first stops the show with the stop policy, or, once the show has stopped (the
        ramp to rest after its end or a fault, a pose held), lets that end go on; the second turns
        torque off at once, whatever the phase (docs/runtime.md, "Stop").

        After a hang-up the first one only stops: a closed session's SIGTERM is nobody asking twice."""
        if self._interrupted:
            self.request_off()
            return
        self._interrupted = True
        self._note_interruption()
        self.request_stop("interrupted")  # (once the show has stopped, a request changes nothing)

    def hang_up(self) -> None:
        """The terminal went away: stop with the policy, never torque off at once."""
        self._hung_up = True
        self._note_interruption()
        self.request_stop("interrupted")

    def _note_interruption(self) -> None:
        if self._interrupted_in is None:
            self._interrupted_in = self.phase

    # ---- start-up ----------------------------------------------------------------------------

    def start(self) -> None:
        """Steps 1-2 of the lifecycle: identity, checks, present pose, torque on (or StartupError)."""
        if self._closed:
            raise SessionError(f"this Session is closed; {ONE_SHOW}")
        if self._started or self._ran:
            raise SessionError(f"this Session has started already; {ONE_SHOW}")
        puppet = self.puppet
        for link in self._links:  # no deadline yet: a reply lost on a noisy bus is asked again
            link.bus.retries = max(link.retries, START_RETRIES)
        check_identity(puppet, self._links, pause=self._pause)
        try:
            ctx = CheckContext(puppet, self._links, pause=self._pause)
            settings = apply_return_delay(ctx)
            budget = check_wire_budget(puppet, self._links, self.dt)
            self.findings = settings + budget + run_checks(ctx, self.checks)
            thresholds = []
            for i, s in enumerate(puppet.servos):
                lo, hi = eeprom_position_limits(ctx, s)
                if lo is not None and hi is not None:
                    self.jmap.narrow(i, lo, hi)
                thresholds.append(self._thresholds(ctx, i))
        except BusError as exc:
            raise StartupError(
                f"{puppet.name}: a start-up read failed; no torque was enabled:",
                [Finding("error", None, str(exc))],
            ) from None
        for f in self.findings:
            log.warning("start-up warning: %s", f)
        self.watchdog = Watchdog(puppet.servos, self.spec.watchdog, thresholds)
        present = self._read_present()
        outside = ~self.jmap.in_range(present, self.spec.start_tolerance)
        if outside.any():
            findings = []
            for i in map(int, np.flatnonzero(outside)):
                s = puppet.servos[i]
                cal = s.calibration
                a = cal.angle(float(present[i]))
                lo_a, hi_a = sorted((cal.angle(float(self.jmap.lo[i])), cal.angle(float(self.jmap.hi[i]))))
                findings.append(
                    Finding(
                        "error",
                        s.name,
                        f"{s.label} is at {a:.3f} rad ({int(present[i])} ticks), outside its safe range "
                        f"[{lo_a:.3f}, {hi_a:.3f}] rad by more than {self.spec.start_tolerance} rad; "
                        "move it into range by hand (torque is off) or check its calibration",
                    )
                )
            raise StartupError(
                f"{puppet.name}: servos outside their safe range; no torque was enabled:", findings
            )
        self.ticks[:] = present
        self.fresh[:] = True
        if self._stop_request is not None or self._off_now:
            raise StartupInterrupted(f"{puppet.name}: interrupted during start-up; no torque was enabled", [])
        first = self.limiter.reset(present)
        for link in self._links:
            self._no_profiles(link)
            goal_name = self._names[link.name][1]
            link.bus.sync_write(goal_name, {link.ids[j]: int(first[i]) for j, i in enumerate(link.servos)})
        try:
            for link in self._links:
                self._torque_on(link)
        except BusError as exc:
            self._torque_off_all(self._links)
            raise StartupError(
                f"{puppet.name}: torque on failed; torque was turned off again:",
                [Finding("error", None, str(exc))],
            ) from None
        except BaseException:  # Ctrl-C with no handlers (the Python API), or a bug: none left on
            with contextlib.suppress(Exception):
                self._torque_off_all(self._links)
            raise
        for link in self._links:
            link.bus.retries = link.retries
        self._started = True

    def _pause(self, seconds: float) -> None:
        self.clock.sleep_until(self.clock.now() + seconds)

    def _torque_on(self, link: Link) -> None:
        """Torque on, acknowledged by every servo of ``link``; the ones that did not answer are
        asked again after each start-up pause (:data:`smhw.runtime.checks.PATIENCE`)."""
        pending = list(link.ids)
        for pause in (*PATIENCE, None):
            try:
                link.bus.torque_on(pending)
                return
            except TorqueError as exc:
                lost = sorted(
                    i for i, e in exc.failures.items() if isinstance(e, NoReplyError | CorruptReplyError)
                )
                if pause is None or len(lost) < len(exc.failures):  # a refusal: asking again cannot help
                    raise
                pending = lost
                self._pause(pause)

    def _thresholds(self, ctx: CheckContext, i: int) -> Thresholds:
        s = self.puppet.servos[i]
        wd = self.spec.watchdog

        def si(role: str) -> float | None:
            reg = s.model.role(role)
            if reg is None:
                return None
            value = ctx.read(s, reg.name)
            return value * reg.scale if reg.scale else float(value)

        t_lim = wd.max_temperature
        if t_lim is None:
            limit = si("temperature_limit")
            t_lim = None if limit is None else limit - TEMPERATURE_MARGIN
        v_lo = wd.min_voltage if wd.min_voltage is not None else si("min_voltage_limit")
        v_hi = wd.max_voltage if wd.max_voltage is not None else si("max_voltage_limit")
        return Thresholds(t_lim, v_lo, v_hi)

    def _read_present(self) -> F64:
        present = np.full(len(self.jmap), np.nan)
        missing: list[Finding] = []
        for link in self._links:
            name = self._names[link.name][0]
            got: GroupRead[int] = GroupRead()
            for _ in range(PRESENT_READ_TRIES):
                want = [sid for sid in link.ids if sid not in got]
                if not want:
                    break
                r = link.bus.sync_read(name, want)
                got.update(r)
            for j, i in enumerate(link.servos):
                if link.ids[j] in got:
                    present[i] = got[link.ids[j]]
                else:
                    s = self.puppet.servos[i]
                    missing.append(
                        Finding("error", s.name, f"{s.label}: could not read its present position")
                    )
        if missing:
            raise StartupError(
                f"{self.puppet.name}: present pose not readable; no torque was enabled:", missing
            )
        return present

    def _no_profiles(self, link: Link) -> None:
        """The runtime streams goals every cycle: the servos' own speed/acceleration profiles go off."""
        for role in ("goal_velocity", "acceleration"):
            reg = self.puppet.servos[link.servos[0]].model.role(role)
            if reg is not None and reg.area == "RAM":
                link.bus.sync_write(reg.name, dict.fromkeys(link.ids, 0))

    # ---- the run -----------------------------------------------------------------------------

    def run(
        self,
        targets: Iterable[Target],
        *,
        duration: float | None = None,
        record: str | Path | None = None,
        progress: Callable[[Session, float, float], None] | None = None,
        hooks: Sequence[CycleHook] = (),
    ) -> None:
        """Ramp in, play ``targets`` (any iterable, taken once) for ``duration`` s (default:
        :func:`default_duration`, as generate), stop per policy. Once per Session, after
        :meth:`start`; whatever goes wrong from here on ends torque-safe."""
        if self._closed:
            raise SessionError(f"this Session is closed; {ONE_SHOW}")
        if self._ran:
            raise SessionError(f"this Session has run its show already; {ONE_SHOW}")
        if not self._started:
            raise SessionError("start() the Session first: it checks the servos and turns torque on")
        self._ran = True
        pacer: GcPacer | None = None
        scheduling: RealtimeScheduling | None = None
        try:
            pacer = GcPacer(self.clock.realtime)
            scheduling = RealtimeScheduling(0 if self._virtual else self.priority)
            check_duration(duration, self.clock)  # torque is on: a refusal must end torque-safe too
            self._prepare(list(targets), duration, record, hooks)
            pacer.begin()
            scheduling.begin([threading.get_native_id(), *self.lockstep.thread_ids()])
            if scheduling.refused:
                self.priority_refused = scheduling.refused
                log.warning("%s; the show runs with the normal scheduler", scheduling.refused)
            elif scheduling.active:
                self.priority_used = scheduling.priority
            while self.phase != "done":
                k = self.ticker.wait()
                self.cycle(k)
                if progress is not None:
                    progress(self, self._t(k), self.duration)
                if pacer.enabled:  # real time only: no clock reading for nothing on a virtual clock
                    pacer.idle(self.slack())
            if self.reason == "finished" and not self.hooks:  # (hooks may add targets of their own)
                warn_unreached(self.controller, self._targets, self._target_ids, self.duration)
        except BaseException as exc:
            self.reason = "error"
            if isinstance(exc, SmhwError):  # a message the caller reports (smhw play: "error: ...")
                log.debug("%s; ending torque-safe", exc, exc_info=True)
            else:
                log.exception("runtime error; ending torque-safe")
            with contextlib.suppress(BaseException):
                self._safe_end()
            raise
        finally:
            if scheduling is not None:
                scheduling.end()
            if pacer is not None:
                pacer.end()
            self.ticker.finish()
            if self.watchdog is not None:
                self.watchdog.log_new()  # failures of the last cycle's write or the ending
            if self.recorder is not None:
                self.recorder.close()

    def _prepare(
        self,
        targets: Sequence[Target],
        duration: float | None,
        record: str | Path | None,
        hooks: Sequence[CycleHook],
    ) -> None:
        """Targets into the model, the recording opened, the ramp in planned."""
        warm_up(self.body, targets)
        self.limiter.warm_up()
        ctl = self.controller
        self._targets = targets
        self._target_ids = ctl.add(targets)
        self.duration = default_duration(targets, body=self.body) if duration is None else float(duration)
        self.hooks = list(hooks)
        extra = hook_columns(self.body, self.hooks)
        self.recorder = None
        if record is not None:  # a virtual joint's measured cells stay empty: no servo drives it
            check_output(record)
            refuse_recording_over(record, recording_inputs(self.puppet), key=argument("record"))
            self.recorder = RuntimeRecorder(record, self.body, extra, driven=self.jmap.driven)
        s_present = self.jmap.angles(self.limiter.last.astype(float))
        q_present = self._clip(
            self.jmap.joints_from_servos(self._rest, s_present, np.ones(len(self.jmap), bool))
        )
        s_start = self.jmap.servo_angles(ctl.y)
        self.ramp_in = ramp_duration(
            float(np.max(np.abs(s_start - s_present), initial=0.0)), self.spec.ramp_speed, self.spec.ramp_time
        )
        n_in = math.ceil(self.ramp_in / self.dt - 1e-9)
        self._show_k0 = n_in
        self._ramp = Ramp(self._t(0), n_in * self.dt, s_present, s_start, q_present, ctl.y.copy())
        self.phase = "ramp-in" if n_in > 0 else "show"

    def _t(self, k: int) -> float:
        return (k - self._show_k0) * self.dt

    def cycle(self, k: int) -> None:
        """One cycle: read, watchdog, command for the phase, limit, write, record."""
        t = self._t(k)
        wd = self.watchdog
        assert wd is not None
        wd.at(t, k)
        slot = self._slow_due(k)
        if slot is not None:
            for link in self._links:
                if slot >= len(self._slow[link.name]):
                    continue
                if self._fold[link.name][slot] is not None:
                    self._fold_now[link.name] = slot  # read with the positions: always fits
                else:
                    self._slow_queue[link.name].add(slot, k)
        reads = self.lockstep.run(lambda link: self._read(link, k))
        read_end = self.clock.now()
        self._take_reads(reads, k)
        wd.log_new()
        self._measured = self.jmap.angles(self.ticks)
        self._react()
        if self.phase == "ramp-in" and t >= -1e-9:
            self.phase = "show"
        if self.phase == "show" and t > self.duration + 1e-9:
            self._begin_stop(k, self.spec.stop)
        if self.phase == "done":  # nothing more is commanded: the row says what was read
            if self._last is not None:
                row, q_cmd = self._last
                row = row.copy()
                row[0] = t
                self._record(row, q_cmd, [])
            return
        hook_values: list[float] = []
        if self.phase == "show":
            self.show_time = t
            self._show_started = True
            hook_values = self._show_step(t)
            angles = self.jmap.servo_angles(self.controller.y)
            row = self.controller.record_row()
            q_cmd = self.controller.y
        else:
            assert self._ramp is not None
            angles = self._ramp.servo_angles(t)
            q_cmd = self._ramp.pose(t)
            row = self._pose_row(t, q_cmd)
            if self.phase == "ramp-out" and self._ramp.done(t):
                self.phase = "done"
        elapsed = self.ticker.last_period if math.isfinite(self.ticker.last_period) else self.dt
        self._track(self.phase == "show")
        active = self.active if self._some_failed else None  # None: every servo, in short
        goals = self.limiter(self.jmap.ticks(angles), max(elapsed, self.dt), active)
        self._prev_goal_angles = self.jmap.angles(goals)
        goal_list = goals.tolist()
        writes = self.lockstep.run(lambda link: self._write(link, goal_list))
        for link, out in zip(self._links, writes, strict=True):
            if out.error is not None:
                self._bus_failed(link, out.error, "write")
        self._last = (row, q_cmd.copy())
        self._record(row, q_cmd, hook_values)
        self._rest_of_cycle.add(self.clock.now() - read_end)
        if self.phase == "done":
            self._finish()

    def _record(self, row: F64, q_cmd: F64, hook_values: list[float]) -> None:
        if self.recorder is None or self.recording_error is not None:
            return
        measured = self.jmap.joints_from_servos(q_cmd, self._measured, self.fresh)
        measured = np.where(self._joint_fresh(), measured, np.nan)
        if not hook_values and self.hooks:
            hook_values = [math.nan] * sum(len(h.columns) for h in self.hooks)
        try:
            self.recorder.write_cycle(row, measured, self.ticker.last_period, hook_values)
        except RecordingError as exc:
            # A show the user asked to record stops rather than go on unrecorded, but by the
            # stop policy (a ramp to rest), not by dropping torque mid-move.
            self.recording_error = str(exc)
            log.error("%s; stopping the show", exc)
            self.request_stop("recording")

    # ---- the phases ---------------------------------------------------------------------------

    def _show_step(self, t: float) -> list[float]:
        ctl = self.controller
        observed = self._observed
        q_meas: F64 | None = None
        if observed or self.hooks:
            usable = self.active & (self.age < self.spec.watchdog.missed_cycles)
            q_meas = self.jmap.joints_from_servos(ctl.y, self._measured, usable)
        for c in observed:
            assert q_meas is not None
            ctl.observe(c.name, q_meas[ctl.slice(c.name)])
        values: list[float] = []
        if self.hooks:
            assert q_meas is not None
            shown = np.where(self._joint_fresh(), q_meas, np.nan)
            info = CycleInfo(t, self.ticker.k, ctl, shown, self)
            for h in self.hooks:
                values += _hook_values(h, h(info))
        ctl.advance(max(t, ctl.t))
        return values

    def _begin_stop(self, k: int, policy: Policy) -> None:
        self.policy = policy
        if policy == "off" or self._off_now:
            self.policy = "off"
            self._finish()
            return
        if policy == "hold":
            self._finish()
            return
        s_from = self.jmap.angles(self.limiter.last.astype(float))
        t = self._t(k)
        if self.phase == "show" or self._ramp is None:
            q_from = self.controller.y.copy()
        else:
            q_from = self._ramp.pose(t)
        s_rest = self.jmap.servo_angles(self._rest)
        moving = self.active
        distance = float(np.max(np.abs(s_rest - s_from)[moving], initial=0.0))
        length = ramp_duration(distance, self.spec.ramp_speed, self.spec.ramp_time)
        self._ramp = Ramp(t, length, s_from, s_rest, q_from, self._rest.copy())
        self.phase = "ramp-out"

    def _react(self) -> None:
        """Act on stop requests and failures before this cycle's command."""
        k = self.ticker.k
        if self._off_now:
            if self._stop_request is not None and self.phase in ("ramp-in", "show"):
                self.reason = self._stop_request  # two Ctrl-Cs before this cycle: still an interruption
            self.policy = "off"
            self._finish()
            return
        if self._stop_request is not None and self.phase in ("ramp-in", "show"):
            self.reason = self._stop_request
            policy = self.spec.fault if self.reason == "fault" else self.spec.stop
            self._begin_stop(k, policy)
        elif self.phase == "ramp-out" and not self.active.any():
            self._ramp_cut = True  # every servo failed: nothing left to ramp
            self._finish()
        elif self.phase == "ramp-out" and self._interrupted_in == "ramp-out" and not self._said_going_on:
            self._said_going_on = True  # said from the loop, not from the signal handler
            if not self._hung_up:  # (nobody would read it)
                log.warning("already going to rest; Ctrl-C again to turn torque off at once")

    def _finish(self) -> None:
        """The end: torque off (rest, off) or left holding (hold); ports closed by close()."""
        self.phase = "done"
        if self.policy == "hold":
            for link in self._links:
                off = self._disable.pop(link.name, None)
                if off:
                    with contextlib.suppress(BusError):
                        link.bus.torque_off(off)
            self._torque_left = [self.puppet.servos[i].name for i in np.flatnonzero(self.active)]
            return
        self._torque_off_all(self._links)

    def _safe_end(self) -> None:
        """After an unexpected error: torque off everything."""
        self.policy = "off"
        self.phase = "done"
        self._torque_off_all(self._links)

    def release(self) -> list[str]:
        """Torque off on every bus, with no show (``smhw release``: a puppet left holding by
        ``stop = "hold"``); returns the servos that did not acknowledge it.

        Each mapped servo is pinged first: the bus acknowledges torque-off per servo only for the
        servos it has identified (a show's start-up does that), the broadcast reaches the rest."""
        silent: list[str] = []
        for link in self._links:
            for s in self.puppet.on_bus(link.name):
                try:
                    link.bus.ping(s.id)
                except BusError:
                    silent.append(s.name)
        self._torque_off_all(self._links)
        return [s.name for s in self.puppet.servos if s.name in {*silent, *self._torque_left}]

    def _torque_off_all(self, links: Sequence[Link]) -> None:
        """Torque off on every bus (broadcast, then each servo acknowledged); keep trying the servos
        that do not answer for a short while (they may be rebooting), then report them."""
        # buses whose port already failed go last: a wedged one can take a second per write
        order = sorted(links, key=lambda link: link.name in self._ports_failed)
        pending = {link.name: list(link.ids) for link in order}
        by_name = {link.name: link for link in links}
        deadline = self.clock.now() + TORQUE_OFF_PATIENCE
        first = True
        complained: set[str] = set()
        while True:
            for name in list(pending):
                link = by_name[name]
                try:
                    if first:
                        link.bus.torque_off()  # broadcast first: servos the bus never identified go limp too
                    else:
                        link.bus.torque_off(pending[name])
                    del pending[name]
                except BusError as exc:
                    if isinstance(exc, PortError):
                        self._ports_failed.add(name)
                    failures = getattr(exc, "failures", None)
                    pending[name] = sorted(failures) if failures else pending[name]
                except Exception as exc:  # one broken bus must not keep torque on elsewhere
                    if name not in complained:
                        complained.add(name)
                        log.error("bus %r: torque off failed: %s", name, exc)
            first = False
            if not pending or self.clock.now() >= deadline:
                break
            self.clock.sleep_until(self.clock.now() + 0.05)
        self._torque_left = [
            s.name for name, ids in pending.items() for s in self.puppet.on_bus(name) if s.id in ids
        ]
        for name, ids in pending.items():  # a bus that is gone is one line, as its fault is
            left = [s for s in self.puppet.on_bus(name) if s.id in ids]
            if len(left) == 1:
                log.error("torque off not acknowledged by servo %s", left[0].label)
            elif left:
                names = ", ".join(s.name for s in left)
                log.error("torque off not acknowledged by %d servos on bus %r (%s)", len(left), name, names)

    # ---- bus I/O (runs on each link's thread) ---------------------------------------------

    def _slow_due(self, k: int) -> int | None:
        """The cycle's place in the slow-register schedule (None: no slow read this cycle)."""
        return self._due[k % len(self._due)]

    def _read(self, link: Link, k: int) -> _Read:
        """Present positions (and alarms), then a waiting slow read if this cycle has time for it."""
        out = _Read()
        ids = self._live[link.name].ids
        off = self._disable.pop(link.name, None)
        if off:
            with contextlib.suppress(BusError):
                link.bus.torque_off(off)
        fold = self._fold_now.pop(link.name, None)
        if not ids:
            return out
        position = self._names[link.name][0]
        r: GroupRead[int] | GroupRead[dict[str, int]]
        if fold is None:
            r = link.bus.sync_read(position, ids)
            out.positions = r
        else:  # the slot's servos read the run from Present Position through their slow registers
            names, chunk = self._slow[link.name][fold]
            run = self._fold[link.name][fold]
            assert run is not None
            r = link.bus.group_read({sid: run if sid in chunk else position for sid in ids})
            out.positions = {sid: v[position] for sid, v in r.items()}
            out.slow = _Slow({n: {sid: r[sid][n] for sid in chunk if sid in r} for n in names})
        if r.failures:
            out.failed = {sid: str(err) for sid, err in r.failures.items()}
        for sid in r.alerts:
            with contextlib.suppress(BusError):
                out.alarms[sid] = link.bus.hardware_errors(sid)
        queue = self._slow_queue[link.name]
        if queue.due:
            # a simulated bus's own time: on the virtual clock the buses of a phase run in turn
            own = link.sim.clock if self._virtual and link.sim is not None else self.clock
            began = own.now()
            spare = self.ticker.deadline(k + 1) - began - self._rest_of_cycle.expected()
            left = spare - SLOW_GUARD * self.dt
            slot = queue.next(k, left)
            if slot is not None:
                if out.slow is None:  # else a folded slot's values are in it already: add to them
                    out.slow = _Slow()
                read = True
                try:
                    # only servos that answered just now: a silent one would cost timeouts
                    read = self._read_slow(link, slot, [sid for sid in ids if sid in r], out.slow.values)
                except Exception as exc:  # reported like a failed read; the positions are good
                    out.slow.error = exc
                if read:
                    queue.cost.add(own.now() - began)
        return out

    def _read_slow(self, link: Link, slot: int, answered: list[int], into: dict[str, dict[int, int]]) -> bool:
        """The slot's registers of those of its servos that ``answered``; False if none did."""
        names, chunk = self._slow[link.name][slot]
        good = [sid for sid in answered if sid in chunk]
        if not good:
            return False
        if len(names) > 1:
            for sid, values in link.bus.sync_read(names, good).items():
                for name, v in values.items():
                    into.setdefault(name, {})[sid] = v
        else:
            into[names[0]] = dict(link.bus.sync_read(names[0], good))
        return True

    def _write(self, link: Link, goals: list[int]) -> None:
        values = {sid: goals[i] for i, sid in self._live[link.name].pairs}
        if values:
            link.bus.sync_write(self._names[link.name][1], values)

    def _take_reads(self, reads: Sequence[Outcome[_Read]], k: int) -> None:
        self._all_fresh = not self._some_failed and all(
            out.value is not None and not out.value.alarms and len(out.value.positions) == len(link.ids)
            for link, out in zip(self._links, reads, strict=True)
        )
        if self._all_fresh:
            self._take_all(reads, k)
            return
        wd = self.watchdog
        assert wd is not None
        self.fresh[:] = False
        self.age += k - self._k_read  # cycles skipped by an overrun count as time without news
        self._k_read = k
        whole: list[NDArray[np.intp]] = []
        """Buses whose every servo still in the show answered without an alarm: filed at once."""
        ticks: list[int] = []
        for link, out in zip(self._links, reads, strict=True):
            value = out.value
            if out.error is not None:
                self._bus_failed(link, out.error, "read")
                continue
            assert value is not None
            live = self._live[link.name]
            if not value.alarms and len(value.positions) == len(live.ids):
                whole.append(live.index)
                ticks += [value.positions[sid] for sid in live.ids]
                for i, _ in live.pairs:
                    wd.last_ok[i] = k
            else:
                self._take_positions(link, value, k)
            if value.slow is not None:
                self._take_slow(link, value.slow)
        if whole:
            index = whole[0] if len(whole) == 1 else np.concatenate(whole)
            self.ticks[index] = ticks
            self.fresh[index] = True
            self.age[index] = 0

    def _take_all(self, reads: Sequence[Outcome[_Read]], k: int) -> None:
        """The usual cycle, in short: no servo has failed, and every one answered without an alarm."""
        wd = self.watchdog
        assert wd is not None
        ticks: list[int] = []
        for link, out in zip(self._links, reads, strict=True):
            assert out.value is not None
            ticks += map(out.value.positions.__getitem__, link.ids)
        self.ticks[self._link_order] = ticks
        self.fresh.fill(True)
        self.age.fill(0)
        self._k_read = k
        wd.last_ok[:] = [k] * len(wd.last_ok)
        for link, out in zip(self._links, reads, strict=True):
            assert out.value is not None
            if out.value.slow is not None:
                self._take_slow(link, out.value.slow)

    def _take_positions(self, link: Link, value: _Read, k: int) -> None:
        """Servo by servo: some did not answer, or flagged an alarm."""
        wd = self.watchdog
        assert wd is not None
        for j, i in enumerate(link.servos):
            if not self.active[i]:
                continue
            sid = link.ids[j]
            got = value.positions.get(sid)
            if got is not None:
                self.ticks[i] = got
                self.fresh[i] = True
                self.age[i] = 0
                wd.last_ok[i] = k
            else:
                self.missed_reads[i] += 1
                self._failed(i, wd.position(i, False, value.failed.get(sid, "")))
            if value.alarms and sid in value.alarms:
                self._failed(i, wd.alarms(i, value.alarms[sid]))

    def _take_slow(self, link: Link, out: _Slow) -> None:
        if out.error is not None:
            self._bus_failed(link, out.error, "slow read")
        slow = out.values
        if not slow:
            return
        wd = self.watchdog
        assert wd is not None
        judges = {"temperature": wd.temperature, "voltage": wd.voltage}
        active = self.active
        for c in self._slow_checks[link.name]:
            i, sid = c.i, c.id
            if not active[i]:
                continue
            for check, name, scale in c.power:
                values = slow.get(name)
                if values is not None and sid in values:
                    raw = values[sid]
                    event = judges[check](i, raw * scale if scale else float(raw))
                    if event is not None:  # (the usual answer, in short: no call)
                        self._failed(i, event)
            if c.torque is not None:
                values = slow.get(c.torque)
                if values is not None and sid in values and not values[sid]:
                    self._failed(i, wd.torque(i, False))

    def _bus_failed(self, link: Link, error: BaseException, what: str) -> None:
        wd = self.watchdog
        assert wd is not None
        if isinstance(error, PortError):
            self._ports_failed.add(link.name)
            for i in link.servos:
                self._failed(i, wd.bus_error(i, f"the port failed during a {what}: {error}"))
            return
        log.warning("bus %r: %s failed: %s", link.name, what, error)
        if what == "read":
            for i in link.servos:
                if self.active[i]:
                    self.missed_reads[i] += 1
                    self._failed(i, wd.position(i, False, str(error)))

    def _failed(self, i: int, event: FaultEvent | None) -> None:
        if event is None:
            return
        self.active[i] = False
        self._some_failed = True
        for link in self._links:
            if i in link.servos:
                self._live[link.name] = self._live_on(link)
        s = self.puppet.servos[i]
        self._disable.setdefault(s.bus, []).append(s.id)
        if self.spec.watchdog.on_fault == "stop":
            self.request_stop("fault")

    # ---- bookkeeping ------------------------------------------------------------------------

    def _track(self, in_show: bool) -> None:
        if not in_show or self._prev_goal_angles is None:
            return
        err = np.abs(self._measured - self._prev_goal_angles)
        if not self._all_fresh or self._some_failed:  # one may have failed in this cycle's slow read
            read = self.fresh & self.active if self._some_failed else self.fresh
            err = np.where(read, err, 0.0)
        np.maximum(self.worst, err, out=self.worst)

    def _joint_fresh(self) -> BOOL:
        """Driven joints whose servo was read this cycle."""
        if self._all_fresh:
            return self.jmap.driven
        if self._joint_servo is not None:
            one: BOOL = self.jmap.driven & self.fresh[self._joint_servo]
            return one
        out: BOOL = self.jmap.driven & (self._drives @ self.fresh.astype(float) > 0)
        return out

    def _clip(self, q: F64) -> F64:
        lo = np.concatenate([c.lower for c in self.body.chains])
        hi = np.concatenate([c.upper for c in self.body.chains])
        out: F64 = np.clip(q, lo, hi)
        return out

    def _pose_row(self, t: float, q: F64) -> F64:
        """A model row for a ramp's joint pose: a scratch controller's output set to it (its compiled
        forward kinematics gives the end points)."""
        self._poser.y[:] = q
        row = self._poser.record_row()
        row[0] = t
        return row

    def result(self, wall: float) -> PlayResult:
        """The run's summary (after :meth:`run`, or a failed one); ``wall``: the s it took, as the
        caller measured it (:func:`play` from before the buses opened to after they closed)."""
        wd = self.watchdog
        events = tuple(wd.events) if wd is not None else ()
        by_servo = {e.servo: e for e in events}
        health = {link.name: link.bus.health() for link in self._links}
        comms = [health.get(s.bus, {}).get(s.id, ServoHealth(s.id)) for s in self.puppet.servos]
        reports = tuple(
            ServoReport(
                s.name,
                s.label,
                tuple(f"{c}.{j}" for c, j, _ in s.joints),
                s.bus,
                s.id,
                float(self.worst[i]),
                int(self.limiter.counts.range[i]),
                int(self.limiter.counts.velocity[i]),
                int(self.missed_reads[i]),
                by_servo.get(s.name),
                comms[i].retries,
                comms[i].timeouts,
                comms[i].crc_errors,
            )
            for i, s in enumerate(self.puppet.servos)
        )
        return PlayResult(
            puppet=self.puppet.name,
            reason=self.reason,
            policy=self.policy,
            show_time=self.show_time,
            show_started=self._show_started,
            interrupted_in=self._interrupted_in,
            duration=self.duration,
            ramp_in=self.ramp_in,
            timing=self.ticker.summary(),
            servos=reports,
            faults=events,
            findings=tuple(self.findings),
            torque_on_at_end=tuple(self._torque_left),
            wall=wall,
            recording=self.recorder.path if self.recorder is not None else None,
            rows=self.recorder.rows if self.recorder is not None else 0,
            slow_postponed=sum(q.postponed for q in self._slow_queue.values()),
            recording_error=self.recording_error,
            virtual=self._virtual,
            ramp_cut=self._ramp_cut,
            priority=self.priority_used,
            priority_refused=self.priority_refused,
            exchanges_retried=sum(link.bus.bus_health().retried for link in self._links),
        )

    def let_go_if_asked(self, grace: float = 0.0) -> None:
        """After a show that ended holding: a second Ctrl-C (already received, or within ``grace``
        s of real time when the first one ended it) turns torque off at once, as during the show."""
        if self.phase != "done" or self.policy != "hold" or self._closed:
            return
        if not self._off_now and self._interrupted and not self._hung_up:
            end = time.monotonic() + grace
            while not self._off_now and time.monotonic() < end:
                time.sleep(0.01)
        if self._off_now:
            self.policy = "off"
            self._torque_off_all(self._links)

    def close(self) -> None:
        """Close the ports. Torque is left as the show's end set it (its policy); a Session
        started whose show did not end (never run, or an error) turns torque off first."""
        if self._closed:
            return
        self._closed = True
        if self._started and self.phase != "done":
            with contextlib.suppress(Exception):
                self._safe_end()
        self.lockstep.close()
        for link in self._links:
            with contextlib.suppress(Exception):
                link.close()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def links(self) -> list[Link]:
        return list(self._links)


def recording_inputs(puppet: Puppet) -> dict[str, Path]:
    """The files a show on ``puppet`` reads that its recording must not replace: the puppet config,
    every body config it is built on (``base = ...``), the calibration file."""
    inputs = body_inputs(puppet.body, "the puppet config")
    if puppet.path not in inputs.values():
        inputs.setdefault("the puppet config", puppet.path)
    if puppet.calibration_source not in ("config", "default"):
        inputs["the calibration"] = Path(puppet.calibration_source)
    return inputs


def hook_columns(body: Body, hooks: Sequence[CycleHook]) -> list[str]:
    """The recording columns the cycle hooks add, checked before the show: each hook has
    ``columns``, a sequence of names (not one string), none taken by the recording or another hook."""
    taken = set(runtime_columns(body))
    out: list[str] = []
    for h in hooks:
        if not callable(h):
            raise SmhwError(f"cycle hook {h!r} is not callable: a hook is called with a CycleInfo each cycle")
        columns = getattr(h, "columns", None)
        if columns is None:
            raise SmhwError(
                f"cycle hook {h!r} has no 'columns': give it columns = () (no recording columns) or the "
                "names of the values it returns"
            )
        if isinstance(columns, str | bytes) or not all(isinstance(c, str) for c in columns):
            raise SmhwError(
                f"cycle hook {h!r}: columns must be a sequence of column names (a tuple of str), "
                f"not {columns!r}"
            )
        for c in columns:
            if c in taken:
                raise SmhwError(
                    f"cycle hook {h!r}: column {c!r} is taken already "
                    + ("by another hook" if c in out else "by the recording")
                    + "; give it another name"
                )
            taken.add(c)
            out.append(c)
    return out


def _hook_values(hook: CycleHook, values: object) -> list[float]:
    """What a hook returned, as its columns' numbers (an SmhwError naming the hook otherwise)."""
    n = len(hook.columns)
    if values is None or isinstance(values, str | bytes):
        raise SmhwError(f"cycle hook {hook!r} returned {values!r}; it must return {_hook_wants(hook)}")
    try:
        out = [float(v) for v in values]  # type: ignore[attr-defined]
    except (TypeError, ValueError) as exc:
        raise SmhwError(
            f"cycle hook {hook!r} returned {values!r} ({exc}); it must return {_hook_wants(hook)}"
        ) from None
    if len(out) != n:
        raise SmhwError(f"cycle hook {hook!r} returned {len(out)} values; it must return {_hook_wants(hook)}")
    return out


def _hook_wants(hook: CycleHook) -> str:
    """What a hook must return, for its error messages (built only then: hooks run every cycle)."""
    n = len(hook.columns)
    return f"one number per column ({n}: {', '.join(hook.columns)})" if n else "() (it has no columns)"


def _due_table(every: int, slots: int) -> list[int | None]:
    """:func:`due_slot` of each cycle over one repeat of the schedule (cycle k: entry k % length)."""
    length = slots if 0 < every < slots else max(1, every)
    return [due_slot(k, every, slots) for k in range(length)]


def warm_up(body: Body, targets: Sequence[Target]) -> None:
    """Run the model once on a scratch controller: its kernels compile on first use (numba), which
    can take seconds, and that must not happen inside the fixed-rate loop."""
    scratch = Controller(body)
    scratch.add(targets)
    for c in body.chains:
        scratch.observe(c.name, scratch.angles(c.name))
    scratch.advance(0.01)
    scratch.record_row()


def check_pace(pace: float) -> None:
    """``pace``: 0 (as fast as the simulation goes) or > 0 (1: real time)."""
    try:
        ok = math.isfinite(pace) and pace >= 0
    except TypeError:
        ok = False
    if not ok:
        raise ConfigError(
            f"must be 0 (as fast as it goes) or a positive speed-up (1: real time), not {pace!r}", key="pace"
        )


def check_duration(duration: float | None, clock: Clock | None = None) -> None:
    """A show length is at least 0 s, or infinite (until stopped) where waiting takes real time
    (checked when ``clock`` is given)."""
    if duration is None:
        return
    d = float(duration)
    if math.isnan(d) or d < 0:
        raise ConfigError(
            f"the show length must be at least 0 s (inf: until stopped), not {duration}",
            key=argument("duration"),
        )
    if math.isinf(d) and clock is not None and not clock.realtime:
        raise ConfigError(
            "an endless show on the virtual clock never ends (it runs as fast as it can): give a "
            f"length, or {'--realtime' if on_command_line() else 'pace=1 (real time)'}",
            key=argument("duration"),
        )


def interrupt_handlers(session: Session) -> stop_signals.handling[stop_signals.Handler]:
    """SIGINT and SIGTERM stop the show per policy, a second one turns torque off at once; SIGHUP
    stops it per policy too.

    SIGHUP is the terminal going away (a closed window, a dropped SSH session): by default it
    kills the process on the spot, leaving every servo holding its last goal with torque on. A
    process started with ``nohup`` ignores it, and keeps ignoring it here. SIGINT and SIGTERM are
    taken even if ignored: a show always stops on them."""

    def handler(signum: int, frame: FrameType | None) -> None:
        if signum == stop_signals.HANG_UP:
            session.hang_up()
        else:
            session.interrupt()

    return stop_signals.handling(handler, even_if_ignored=(signal.SIGINT, signal.SIGTERM))


def play(
    puppet: Puppet,
    targets: Iterable[Target],
    buses: Mapping[str, BusTarget],
    *,
    duration: float | None = None,
    record: str | Path | None = None,
    rate: float | None = None,
    checks: Sequence[Check] | None = None,
    pace: float = 0.0,
    progress: Callable[[Session, float, float], None] | None = None,
    hooks: Sequence[CycleHook] = (),
    handle_signals: bool = True,
    clock: Clock | None = None,
    priority: int | None = None,
) -> PlayResult:
    """Run a show on a puppet from start to a torque-safe end; returns its summary.

    ``buses`` maps each bus name of the puppet to a URL, an open bus, or a simulated bus
    (:func:`smhw.runtime.buses.simulated_buses`). Start-up problems raise :class:`StartupError`
    before any torque is enabled; faults during the show are handled by the watchdog's policy and
    reported in the result, never raised.
    """
    wall0 = time.perf_counter()
    targets = list(targets)  # an iterator is taken once: the checks below would use it up
    Controller(puppet.body).add(targets)  # bad targets fail before any bus is opened
    check_duration(duration)  # a bad length too; an endless one needs the clock, below
    if record is not None:
        check_output(record)
        refuse_recording_over(record, recording_inputs(puppet), key=argument("record"))
    hooks = list(hooks)
    hook_columns(puppet.body, hooks)  # hook mistakes before torque, too
    by_default = duration is None
    length = default_duration(targets, body=puppet.body) if duration is None else duration  # worked out once
    session = Session(puppet, buses, rate=rate, checks=checks, clock=clock, pace=pace, priority=priority)
    try:
        check_duration(length, session.clock)  # before any torque
        if by_default and not session.clock.realtime:  # flat out, a target at t = 1e9 runs for hours
            rows = session.rate
            check_default_length(length, rows, rows, len(session.controller.record_row()))
        with interrupt_handlers(session) if handle_signals else contextlib.nullcontext():
            try:
                stop_signals.raise_if_swallowed()  # a stop during start-up that Python dropped: no show
                session.start()
                session.run(targets, duration=length, record=record, progress=progress, hooks=hooks)
                session.let_go_if_asked(HOLD_GRACE_S if handle_signals and session.clock.realtime else 0.0)
            finally:
                session.close()  # under the handlers: a Ctrl-C while the ports close is still ours
    finally:
        session.close()
    return session.result(time.perf_counter() - wall0)
