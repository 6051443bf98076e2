"""``smhw calibrate`` and ``smhw setup-motors`` (docs/calibration.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from smhw.errors import ConfigError

DEFAULT_RETRIES = 3

if TYPE_CHECKING:
    from rich.console import Console

    from smhw.runtime.config import Puppet


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate",
        help="calibrate a puppet's servos: zero, direction and range of every joint",
        description="Guided calibration with a live readout: torque off, the reference pose, each joint "
        "through its range, a move in each joint's positive direction; then homing offsets chosen so every "
        "range stays clear of the encoder's wrap, EEPROM written and verified, and the calibration file "
        "written atomically. --apply writes an existing file to the servos' EEPROM, --check compares them.",
    )
    p.add_argument(
        "config",
        metavar="CONFIG",
        help="puppet config: a file, or a bundled name such as so101 (smhw configs)",
    )
    p.add_argument(
        "--bus",
        action="append",
        default=[],
        metavar="sim|URL|NAME=URL",
        help="'sim' for the in-process simulator (with --steps), or a bus URL per bus (in config order, or "
        "NAME=URL); default: the urls in the config",
    )
    p.add_argument(
        "--joint",
        action="append",
        default=[],
        metavar="J",
        help="recalibrate only this servo (its name, or chain.joint), keeping the others' calibration; "
        "repeatable",
    )
    p.add_argument(
        "--calibration",
        metavar="FILE",
        help="calibration file (default: the puppet's, in the user config dir)",
    )
    p.add_argument(
        "--non-interactive", action="store_true", help="run the steps of --steps FILE instead of asking"
    )
    p.add_argument(
        "--steps",
        metavar="FILE",
        help="steps script for --non-interactive (docs/calibration.md); so101 or koch: the bundled "
        "scripts for the simulator",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing calibration file that is invalid or belongs to another build",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--apply",
        action="store_true",
        help="write the calibration file's homing offsets and limits to EEPROM",
    )
    mode.add_argument(
        "--check",
        action="store_true",
        help="compare the calibration file with the servos' EEPROM (exit 1 if they differ)",
    )
    p.add_argument(
        "--yes",
        action="store_true",
        help="do not ask for confirmation (write, and turn torque off for --apply)",
    )
    p.set_defaults(func=run_calibrate)

    m = sub.add_parser(
        "setup-motors",
        help="give each motor its ID and baud rate, one motor at a time (or fix the baud rates of an "
        "assembled chain: --assembled)",
        description="For each servo of a bus of the puppet (in config order): connect that motor alone, it "
        "is "
        "found by scanning every ID at every baud rate, its model checked, its ID and baud rate written and "
        "verified. A motor already set up for another joint is refused. --port sim tries it on simulated "
        "factory-new motors. With --assembled, the motors stay wired in their chain: every servo of the "
        "bus is found at whatever baud rate it answers, checked (one servo per ID, the config's model, "
        "none missing unless --joint names the ones to change), and only those at another rate than the "
        "bus's get their baud register written, one at a time with torque off, then checked at the "
        "bus's rate; IDs are not changed. --port sim with --assembled: a chain of the bus's servos, "
        "every second one at another rate.",
    )
    m.add_argument(
        "config",
        metavar="CONFIG",
        help="puppet config: a file, or a bundled name such as koch (smhw configs)",
    )
    m.add_argument(
        "--port",
        required=True,
        metavar="PORT|URL|sim",
        help="serial port of the bus adapter, a bus URL, or 'sim'",
    )
    m.add_argument("--bus", metavar="NAME", help="which bus of the puppet (default: the only one)")
    m.add_argument(
        "--joint",
        action="append",
        default=[],
        metavar="J",
        help="only this servo (e.g. a replacement motor); repeatable",
    )
    m.add_argument(
        "--retries",
        type=int,
        default=None,
        metavar="N",
        help=f"times a motor may be reconnected after a problem (default {DEFAULT_RETRIES}; not with "
        "--assembled)",
    )
    m.add_argument(
        "--assembled",
        action="store_true",
        help="the motors are wired in their chain: set the baud rate of each that answers at another "
        "rate than the bus's (IDs stay as they are)",
    )
    m.add_argument(
        "--dry-run",
        action="store_true",
        help="with --assembled: say what would be written, and write nothing",
    )
    m.add_argument(
        "--yes",
        action="store_true",
        help="with --assembled: do not ask before writing (torque goes off on each servo written)",
    )
    m.set_defaults(func=run_setup_motors)


# ---- calibrate ------------------------------------------------------------------------------------


def run_calibrate(args: argparse.Namespace) -> int:
    from rich.console import Console

    from smhw.calibration.data import check_destination
    from smhw.calibration.flow import Calibrator, CommitInterrupted
    from smhw.calibration.interactive import plan_table, run_interactive
    from smhw.calibration.puppet import (
        calibration_path,
        load_uncalibrated,
        previous_calibration,
        resolve_servos,
    )
    from smhw.calibration.steps import SimHand, load_steps, run_steps, simulated_puppet
    from smhw.runtime.buses import BusTarget, clock_for, open_links
    from smhw.runtime.cli import bus_targets

    err, out = Console(stderr=True), Console()
    puppet = load_uncalibrated(args.config)
    path = calibration_path(puppet, args.calibration)
    on_sim = list(args.bus) == ["sim"]
    if on_sim and args.calibration is None:
        raise ConfigError(
            "with --bus sim, name the file to write with --calibration FILE (a simulated puppet's "
            "calibration "
            "must not replace the real one's)",
            key="--calibration",
        )
    if args.apply or args.check:
        return _eeprom(args, path, on_sim, err, out)
    check_destination(path, default=args.calibration is None)  # before any step or EEPROM write
    if args.steps and not args.non_interactive:
        raise ConfigError("--steps goes with --non-interactive", key="--steps")
    if args.non_interactive and not args.steps:
        raise ConfigError("--non-interactive needs --steps FILE (docs/calibration.md)", key="--steps")
    if on_sim and not args.non_interactive:
        raise ConfigError(
            "nobody can move the simulator's joints by hand: use --non-interactive --steps FILE, whose steps "
            "script the hand",
            key="--bus",
        )
    servos = resolve_servos(puppet, args.joint) if args.joint else None
    previous = previous_calibration(puppet, path, partial=servos is not None, overwrite=args.overwrite)
    steps = load_steps(args.steps, puppet) if args.steps else None
    targets = bus_targets(puppet, args.bus)
    hand = None
    buses: dict[str, BusTarget]
    if targets is None:
        assert steps is not None
        sims = simulated_puppet(puppet, steps.sim)
        hand = SimHand(puppet, sims, steps.sim)
        buses = dict(sims)
    else:
        buses = targets
    links = open_links(puppet, buses)
    try:
        # a person watching the live readout of a simulated bus sees it at wall-clock speed
        clock = clock_for(links, pace=0.0 if steps is not None else 1.0)
        cal = Calibrator(puppet, links, servos=servos)
        cal.check_servos()  # a missing servo is named before anyone is asked to support the puppet
        if steps is None:
            names = ", ".join(cal.names)
            err.print(
                f"Calibrating {names}. Torque goes off on these servos when you press Enter: "
                "[bold]support the puppet[/], then press Enter (Ctrl-C now changes nothing; after it, "
                "Ctrl-C stops with torque off; nothing is written until the end). ",
                end="",
            )
            if sys.stdin.readline() == "":
                raise ConfigError(
                    "input ended; use --non-interactive --steps FILE for automation", key="--steps"
                )
        cal.start()
        if steps is not None:
            run_steps(cal, steps, clock, hand=hand)
        else:
            run_interactive(cal, clock, err)
        plan = cal.solve()
        out.print(plan_table(cal, plan))
        for p in plan.problems:
            err.print(f"[yellow]warning:[/] {p}")
        if (
            steps is None
            and not args.yes
            and not _confirm(err, f"Write the homing offsets and limits to EEPROM and {path}?", True)
        ):
            err.print("Nothing was written.")
            return 1
        late = _LateInterrupt.install()
        try:
            commit = cal.commit(plan, path, previous if servos is not None else None, before_file=late.hold)
        except CommitInterrupted as exc:
            err.print("Interrupted while writing the EEPROM; no file was written. Rollback:")
            for p in exc.restored:  # "EEPROM restored to ...", or an error: "could not restore ..."
                err.print(f"  - {p}", markup=False, highlight=False, soft_wrap=True)
            raise
    finally:
        for link in links:
            link.close()
    kept = f" (the previous file is kept as {commit.backup})" if commit.backup else ""
    out.print(f"Calibration of {len(plan.servos)} servo(s) written to {commit.path}{kept}.")
    if late.arrived:
        err.print(
            "(a Ctrl-C, SIGTERM or SIGHUP came as the file was being written: it was written, and the "
            "calibration is complete)",
            soft_wrap=True,
        )
    return 0


class _LateInterrupt:
    """The stop signals' handler around the final write: a Ctrl-C (SIGTERM, SIGHUP) raises
    KeyboardInterrupt, which rolls the EEPROM back, until :meth:`hold`; from then on (the file is
    being written, then the end-of-run message) it is only noted, so that a calibration that was
    written is never reported as interrupted. Left in place: smhw.cli.main puts its own back."""

    def __init__(self) -> None:
        self.holding = False
        self.arrived: list[int] = []

    @classmethod
    def install(cls) -> _LateInterrupt:
        from smhw import stop_signals

        guard = cls()
        stop_signals.install(guard)
        return guard

    def __call__(self, signum: int, frame: object) -> None:
        if not self.holding:
            raise KeyboardInterrupt
        self.arrived.append(signum)

    def hold(self) -> None:
        self.holding = True


def _eeprom(args: argparse.Namespace, path: Path, on_sim: bool, err: Console, out: Console) -> int:
    from rich.table import Table

    from smhw.calibration.eeprom import apply, compare
    from smhw.calibration.problems import CalibrationError
    from smhw.calibration.puppet import load_checked, load_uncalibrated
    from smhw.runtime.buses import BusTarget, open_links, simulated_buses
    from smhw.runtime.checks import check_identity
    from smhw.runtime.cli import bus_targets
    from smhw.runtime.config import load_puppet

    if not path.exists():
        raise CalibrationError(
            f"no calibration file at {path}: calibrate first, or name it with --calibration"
        )
    uncalibrated = load_uncalibrated(args.config)
    load_checked(uncalibrated, path)  # its errors name the calibration file's lines
    puppet = load_puppet(args.config, calibration=path)
    targets = bus_targets(puppet, args.bus)
    # --bus sim: factory-new servos (the in-process simulator is built afresh for each command, and
    # a simulated calibrated puppet would already match), so --check shows what --apply writes
    buses: dict[str, BusTarget] = dict(simulated_buses(uncalibrated)) if targets is None else targets
    links = open_links(puppet, buses)
    try:
        check_identity(puppet, links)
        mismatches = compare(puppet, links)
        if not mismatches:
            out.print(f"The servos' EEPROM matches {path}.")
            return 0
        table = Table(title=f"EEPROM vs {path}")
        for col in ("servo", "register", "EEPROM", "calibration", ""):
            table.add_column(col)
        for m in mismatches:
            table.add_row(m.servo, m.register, str(m.found), str(m.expected), m.level)
        out.print(table)
        if args.check:
            return 1
        if not args.yes and not _confirm(
            err,
            "Write these to EEPROM? Servos holding torque are turned off first (support the puppet).",
            False,
        ):
            err.print("Nothing was written.")
            return 1
        written = apply(puppet, links, torque_off=True)
    finally:
        for link in links:
            link.close()
    out.print(f"Wrote {len(written)} EEPROM item(s); the servos now match {path}.")
    return 0


def _confirm(console: Console, question: str, default: bool) -> bool:
    from rich.markup import escape

    hint = escape("[Y/n]" if default else "[y/N]")  # unescaped, rich takes it for a style tag
    console.print(f"{question} {hint} ", end="")
    answer = sys.stdin.readline().strip().lower()
    if not answer:
        return default
    return answer in ("y", "yes")


# ---- setup-motors -------------------------------------------------------------------------------


def run_setup_motors(args: argparse.Namespace) -> int:
    from rich.console import Console

    from smhw.calibration.motors import (
        Job,
        MotorSetup,
        Result,
        SetupError,
        factory_bus,
        plug_factory_motor,
        run_setup,
    )
    from smhw.calibration.puppet import load_uncalibrated, resolve_servos
    from smhw.drivers.scanning import Found, open_port

    err, out = Console(stderr=True), Console()
    if args.assembled:
        if args.retries is not None:
            raise ConfigError(
                "--retries goes with one-motor-at-a-time setup, not --assembled", key="--retries"
            )
        return _setup_assembled(args, err, out)
    for flag in ("dry_run", "yes"):
        if getattr(args, flag):
            raise ConfigError(
                f"--{flag.replace('_', '-')} goes with --assembled (one-motor-at-a-time setup asks "
                "for each motor)",
                key=f"--{flag.replace('_', '-')}",
            )
    puppet = load_uncalibrated(args.config)
    bus = _one_bus(puppet, args.bus)
    joints = resolve_servos(puppet, args.joint) if args.joint else None
    retries = DEFAULT_RETRIES if args.retries is None else args.retries
    if retries < 0:
        raise ConfigError("--retries must be >= 0", key="--retries")

    def show(job: Job, found: Found | None, result: Result | None, error: SetupError | None) -> None:
        if found is not None:
            i = found.info
            volts = f", {found.voltage:.1f} V" if found.voltage is not None else ""
            err.print(f"  found ID {i.id}: {i.model_name} firmware {i.firmware_text} at {i.baud} bps{volts}")
        if error is not None:
            err.print(f"  [red]{error}[/]")
        elif result is not None:
            what = ", ".join(result.changed) if result.changed else "already set up"
            out.print(f"{job.name}: {what}; answers as ID {job.servo.id} at {job.baud} bps.")

    sim = None
    target: Any
    if args.port == "sim":
        sim = factory_bus(puppet.on_bus(bus)[0].model)
        target = sim.transport()
    else:
        target = args.port
    with open_port(target, puppet.buses[bus].baud) as transport:
        setup = MotorSetup(puppet, bus, transport, joints=joints)
        total = len(setup.jobs)

        def connect(job: Job) -> None:
            n = setup.jobs.index(job) + 1
            err.print(f"[bold]{n}/{total} {job.describe()}[/]")
            if sim is not None:
                plug_factory_motor(sim, job.servo.model)
                err.print("  (simulator: a factory-new motor is connected)")
                return
            err.print(
                f"  Connect ONLY the {job.name} motor to the bus adapter (unplug the others), then press "
                "Enter. ",
                end="",
            )
            if sys.stdin.readline() == "":
                raise SetupError("input ended; setup stopped")

        run_setup(setup, connect, show, retries=retries)
    out.print(f"All {total} motor(s) of bus {bus!r} are set up. Connect them in a chain and calibrate.")
    return 0


def _setup_assembled(args: argparse.Namespace, err: Console, out: Console) -> int:
    """``setup-motors --assembled``: the baud rates of a wired chain (calibration.assembled)."""
    from rich.markup import escape

    from smhw.calibration import assembled
    from smhw.calibration.puppet import load_uncalibrated, resolve_servos
    from smhw.drivers.scanning import open_port

    puppet = load_uncalibrated(args.config)
    bus = _one_bus(puppet, args.bus)
    joints = resolve_servos(puppet, args.joint) if args.joint else None
    baud = puppet.buses[bus].baud
    target: Any = args.port
    if args.port == "sim":
        target = assembled.simulated_chain(puppet, bus).transport()
        err.print("(simulator: the bus's servos in a chain, every second one at another baud rate)")
    with open_port(target, baud) as transport:
        setup = assembled.ChainSetup(puppet, bus, transport, joints=joints)
        err.print(f"Looking for the servos of bus {bus!r} at every baud rate...")
        survey = setup.survey()
        for loc in survey.located:
            state = "ok" if loc.baud == baud else f"to change to {baud} bps"
            err.print(f"  {loc.describe()}: answers at {loc.baud} bps, {state}", soft_wrap=True)
        for note in survey.notes:
            err.print(f"[yellow]warning:[/] {escape(str(note))}", soft_wrap=True)
        if not survey.to_change:
            out.print(
                f"Every servo asked for ({len(survey.located)}) of bus {bus!r} already answers at {baud} "
                "bps; nothing was written.",
                soft_wrap=True,
            )
            return 0
        plan = survey.plan()
        if args.dry_run:
            out.print(
                f"--dry-run: nothing was written; without it, {len(plan)} servo(s) would change:",
                soft_wrap=True,
            )
            for line in plan:
                out.print(f"  {escape(line)}", highlight=False, soft_wrap=True)
            return 0
        holding = [loc.describe() for loc in survey.to_change if loc.torque]
        if holding:
            err.print(
                f"[yellow]These hold torque and go limp while written:[/] {', '.join(holding)}",
                soft_wrap=True,
            )
        if not args.yes and not _confirm(
            err,
            f"Write the baud rate of {len(plan)} servo(s), one at a time with torque off (support the "
            "puppet)?",
            False,
        ):
            err.print("Nothing was written.")
            return 1
        try:
            changed = setup.apply(survey)
        except assembled.ChainStopped as stop:
            if not stop.interrupted:
                raise
            err.print(str(stop), soft_wrap=True, markup=False)  # where each servo is, then 130
            raise KeyboardInterrupt from None
    for loc in changed:
        out.print(
            f"{loc.servo.name}: baud {loc.baud} -> {baud}; answers as ID {loc.servo.id} at {baud} bps.",
            soft_wrap=True,
        )
    out.print(
        f"All {len(survey.located)} servo(s) asked for on bus {bus!r} answer at {baud} bps.", soft_wrap=True
    )
    return 0


def _one_bus(puppet: Puppet, name: str | None) -> str:
    if name is not None:
        if name not in puppet.buses:
            raise ConfigError(
                f"the puppet has no bus {name!r}; its buses are {', '.join(puppet.buses)}", key="--bus"
            )
        return name
    if len(puppet.buses) > 1:
        raise ConfigError(
            f"the puppet has several buses ({', '.join(puppet.buses)}): choose one with --bus", key="--bus"
        )
    return next(iter(puppet.buses))
