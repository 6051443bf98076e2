"""Offline generation: run the model over a target list with no bus and record its output.

The whole loop runs in the compiled kernel in chunks of ticks; rows are handed to the CSV writer
between chunks, so generation runs at kernel speed and the file is flushed as it grows.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smhw.errors import ConfigError
from smhw.fileio import refuse_recording_over
from smhw.model.chains import Body, Chain
from smhw.model.config import body_inputs
from smhw.model.controller import ChainStatus, Controller, UnreachableTargetWarning
from smhw.model.recording import CsvRecorder, model_columns
from smhw.model.targets import Target

SETTLE = 1.0
"""s after the last target (and its hold) that a run lasts by default: a movement time plus the filter lag."""
SETTLE_AFTER_MOVEMENT = 0.5
"""s a default run lasts past the end of the last movement the targets imply (holds push later
targets back, so that end can come well after the last target's time plus SETTLE): time for the
filtered output to come within the tolerance after the 5 % movement window closes."""
MAX_DEFAULT_DURATION = 600.0
"""s: the longest run the default length may give (10 minutes of movement). A longer one (a typo
such as t = 1e9 would otherwise run for years and fill the disk) needs an explicit duration."""
CHUNK_TICKS = 1 << 16
CSV_BYTES_PER_VALUE = 12
"""Rough size of one value in the CSV (digits, sign, comma), to say how big a long run's file gets."""


@dataclass(frozen=True)
class GenerateResult:
    ticks: int
    rows: int
    duration: float
    """Simulated time (s)."""
    seconds: float
    """Wall-clock time of the loop and the writing, start-up excluded."""
    final: dict[str, ChainStatus]

    @property
    def ticks_per_second(self) -> float:
        return self.ticks / self.seconds if self.seconds > 0 else math.inf


def default_duration(targets: Sequence[Target], settle: float = SETTLE, *, body: Body | None = None) -> float:
    """How long a run of ``targets`` lasts by default: the last target time (plus its hold) plus
    ``settle``; with ``body``, at least until the last movement the targets imply is over plus
    :data:`SETTLE_AFTER_MOVEMENT` (a hold delays the targets after it: docs/targets.md)."""
    implied = None
    if body is not None and targets:
        ctl = Controller(body)
        ctl.add(targets)
        implied = ctl.tracks.movements_end()
    return _default_length(targets, settle, implied)


def _default_length(targets: Sequence[Target], settle: float, implied: float | None) -> float:
    end = max((tg.t + tg.hold for tg in targets), default=0.0) + settle
    return end if implied is None else max(end, implied + SETTLE_AFTER_MOVEMENT)


def check_default_length(run_for: float, tick_rate: float, row_rate: float, n_columns: int) -> None:
    """Refuse a default run longer than :data:`MAX_DEFAULT_DURATION`, saying how long it would be
    (ticks at ``tick_rate``, CSV size at ``row_rate`` rows of ``n_columns`` per second)."""
    if run_for <= MAX_DEFAULT_DURATION:
        return
    size = run_for * row_rate * n_columns * CSV_BYTES_PER_VALUE
    raise ConfigError(
        f"the targets imply a run of {_span(run_for)} ({run_for * tick_rate:.3g} ticks, about "
        f"{_size(size)} of CSV); a run is only that long "
        f"on purpose: give --duration S to run it, or check the targets' times "
        f"(a default run may last at most {MAX_DEFAULT_DURATION:g} s)",
        key="--duration",
    )


def _span(seconds: float) -> str:
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("hours", 3600), ("minutes", 60)):
        if seconds >= 2 * size:
            return f"{seconds:.4g} s ({seconds / size:.3g} {unit})"
    return f"{seconds:.4g} s"


