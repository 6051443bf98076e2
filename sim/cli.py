"""``smhw sim ...``: serve a simulated bus on a pseudo-terminal, list the simulated models."""

from __future__ import annotations

import argparse
import sys
import threading

from smhw.errors import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim", help="simulated servo bus", description="The simulated servo bus (docs/sim.md)."
    )
    sim_sub = p.add_subparsers(dest="sim_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda a: p.print_help() or 2)

    serve = sim_sub.add_parser(
        "serve",
        help="serve simulated servos on a pseudo-terminal (prints its path first)",
        description=(
            "Open a pseudo-terminal and serve simulated servos on it in real time, wire timing "
            "included, until SIGINT or SIGTERM. The first line on stdout is the device path to "
            "open, e.g. PortHandler('/dev/pts/5')."
        ),
    )
    serve.add_argument(
        "--servo",
        action="append",
        default=[],
        metavar="ID=MODEL",
        help="a servo, e.g. 1=xl430-w250 (repeat for more)",
    )
    serve.add_argument("--config", metavar="FILE", help="a TOML bus description (docs/sim.md)")
    serve.add_argument(
        "--baud", type=int, metavar="BPS", help="bus baud rate (default: the servos' factory rate)"
    )
    serve.add_argument("--faults", metavar="SPEC", help="faults to inject, e.g. drop:0.01,late:5%%/30ms")
    serve.add_argument("--seed", type=int, help="seed for the faults (default 0)")
    serve.add_argument(
        "--priority",
        type=int,
        default=0,
        metavar="N",
        help="serve at Linux real-time priority N (SCHED_FIFO, 1-99; default 0: the normal scheduler), "
        "so that benchmarks of a loop at real-time priority are not held up by the server",
    )
    serve.add_argument("--quiet", action="store_true", help="no summary on stderr")
    serve.set_defaults(func=run_serve)

    models = sim_sub.add_parser("models", help="list the servo models the simulator knows")
    models.set_defaults(func=run_models)


def run_serve(args: argparse.Namespace) -> int:
    from smhw.realtime import PRIORITY_MAX, RealtimeScheduling
    from smhw.sim.clock import MonotonicClock
    from smhw.sim.config import build_bus, spec_from_args
    from smhw.sim.serve import PtyServer

    if args.baud is not None and args.baud <= 0:
        raise ConfigError(f"must be a positive number of bits per second, not {args.baud}", key="--baud")
    if not 0 <= args.priority <= PRIORITY_MAX:
        raise ConfigError(
            f"must be 0 (normal scheduling) or 1..{PRIORITY_MAX}, not {args.priority}", key="--priority"
        )
    spec = spec_from_args(args.servo, args.config, args.baud, args.faults, args.seed)
    bus = build_bus(spec, clock=MonotonicClock())
    server = PtyServer(bus)
    scheduling = RealtimeScheduling(args.priority)
    try:
        scheduling.begin([threading.get_native_id()])  # before the path: a client may start at once
        if scheduling.refused:
            print(f"smhw sim: warning: {scheduling.refused}", file=sys.stderr, flush=True)
        print(server.path, flush=True)
        if not args.quiet:
            servos = ", ".join(f"{s.id}={s.model.name}" for s in bus.servos)
            faults = f", faults {spec.faults}" if spec.faults else ""
            where = f"{int(bus.baudrate)} bps on {server.path}"
            print(f"smhw sim: serving {servos} at {where}{faults}; Ctrl-C stops", file=sys.stderr, flush=True)
        server.serve_until_signalled()
    finally:
        scheduling.end()
        server.close()
    if not args.quiet:
        s = bus.stats
        print(
            f"smhw sim: stopped after {s.packets} packets ({s.corrupt_packets} corrupt), "
            f"{s.replies} replies; {server.lateness.summary()}",
            file=sys.stderr,
        )
    return 0


def run_models(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from smhw.servos import MODELS

    table = Table(title="Simulated servo models")
    for col in ("model", "protocol", "model number", "factory baud", "baud rates", "ticks/turn"):
        table.add_column(col)
    for m in MODELS.values():
        rates = sorted(set(m.baud_rates.values()))
        table.add_row(
            m.name,
            m.protocol,
            str(m.model_number),
            str(m.default_baud),
            ", ".join(_bps(r) for r in rates),
            f"{m.ticks_per_turn:g}",
        )
    Console().print(table)
    return 0


def _bps(rate: int) -> str:
    if rate % 1_000_000 == 0:
        return f"{rate // 1_000_000}M"
    if rate >= 100_000 and rate % 100_000 == 0:
        return f"{rate / 1_000_000:g}M"
    return str(rate)
