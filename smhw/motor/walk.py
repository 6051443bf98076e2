"""Running a motor program with its world: offline on the model, or on a puppet through the runtime.

:func:`run_program` is the offline loop (like ``smhw generate``): each control cycle the world is
updated from the model's output and raises its events, the executor reacts (sending targets), the
model advances, and a row is recorded. :class:`ProgramHook` is the same cycle for the runtime
(:class:`smhw.runtime.session.CycleHook`): the runtime calls it once per bus cycle before the model
steps. Both record the model's columns plus each machine's state (``fsm.<machine>``) and the world
(``world.x``, ``world.z``, ``world.<foot>.x|z|contact``).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from smhw import stop_signals
from smhw.bundled import resolve_config
from smhw.bundled import root as bundled_root
from smhw.errors import ConfigError
from smhw.model.chains import Body
from smhw.model.controller import Controller
from smhw.model.recording import CsvRecorder, model_columns
from smhw.motor.compiler import compile_program
from smhw.motor.events import Event
from smhw.motor.executor import Executor, TransitionRecord
from smhw.motor.fsm import CompiledProgram
from smhw.motor.gait import GaitCycles, LegGaits
from smhw.motor.gait import timing as gait_timing
from smhw.motor.gaittiming import steady_pace
from smhw.motor.parser import load_program
from smhw.motor.syntax import Program
from smhw.motor.world import KinematicWorld, WorldSpec, default_feet

if TYPE_CHECKING:
    from smhw.motor.gaittiming import GaitTiming
    from smhw.runtime.session import CycleInfo

F64 = NDArray[np.float64]
DEFAULT_RATE = 100.0
"""Hz: control cycles of an offline run (the runtime's default bus rate); the model integrates at
its own rate in between."""
PROGRAM_NAME = "walk.smp"
"""The walk program, looked up in ``programs/`` next to the body config."""


def default_program(config: str | Path) -> Path:
    """``programs/walk.smp`` beside ``config`` (``configs/programs/walk.smp`` for ``configs/human.toml``),
    else the one that ships with smhw (a config copied on its own)."""
    path = resolve_config(config).resolve().parent / "programs" / PROGRAM_NAME
    if not path.exists():
        path = bundled_root() / "programs" / PROGRAM_NAME
    if not path.exists():
        raise ConfigError(f"no walk program at {path}; give one with --program FILE", key="--program")
    return path


def prepare(
    program: Program | str | Path,
    body: Body,
    *,
    world: WorldSpec | None = None,
    params: Mapping[str, float] | None = None,
) -> tuple[CompiledProgram, KinematicWorld]:
    """Parse (if needed) and compile ``program`` for ``body`` and its world."""
    prog = program if isinstance(program, Program) else load_program(program)
    spec = world or WorldSpec()
    feet = dict(spec.feet) or default_feet(body)
    compiled = compile_program(prog, body, feet=feet, params=params)
    return compiled, KinematicWorld(compiled.body, spec)


@dataclass
class RunResult:
    """What an offline run did. Nothing in it grows with the run's control cycles: the motion is in
    the recording (``record=``), the gait of each leg was analysed as the run went (:attr:`gait`),
    and the first and last rows are kept (:attr:`distance`, :meth:`final`)."""

    program: CompiledProgram
    world: KinematicWorld
    executor: Executor
    duration: float
    """s of motion."""
    finished: bool
    """The program ended (else the time limit or an interrupt stopped it)."""
    seconds: float
    """Wall-clock time of the loop."""
    columns: list[str]
    """The recorded columns (model, machines, world), in the recording's order."""
    rows: int = 0
    """Control cycles run (rows recorded)."""
    first: F64 | None = None
    """The first row (None: no cycle ran)."""
    last: F64 | None = None
    """The last whole row."""
    gait: dict[str, GaitCycles] = field(default_factory=dict)
    """leg chain -> its gait cycles (:class:`smhw.motor.gait.GaitCycles`), for every leg with a foot
    in the world whose hip, knee and ankle are recorded; ``.analysis()`` compares them with the
    normative curves."""
    interrupted: bool = False
    """Ctrl-C stopped it: what ran until then is all here (and in the recording)."""
    controller: Controller | None = None
    """The model as the run left it (what a stuck reach is waiting on)."""

    @property
    def transitions(self) -> deque[TransitionRecord]:
        """The latest transitions (executor.KEPT; every one is in the transitions file)."""
        return self.executor.transitions

    @property
    def events(self) -> deque[Event]:
        """The latest events (world.KEPT_EVENTS; ``world.event_counts`` counts them all)."""
        return self.world.events

    def final(self, column: str) -> float:
        """``column``'s value in the last row (KeyError: no such column or no row)."""
        if self.last is None:
            raise KeyError(f"{column}: the run recorded no row")
        return float(self.last[self.columns.index(column)])

    @property
    def distance(self) -> float:
        """m the body moved forward."""
        if self.first is None or self.last is None or "world.x" not in self.columns:
            return 0.0
        k = self.columns.index("world.x")
        return float(self.last[k] - self.first[k])


def run_program(
    compiled: CompiledProgram,
    world: KinematicWorld,
    *,
    rate: float = DEFAULT_RATE,
    max_time: float = 120.0,
    record: str | Path | None = None,
    on_row: Callable[[int, CsvRecorder | None], None] | None = None,
) -> RunResult:
    """Run ``compiled`` offline from the rest pose at t = 0 until it ends (or ``max_time``).

    Each cycle's row goes to the recording ``record`` (CSV) as soon as it is made, each transition
    to its legend ``OUT.transitions.csv`` beside it (:class:`TransitionsRecorder`), and the row to
    the legs' gait analysis; no rows stay in memory, so a walk of any length runs in about the same
    memory (the executor and the world keep their latest transitions, targets and events, and
    count them all). ``on_row(rows, recorder)`` is called after every row (rows so far; the
    recorder, whose file already holds them, or None)."""
    check_rate(compiled, rate)
    if not (math.isfinite(max_time) and max_time > 0):
        raise ConfigError(f"must be a positive number of seconds (got {max_time})", key=_argument("max_time"))
    body = compiled.body
    ctl = Controller(body)
    legend = TransitionsRecorder(Path(record)) if record is not None else None
    ex = Executor(compiled, legend)
    columns = [*model_columns(body), *ex.columns, *world.columns]
    gaits = LegGaits(columns, world.foot_chains)
    try:
        recorder = CsvRecorder(record, columns) if record is not None else None
    except BaseException:
        if legend is not None:
            legend.close()
        raise
    n_max = math.ceil(max_time * rate)
    start = time.perf_counter()
    k = 0
    first: F64 | None = None
    last: F64 | None = None
    interrupted = False
    try:
        while k <= n_max:
            t = k / rate
            events = world.update(t, ctl)
            ex.step(t, ctl, events)
            ctl.advance(t)
            row = np.concatenate([ctl.record_row(), ex.values(), world.values()])
            values = row.tolist()
            if recorder is not None:
                recorder.write_row(values)
            gaits.add(values)
            if first is None:
                first = row
            last = row
            k += 1
            if on_row is not None:
                on_row(k, recorder)
            if ex.done:
                break
    except KeyboardInterrupt:  # the cycles run so far are kept: the caller reports and saves them
        stop_signals.answered()
        interrupted = True
    finally:
        if recorder is not None:
            recorder.close()
        if legend is not None:
            legend.close()
    seconds = time.perf_counter() - start
    return RunResult(
        compiled,
        world,
        ex,
        max(k - 1, 0) / rate,
        ex.done,
        seconds,
        columns,
        k,
        first,
        last,
        gaits.legs,
        interrupted,
        ctl,
    )


CYCLES_PER_TARGET = 4
"""Control cycles the shortest target time of a program needs at least: events (a foot landing)
and the next targets come once a cycle, so with fewer the program's timing is lost (the walk's
swing lasts 0.085 s; at 20 Hz its knee curve is 13 deg RMS off and at 1 Hz the body walks
backwards)."""
MAX_RATE = 10_000.0


def shortest_target_time(compiled: CompiledProgram) -> tuple[float, str] | None:
    """The shortest ``reach ... in T`` of the program and where it is (None: no reach)."""
    from smhw.motor.fsm import SendTarget

    times = [
        (a.within, f"{st.where} {st.label}")
        for m in compiled.machines
        for st in m.states
        for a in st.actions
        if isinstance(a, SendTarget) and a.within > 0
    ]
    return min(times) if times else None


def min_rate(compiled: CompiledProgram) -> float:
    """Hz: the lowest control rate that gives the program's shortest target CYCLES_PER_TARGET cycles."""
    shortest = shortest_target_time(compiled)
    return CYCLES_PER_TARGET / shortest[0] if shortest else 1.0


def _argument(name: str) -> str:
    """``name`` as an error names it: the Python parameter, or inside ``smhw walk`` its flag."""
    from smhw.arguments import argument

    return argument(name)


def check_rate(compiled: CompiledProgram, rate: float, key: str | None = None) -> None:
    """A control rate the program can run at: finite, at most MAX_RATE, and fast enough for its
    shortest target (CYCLES_PER_TARGET cycles). ``key``: how the error names the rate (default
    ``rate``, ``--rate`` in ``smhw walk``)."""
    key = key or _argument("rate")
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE):
        raise ConfigError(f"must be within (0, {MAX_RATE:g}] Hz (got {rate})", key=key)
    lowest = min_rate(compiled)
    if rate < lowest:
        shortest = shortest_target_time(compiled)
        assert shortest is not None
        raise ConfigError(
            f"{rate:g} Hz is too slow for {compiled.name}: its shortest target time is "
            f"{shortest[0]:.3f} s ({shortest[1]}), and the program needs at least "
            f"{CYCLES_PER_TARGET} control cycles in it to see its events and send its targets on "
            f"time: give at least {math.ceil(lowest)} Hz",
            key=key,
        )


