"""``smhw generate``: run the sensory-motor model offline over a target file and record a CSV."""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from typing import Any

DEFAULT_LENGTH_HELP = (
    "the later of the end of the last movement the targets imply + 0.5 s and the last target + its hold + 1 s"
)
"""How long a run is by default (smhw.model.generate.default_duration's SETTLE_AFTER_MOVEMENT and
SETTLE, written out so that ``--help`` need not import the model; smhw play says the same,
tests/runtime/test_cli_help.py holds them equal)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "generate",
        help="run the model offline over a target file and record the motion to CSV",
        description="Run the sensory-motor model with no bus, from the rest pose at t = 0, over a target "
        "file (docs/targets.md), and write t, end points and joint angles to a CSV.",
    )
    p.add_argument(
        "targets", metavar="TARGETS", help="target file (TOML) or gesture file (.gesture, docs/gestures.md)"
    )
    p.add_argument(
        "--config",
        required=True,
        metavar="CONFIG",
        help="body config: a file, or a bundled name such as human (smhw configs)",
    )
    p.add_argument("--rate", type=float, metavar="HZ", help="tick rate (default: the fastest chain's rate)")
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help=f"run length (default: {DEFAULT_LENGTH_HELP}; a default over 10 minutes is refused)",
    )
    p.add_argument("--record", metavar="OUT.csv", help="CSV file to write")
    p.add_argument(
        "--record-rate",
        type=float,
        metavar="HZ",
        help="write a row every k-th tick, k = rate / HZ, a whole number: HZ must divide the rate "
        "(default: every tick)",
    )
    p.set_defaults(func=run)


LONG_RUN = 60.0
"""s of motion above which ``smhw generate`` says at the start how long the run is, and shows its
progress on a terminal (a long run is then never silent)."""


class _Progress:
    """``generate``'s progress callback: silent for short runs; for long ones a line at the start
    saying how long the run is, then a progress bar while stderr is a terminal."""

    def __init__(self) -> None:
        self._bar: Any = None
        self._task: Any = None

    def __enter__(self) -> _Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()

    def update(self, done: float, total: float) -> None:
        if total <= LONG_RUN:
            return
        if done == 0.0:
            print(f"smhw generate: running {total:g} s of motion ({total / 60:.1f} minutes)", file=sys.stderr)
            if sys.stderr.isatty():
                from rich.console import Console
                from rich.progress import Progress

                self._bar = Progress(console=Console(stderr=True), transient=True)
                self._bar.start()
                self._task = self._bar.add_task("generating", total=total)
        elif self._bar is not None:
            self._bar.update(self._task, completed=done)


def run(args: argparse.Namespace) -> int:
    from smhw.bundled import resolve_config
    from smhw.fileio import refuse_overwriting, refuse_recording_over
    from smhw.gesture.library import compile_gesture, is_gesture_file
    from smhw.model.config import body_inputs, load_body
    from smhw.model.generate import generate
    from smhw.model.targets import load_targets

    t0 = time.perf_counter()
    config = resolve_config(args.config)
    if args.record is not None:
        refuse_overwriting(
            args.record, {"the targets": args.targets, "the body config": config}, key="--record"
        )
    body = load_body(config)
    if args.record is not None:  # and the files the body builds on, named as the flag
        refuse_recording_over(args.record, {"the targets": args.targets, **body_inputs(body)}, key="--record")
    if is_gesture_file(args.targets):
        targets = compile_gesture(args.targets, body)
    else:
        targets = load_targets(args.targets, body)
    with warnings.catch_warnings(record=True) as caught, _Progress() as progress:
        warnings.simplefilter("always")
        result = generate(
            body,
            targets,
            rate=args.rate,
            duration=args.duration,
            record=args.record,
            record_rate=args.record_rate,
            progress=progress.update,
        )
    for w in caught:
        print(f"smhw generate: warning: {w.message}", file=sys.stderr)
    total = time.perf_counter() - t0
    print(
        f"{result.ticks} ticks ({result.duration:g} s of motion, {len(targets)} targets) "
        f"in {result.seconds:.3f} s: "
        f"{result.ticks_per_second:,.0f} ticks/s (start-up {total - result.seconds:.3f} s)"
    )
    if args.record:
        print(f"wrote {result.rows} rows to {args.record}")
    return 0
