"""The executor: runs a compiled program's machines once per control cycle against a controller.

Each cycle (:meth:`Executor.step`), with the cycle's time, the controller and the events the world
raised: every running machine takes the first transition whose guard holds, runs the actions of the
state it enters (targets go to the controller at once), and so on until nothing changes; states
that wait are only left from the next cycle. An event (from the world or an ``emit``) is seen by
the states that were waiting before the cycle it happened in, whatever the order the machines run
in; one emitted while no machine waits for it is lost, and logged as a warning
(:attr:`Executor.lost`). Every transition is logged (logger ``smhw.motor``) and kept in
:attr:`Executor.transitions`; :meth:`Executor.values` gives each machine's current state for the
recording.

The runtime calls it through :class:`smhw.motor.walk.ProgramHook`; offline runs call :meth:`step`
themselves (:func:`smhw.motor.walk.walk`).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from smhw.model.controller import Controller, ModelError
from smhw.model.layout import ANGLES, ORIENTATION, POSITION
from smhw.model.targets import Target
from smhw.motor.errors import ProgramRunError
from smhw.motor.events import Event
from smhw.motor.fsm import (
    CompiledProgram,
    EmitSignal,
    Fork,
    Fsm,
    Guard,
    HoldTarget,
    IncCounter,
    SendTarget,
    SetCounter,
)

log = logging.getLogger("smhw.motor")

MAX_TRANSITIONS_PER_CYCLE = 10_000
"""A program that takes more transitions than this within one cycle is stuck in a loop."""
MIN_TARGET_GAP = 1e-3
"""s: a chain's targets must come in time order; a target due sooner than the previous one is moved
just after it (the model cannot take back a target it already has)."""
INACTIVE = -1
"""Recorded state of a region that is not running."""
KEPT = 10_000
"""The latest transitions and targets sent an :class:`Executor` keeps in memory (the walk makes
about 15 transitions and 5 targets a footfall): all are counted, and every transition goes to
``on_transition`` (``smhw walk``'s transitions file), so a long run's memory stays bounded."""


@dataclass(frozen=True)
class TransitionRecord:
    t: float
    machine: str
    source: int
    target: int
    cause: str
    label: str
    """Label of the state entered."""


@dataclass(frozen=True)
class SentTarget:
    t: float
    """When it was sent."""
    machine: str
    target: Target
    id: int


@dataclass(frozen=True)
class LostSignal:
    """A user event emitted when no machine was waiting for it."""

    t: float
    machine: str
    name: str
    where: str


@dataclass
class _Instance:
    index: int
    fsm: Fsm
    state: int = 0
    entered: float = 0.0
    entered_cycle: int = 0
    counters: list[int] = field(default_factory=list)
    target_id: int | None = None
    target_t: float = math.inf
    children: list[_Instance] = field(default_factory=list)
    done: bool = False
    stopped: bool = False
    """Stopped by its parent (a ``first:`` whose other branch ended): gone from the tree, but maybe
    still in the list a pass of :meth:`Executor.step` is going through, which must skip it."""


class Executor:
    """Runs the machines of ``program``; call :meth:`step` once per control cycle."""

    def __init__(
        self, program: CompiledProgram, on_transition: Callable[[TransitionRecord], None] | None = None
    ) -> None:
        self.program = program
        self.columns = [f"fsm.{m.name}" for m in program.machines]
        """Recording columns: the current state id of every machine (-1: region not running)."""
        self.transitions: deque[TransitionRecord] = deque(maxlen=KEPT)
        """The latest :data:`KEPT` transitions (all of them: ``on_transition``)."""
        self.transition_count = 0
        self.on_transition = on_transition
        """Called with every transition as it is taken."""
        self.sent: deque[SentTarget] = deque(maxlen=KEPT)
        """The latest :data:`KEPT` targets sent."""
        self.sent_count = 0
        self.cycle = 0
        self.started = False
        self._top: list[_Instance] = []
        self._events: list[tuple[int, int, Event]] = []
        """(seq, cycle, event) for the current and the previous cycle."""
        self._seq = 0
        self._latest: dict[str, int] = {}
        """chain -> id of the latest target this program sent it."""
        self._last_sent: dict[str, Target] = {}
        self.lost: list[LostSignal] = []
        """User events no machine was waiting for when they were emitted."""
        self._t = -math.inf
        """s: the time of the last cycle."""

    # ---- the cycle -----------------------------------------------------------------------------

    def step(self, t: float, controller: Controller, events: Sequence[Event] = ()) -> None:
        """One control cycle at time ``t`` (before the controller advances to ``t``); ``t`` is
        finite and never earlier than the previous cycle's (the program's timers count from it)."""
        if not math.isfinite(t) or (self.started and t < self._t):
            before = f" before the previous cycle's t = {self._t} s" if math.isfinite(t) else ""
            raise ProgramRunError(
                f"{self.program.name}: step at t = {t} s{before}: time must be finite and must not go back"
            )
        self._t = t
        self.cycle += 1
        self._events = [e for e in self._events if e[1] >= self.cycle - 1]
        for ev in events:
            self._post(ev)
        if not self.started:
            self.started = True
            for i in self.program.top:
                inst = self._new(i)
                self._top.append(inst)
                self._enter(inst, inst.fsm.initial, t, controller, "program start", initial=True)
        n = 0
        changed = True
        while changed:
            changed = False
            for inst in self._running():
                if inst.done or inst.stopped:
                    continue
                st = inst.fsm.states[inst.state]
                if st.waits and inst.entered_cycle == self.cycle:
                    continue
                for tr in st.transitions:
                    if self._holds(tr.guard, inst, t, controller):
                        self._leave(inst, t)
                        self._enter(inst, tr.to, t, controller, _cause(tr.guard, inst))
                        changed = True
                        n += 1
                        break
                if n > MAX_TRANSITIONS_PER_CYCLE:
                    raise ProgramRunError(
                        f"{self.program.name}: more than {MAX_TRANSITIONS_PER_CYCLE} transitions "
                        f"at t = {t:.3f} s "
                        f"(machine {inst.fsm.name}, {st.label} at {st.where}): the program does not wait"
                    )

    @property
    def done(self) -> bool:
        """Every top-level machine has reached its end."""
        return self.started and all(i.done for i in self._top)

    def values(self) -> list[float]:
        """The current state id of every machine, in :attr:`columns` order."""
        out = [float(INACTIVE)] * len(self.program.machines)
        for inst in self._running():
            out[inst.index] = float(inst.state)
        return out

    def state_of(self, machine: str) -> str | None:
        """Label of the state ``machine`` is in (None if it is not running)."""
        for inst in self._running():
            if inst.fsm.name == machine:
                return inst.fsm.states[inst.state].label
        return None

    def history(self, machine: str) -> list[TransitionRecord]:
        """``machine``'s transitions among the latest :data:`KEPT`."""
        return [r for r in self.transitions if r.machine == machine]

    # ---- internals -----------------------------------------------------------------------------

    def _post(self, ev: Event) -> None:
        self._seq += 1
        self._events.append((self._seq, self.cycle, ev))
        log.debug("t=%.3f event %s %s", ev.t, ev.text(), ev.detail)

    def _emit(self, inst: _Instance, name: str, t: float) -> None:
        """Raise a user event; one that no machine is waiting for is lost, and said so (a machine
        that starts waiting later, even in this cycle, does not see it)."""
        self._post(Event("signal", name, t))
        if not any(self._awaits(other, name) for other in self._running()):
            where = inst.fsm.states[inst.state].where
            self.lost.append(LostSignal(t, inst.fsm.name, name, where))
            log.warning(
                "t=%.3f %s: %s emitted '%s' but no machine was waiting for it: it is lost "
                "(an event is seen only by machines that were waiting before the cycle it happened in)",
                t,
                where,
                inst.fsm.name,
                name,
            )

    def _awaits(self, inst: _Instance, name: str) -> bool:
        """``inst`` is in a state, entered before this cycle, with a transition on the signal ``name``."""
        if inst.done or inst.entered_cycle >= self.cycle:
            return False
        st = inst.fsm.states[inst.state]
        return any(
            ref.kind == "signal" and ref.subject == name for tr in st.transitions for ref in tr.guard.events
        )

    def waiting(self, controller: Controller) -> list[str]:
        """What every running machine waits for, one line each (the report of a run that did not
        end: which reach is stuck, and how far its chain is from the target)."""
        out = []
        for inst in self._running():
            if inst.done or inst.children:
                continue
            st = inst.fsm.states[inst.state]
            guards = " or ".join(tr.guard.text() for tr in st.transitions) or "nothing"
            line = (
                f"{inst.fsm.name}: {st.label} ({st.where}) since t = {inst.entered:.3f} s, "
                f"waiting for {guards}"
            )
            if inst.target_id is not None and any(tr.guard.kind == "reached" for tr in st.transitions):
                line += "; " + _distance(controller, inst.target_id)
            out.append(line)
        return out

    def _running(self) -> list[_Instance]:
        out: list[_Instance] = []
        stack = list(reversed(self._top))
        while stack:
            inst = stack.pop()
            out.append(inst)
            stack.extend(reversed(inst.children))
        return out

    def _new(self, index: int) -> _Instance:
        fsm = self.program.machines[index]
        return _Instance(index, fsm, counters=[0] * fsm.counters)

    def _holds(self, g: Guard, inst: _Instance, t: float, ctl: Controller) -> bool:
        kind = g.kind
        if kind == "always":
            return True
        if kind == "after":
            return t - inst.entered >= g.seconds - 1e-9
        if kind == "elapsed":
            return t >= inst.target_t - 1e-9
        if kind == "reached":
            return inst.target_id is not None and ctl.reached(inst.target_id)
        if kind == "count_below":
            return inst.counters[g.counter] < g.limit
        if kind == "joined":
            ends = [c.done for c in inst.children]
            return all(ends) if g.mode == "all" else any(ends)
        for ref in g.events:
            if ref.kind == "reached":
                ident = self._latest.get(str(ref.subject))
                if ident is not None and ctl.reached(ident):
                    return True
                continue
            for _, cycle, ev in self._events:
                if cycle > inst.entered_cycle and ev.matches(ref):
                    return True
        return False

    def _leave(self, inst: _Instance, t: float) -> None:
        for child in inst.children:
            self._stop(child, t)
        inst.children = []

    def _stop(self, inst: _Instance, t: float) -> None:
        for child in inst.children:
            self._stop(child, t)
        inst.children = []
        inst.stopped = True
        if not inst.done:
            self._record(t, inst, inst.state, INACTIVE, "stopped: another branch ended", "(stopped)")

    def _record(self, t: float, inst: _Instance, source: int, target: int, cause: str, label: str) -> None:
        rec = TransitionRecord(t, inst.fsm.name, source, target, cause, label)
        self.transitions.append(rec)
        self.transition_count += 1
        if self.on_transition is not None:
            self.on_transition(rec)
        log.info("t=%.3f %s: [%d] -> [%d] %s (%s)", t, inst.fsm.name, source, target, label, cause)

    def _enter(
        self, inst: _Instance, state: int, t: float, ctl: Controller, cause: str, *, initial: bool = False
    ) -> None:
        st = inst.fsm.states[state]
        self._record(t, inst, INACTIVE if initial else inst.state, state, cause, st.label)
        inst.state = state
        inst.entered = t
        inst.entered_cycle = self.cycle
        inst.target_id = None
        inst.target_t = math.inf
        for action in st.actions:
            if isinstance(action, SendTarget):
                self._send(inst, action, t, ctl)
            elif isinstance(action, HoldTarget):
                self._hold(inst, action, t, ctl)
            elif isinstance(action, EmitSignal):
                self._emit(inst, action.name, t)
            elif isinstance(action, SetCounter):
                inst.counters[action.counter] = 0
            elif isinstance(action, IncCounter):
                inst.counters[action.counter] += 1
            elif isinstance(action, Fork):
                for region in action.regions:
                    child = self._new(region)
                    inst.children.append(child)
                    self._enter(child, child.fsm.initial, t, ctl, f"started by {inst.fsm.name}", initial=True)
        if st.final:
            inst.done = True

    def _due(self, ctl: Controller, chain: str, kinds: Sequence[int], wanted: float) -> float:
        last = [ctl.tracks.last_time(chain, k) for k in kinds]
        prev = max((x for x in last if x is not None), default=-math.inf)
        return max(wanted, prev + MIN_TARGET_GAP)

    def _add(self, inst: _Instance, target: Target, t: float, ctl: Controller) -> None:
        st = inst.fsm.states[inst.state]
        try:
            ident = ctl.add(target)[0]
        except ModelError as exc:
            raise ProgramRunError(
                f"{st.where}: {inst.fsm.name}: {st.label}: the model refused the target: {exc}"
            ) from None
        inst.target_id = ident
        inst.target_t = target.t
        self._latest[target.chain] = ident
        self._last_sent[target.chain] = target
        self.sent.append(SentTarget(t, inst.fsm.name, target, ident))
        self.sent_count += 1

    def _send(self, inst: _Instance, a: SendTarget, t: float, ctl: Controller) -> None:
        kinds = [
            k for k, v in ((POSITION, a.position), (ORIENTATION, a.orientation), (ANGLES, a.angles)) if v
        ]
        due = self._due(ctl, a.chain, kinds, t + a.within)
        target = Target(a.chain, due, a.position, a.orientation, a.angles, a.tau, a.K)
        self._add(inst, target, t, ctl)

    def _hold(self, inst: _Instance, a: HoldTarget, t: float, ctl: Controller) -> None:
        last = self._last_sent.get(a.chain)
        if last is None:
            angles = ctl.joint_angles(a.chain)
            target = Target(a.chain, t, angles=angles, hold=a.seconds)
        else:
            target = Target(
                a.chain, t, last.position, last.orientation, last.angles, last.tau, last.K, a.seconds
            )
        kinds = [
            k
            for k, v in (
                (POSITION, target.position),
                (ORIENTATION, target.orientation),
                (ANGLES, target.angles),
            )
            if v
        ]
        target = replace(target, t=self._due(ctl, a.chain, kinds, t))
        self._add(inst, target, t, ctl)


def _cause(g: Guard, inst: _Instance) -> str:
    """Why a transition was taken, with the live loop count (the guard's text is the static one)."""
    if g.kind == "count_below":
        return f"turn {inst.counters[g.counter] + 1} of {g.limit}"
    return g.text()


def _distance(ctl: Controller, target_id: int) -> str:
    """How far a chain's output is from a target, against the tolerances ``reached`` uses."""
    ci, target, _ = ctl.tracks.by_id[target_id]
    loop = ctl.body.chains[ci].loop
    pos, ori, ang = ctl.target_errors(target_id)
    radius = loop.tolerance if target.accuracy is None else 0.5 * target.accuracy
    parts = []
    if pos is not None:
        parts.append(f"{100 * pos:.1f} cm from its position (tolerance {100 * radius:.1f} cm)")
    for what, err in (("orientation", ori), ("joint angles", ang)):
        if err is not None:
            parts.append(
                f"{math.degrees(err):.1f} deg from its {what} "
                f"(tolerance {math.degrees(loop.angle_tolerance):.1f} deg)"
            )
    return "the chain is " + ", ".join(parts) if parts else "no error to measure"