class ProgramHook:
    """A motor program and its world as a runtime cycle hook (``smhw.runtime.play(..., hooks=[...])``).

    Each show cycle it updates the world from the model's output, steps the executor (which sends
    targets to the session's controller) and returns the machines' states and the world for the
    recording; when the program has ended it asks the session to stop.
    """

    def __init__(
        self,
        compiled: CompiledProgram,
        world: KinematicWorld,
        on_transition: Callable[[TransitionRecord], None] | None = None,
    ) -> None:
        self.executor = Executor(compiled, on_transition)
        self.world = world
        self.columns: Sequence[str] = [*self.executor.columns, *world.columns]
        self.stopped_at: float | None = None
        self.controller: Controller | None = None
        """The session's controller, as of the last cycle."""

    def __call__(self, cycle: CycleInfo) -> Sequence[float]:
        self.controller = cycle.controller
        events = self.world.update(cycle.t, cycle.controller)
        self.executor.step(cycle.t, cycle.controller, events)
        if self.executor.done and self.stopped_at is None:
            self.stopped_at = cycle.t
            cycle.session.request_stop("finished")
        return [*self.executor.values(), *self.world.values()]


def summary(result: RunResult, timings: Sequence[GaitTiming] | None = None) -> dict[str, Any]:
    """Numbers of a run for the CLI and reports. ``speed_m_s`` is the whole run's distance over its
    duration (standing, the first step and the stop included); ``steady`` is the walk's pace over
    the legs' steady cycles (:func:`smhw.motor.gaittiming.steady_pace`; its values None without
    them). ``timings``: the feet's :func:`smhw.motor.gait.timing` if the caller has it already."""
    if timings is None:
        timings = gait_timing(result.gait.values())
    counts = result.world.event_counts
    return {
        "duration_s": round(result.duration, 3),
        "finished": result.finished,
        "steps": counts["contact"],
        "distance_m": round(result.distance, 3),
        "speed_m_s": round(result.distance / result.duration, 3) if result.duration > 0 else 0.0,
        "steady": steady_pace(timings),
        "walked": walked(result.world),
        "collisions": counts["collision"],
        "max_penetration_m": round(result.world.max_penetration, 4),
        "targets_sent": result.executor.sent_count,
    }