def _size(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def record_every(rate: float, record_rate: float | None) -> int:
    """Record every k-th tick: k = rate / record_rate (1 when record_rate is None), which must be a
    whole number: a rate that does not divide the control rate is refused, naming the nearest two
    that do (300 Hz at 1000 Hz would silently have been 333.3 Hz)."""
    if record_rate is None:
        return 1
    if not (math.isfinite(record_rate) and record_rate > 0):
        raise ConfigError(f"must be a positive rate in Hz (got {record_rate})", key="--record-rate")
    if record_rate > rate:
        raise ConfigError(f"{record_rate} Hz is above the control rate {rate} Hz", key="--record-rate")
    k = rate / record_rate
    every = round(k)
    if abs(k - every) > 1e-6 * k:
        near = " and ".join(
            f"{rate / n:.6g} Hz (every {n} ticks)" for n in sorted({max(1, math.floor(k)), math.ceil(k)})
        )
        raise ConfigError(
            f"{record_rate:g} Hz does not divide the control rate {rate:g} Hz (a row is written every "
            f"k-th tick, k a whole number); the nearest rates that do: {near}",
            key="--record-rate",
        )
    return every


def generate(
    body: Body,
    targets: Sequence[Target],
    *,
    rate: float | None = None,
    duration: float | None = None,
    record: str | Path | None = None,
    record_rate: float | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> GenerateResult:
    """Run ``targets`` on ``body`` from the rest pose at t = 0 and record to ``record`` (CSV).

    ``rate`` is the tick rate (default: the fastest chain's rate); each chain still integrates at
    its own rate. ``duration`` defaults to :func:`default_duration` (refused beyond
    :data:`MAX_DEFAULT_DURATION`). ``progress(done, total)`` (simulated s) is called once before
    the run and after every chunk of ticks. Chains whose last target is not reached at the end
    get an :class:`UnreachableTargetWarning` saying why.
    """
    tick_rate = rate if rate is not None else max((c.loop.rate for c in body.chains), default=1000.0)
    if not (math.isfinite(tick_rate) and tick_rate > 0):
        raise ConfigError(f"must be a positive rate in Hz (got {tick_rate})", key="--rate")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"must be a positive number of seconds (got {duration})", key="--duration")
    every = record_every(tick_rate, record_rate)
    if record is not None:  # never over a file the run reads: the body's configs, the targets
        refuse_recording_over(record, body_inputs(body), key="record")
    ctl = Controller(body)
    ids = ctl.add(targets)
    columns = model_columns(body)
    implied = ctl.tracks.movements_end() if targets else 0.0
    if duration is None:
        run_for = _default_length(targets, SETTLE, implied)
        check_default_length(run_for, tick_rate, tick_rate / every, len(columns))
    else:
        run_for = duration
    n_ticks = round(run_for * tick_rate)
    rows = np.zeros((CHUNK_TICKS // every + 2, len(columns)))
    recorder = CsvRecorder(record, columns) if record is not None else None
    start = time.perf_counter()
    written = 0
    try:
        if recorder is not None:
            recorder.write(ctl.record_row()[None, :])
        done = 0
        if progress is not None:
            progress(0.0, n_ticks / tick_rate)
        while done < n_ticks:
            n = min(CHUNK_TICKS, n_ticks - done)
            k = ctl.run_ticks(1.0 / tick_rate, done, n, every, rows)
            if recorder is not None:
                recorder.write(rows[:k])
            written += k
            done += n
            if progress is not None:
                progress(done / tick_rate, n_ticks / tick_rate)
    finally:
        if recorder is not None:
            recorder.close()
    seconds = time.perf_counter() - start
    warn_unreached(ctl, targets, ids, n_ticks / tick_rate)
    final = {c.name: ctl.status(c.name) for c in body.chains}
    return GenerateResult(n_ticks, written + (1 if recorder else 0), n_ticks / tick_rate, seconds, final)


STILL = 0.01
"""rad/s: a chain whose output joints all move slower than this at the end of a run has come to rest
(one stretched toward a target out of reach still creeps at about 1e-3 rad/s)."""


def warn_unreached(ctl: Controller, targets: Sequence[Target], ids: Sequence[int], run_for: float) -> None:
    """Say why a chain's last target was not reached at the end of a run of ``run_for`` s (an
    :class:`UnreachableTargetWarning` each): the run ended before the movement the targets imply,
    the chain was still moving, or it came to rest short (held by an angle target, out of reach,
    limits). ``ids`` are ``ctl.add(targets)``'s. smhw generate and smhw play both say it."""
    last: dict[str, int] = {}
    for tg, ident in zip(targets, ids, strict=True):
        last[tg.chain] = ident
    for chain, ident in last.items():
        if ctl.reached(ident):
            continue
        pos, ori, ang = ctl.target_errors(ident)
        parts = [
            f"{n} {v:.4g} {u}"
            for n, v, u in (("position", pos, "m"), ("orientation", ori, "rad"), ("angle", ang, "rad"))
            if v is not None
        ]
        target = targets[ids.index(ident)]
        speed = float(np.max(np.abs(ctl.velocities(chain)), initial=0.0))
        implied = ctl.tracks.movements_end(chain)
        if run_for < implied:
            why = (
                f"the run ends at {run_for:g} s, before the movement to it does (about {implied:.2f} s): "
                "run longer (--duration)"
            )
        elif speed > STILL:
            why = f"the chain is still moving at the end ({speed:.3g} rad/s): run longer (--duration)"
        else:
            pins = ""
            if target.position is not None or target.orientation is not None:
                pins = _pinned(ctl.body.chain(chain), targets, ident, ids)
            why = "the chain came to rest short of it: " + (
                f"{pins}; if not, it is out of reach or blocked by a joint limit"
                if pins
                else "it is out of reach or blocked by a joint limit"
            )
        warnings.warn(
            UnreachableTargetWarning(
                f"{chain}: the last target (t = {target.t:g} s) was not reached by the "
                f"end of the run ({', '.join(parts)} off); {why}"
            ),
            stacklevel=3,
        )


def _pinned(chain: Chain, targets: Sequence[Target], last: int, ids: Sequence[int]) -> str:
    """A hint naming the joints of ``chain`` that angle targets (up to the target with id ``last``)
    hold, which pull against a position or orientation target; "" if none does."""
    held: dict[str, Target] = {}  # joint -> the last angle target naming it
    for tg, ident in zip(targets, ids, strict=True):
        if tg.chain == chain.name and tg.angles:
            held.update(dict.fromkeys(tg.angles, tg))
        if ident == last:
            break
    if not held:
        return ""
    by_target: dict[int, list[str]] = {}
    for joint in chain.joint_names:  # in joint order
        if joint in held:
            by_target.setdefault(id(held[joint]), []).append(joint)
    pins = []
    for names in by_target.values():
        tg = held[names[0]]
        where = f" (line {tg.line})" if tg.line else ""
        verb = "is" if len(names) == 1 else "are"
        pins.append(f"{', '.join(names)} {verb} held by the angle target at t = {tg.t:g} s{where}")
    plural = "s" if len(held) > 1 else ""
    return (
        f"joint{plural} {', '.join(pins)}: a joint an angle target names keeps following the angle "
        "track for the rest of the run and pulls against the position loop (docs/targets.md, angles); "
        "to free them, leave them out of the angle targets, or give the pose as angles"
    )