def walked(world: KinematicWorld) -> bool:
    """A foot left the ground or landed: the program walked (an arm wave, or standing, does not).
    From the world's counts of every event, not its kept latest ones."""
    counts = world.event_counts
    return counts["contact"] + counts["liftoff"] > 0


TRANSITION_COLUMNS = ["t", "machine", "from", "to", "state", "cause"]


class TransitionsRecorder(CsvRecorder):
    """``OUT.transitions.csv`` beside a recording, written as the run goes: every state change
    (t, machine, from, to, state, cause), the legend of the recording's ``fsm.<machine>`` columns.
    Each line is handed to the OS at once and a failing write leaves whole lines (the file handling
    is :class:`CsvRecorder`'s); call it with each transition (``Executor(on_transition=...)``)."""

    def __init__(self, recording: Path) -> None:
        path = recording.with_suffix(".transitions.csv")
        super().__init__(path, TRANSITION_COLUMNS, header=_csv_line(TRANSITION_COLUMNS))

    def __call__(self, r: TransitionRecord) -> None:
        self._put(_csv_line([f"{r.t:.6g}", r.machine, r.source, r.target, r.label, r.cause]))
        self.rows += 1


def _csv_line(cells: Sequence[object]) -> str:
    """One line as the csv module writes it (quoting where needed, CRLF line end)."""
    import csv
    import io

    buf = io.StringIO(newline="")
    csv.writer(buf).writerow(cells)
    return buf.getvalue()
