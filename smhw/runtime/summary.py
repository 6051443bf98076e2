"""The end-of-run summary: one paragraph of totals, a table per servo, the faults."""

from __future__ import annotations

import math

from rich import box
from rich.console import Console
from rich.table import Table

from smhw.runtime.session import PlayResult
from smhw.runtime.watchdog import fault_lines

REASONS = {
    "finished": "the show finished",
    "interrupted": "interrupted",
    "fault": "stopped by the watchdog",
    "recording": "stopped: the recording could not be written",
    "error": "stopped by an error",
}
POLICIES = {
    "rest": "ramped to rest, torque off",
    "hold": "holding the last pose",
    "off": "torque off at once",
}


BUSY_HOST = 0.01
"""Overruns (fraction of cycles) above which a show on hardware at normal priority is told about
real-time priority: 1 %, above what a quiet host gives (bench/RESULTS.md)."""


def _ending(result: PlayResult) -> str:
    """How the run ended, as it happened: a policy is only claimed as far as it was carried out."""
    if result.policy == "hold":
        return POLICIES["hold"]
    left = result.torque_on_at_end
    count = f"{len(left)} of {len(result.servos)} servos"
    if result.policy == "off":
        return f"[red bold]torque off at once, NOT acknowledged by {count}[/]" if left else POLICIES["off"]
    ramp = (
        "ramp to rest cut short (no servo left in the show: all failed)"
        if result.ramp_cut
        else "ramped to rest"
    )
    return f"{ramp}; [red bold]torque off NOT acknowledged by {count}[/]" if left else f"{ramp}, torque off"


def _late(result: PlayResult) -> str:
    """A Ctrl-C (SIGTERM, hang-up) that came once the show had stopped: it did not stop the show,
    but the run was interrupted (exit 130), and the ending says whether the ramp went on."""
    if result.reason == "interrupted":
        return ""
    if result.interrupted_in == "ramp-out":
        return "; interrupted during the ramp to rest"
    if result.interrupted_in == "done":
        return "; interrupted after its end"
    return "" if result.interrupted_in is None else "; interrupted too"


def _retries(result: PlayResult) -> str:
    """The bus's retries in one phrase: a cable or a baud at its edge shows here first. The total
    is the exchanges tried again (each once); the kinds are the servos' own failed replies."""
    retries = result.exchanges_retried
    if not retries:
        return "no exchange tried again"
    timeouts = sum(s.timeouts for s in result.servos)
    corrupt = sum(s.corrupt for s in result.servos)
    return f"exchanges tried again {retries} (no reply {timeouts}, corrupt reply {corrupt})"


def _wire_bound(result: PlayResult) -> list[str]:
    """The buses the start-up wire-budget check (``checks.check_wire_budget``) warned about, named
    as its messages name them (``bus 'main'``)."""
    return [f"bus {f.wire_bound!r}" for f in result.findings if f.wire_bound is not None]


def _startup_warnings(result: PlayResult) -> str:
    """The start-up warnings as a count: their full text was logged before the show (Session.start),
    where the operator can still stop it; printing it again here only doubled every warning."""
    n = len(result.findings)
    return f", start-up warnings {n} (printed before the show)" if n else ""


def print_summary(result: PlayResult, console: Console) -> None:
    """Totals, the faults, then every servo: worst tracking error, clamps, missed reads, fault."""
    t = result.timing
    ms = 1000.0
    where = (
        f"at t = {result.show_time:.2f} s of {result.duration:.2f} s"
        if result.show_started
        else f"during the ramp in, before the show ({result.duration:.2f} s) began"
    )
    lines = [
        f"[bold]{result.puppet}[/bold]: {REASONS[result.reason]} {where}{_late(result)}; {_ending(result)}",
        f"{t.cycles} cycles at {1 / t.period:g} Hz (ramp in {result.ramp_in:.2f} s) in {result.wall:.2f} s "
        f"of wall time; {'on the virtual clock (simulated wire and servo time): ' if result.virtual else ''}"
        f"overruns {t.overruns} ({100 * t.overrun_fraction:.2f} %"
        + (f", {t.skipped} deadlines skipped), " if t.skipped else "), ")
        + f"period error p50 {t.p50_error * ms:.3f} ms, p99 {t.p99_error * ms:.3f} ms, "
        f"worst {t.max_error * ms:.3f} ms; work per cycle mean {t.mean_work * ms:.2f} ms, "
        f"max {t.max_work * ms:.2f} ms"
        + (f"; real-time priority {result.priority} (SCHED_FIFO)" if result.priority else ""),
        f"faults {len(result.faults)}, clamped goals {result.clamps}, "
        f"{_retries(result)}"
        + _startup_warnings(result)
        + (f", slow reads postponed {result.slow_postponed} times" if result.slow_postponed else "")
        + (f", recording {result.recording} ({result.rows} rows)" if result.recording else ""),
    ]
    for line in lines:
        console.print(line)
    if result.torque_on_at_end and result.policy != "hold":
        names = ", ".join(result.torque_on_at_end)
        console.print(f"[red bold]torque off NOT acknowledged by: {names}: switch their power off[/]")
    if result.recording_error:
        console.print(f"[red bold]recording:[/] {result.recording_error}")
    if result.priority_refused:
        refused = result.priority_refused
        console.print(f"[yellow]warning:[/] {refused}; the show ran with the normal scheduler")
    asked = result.priority or result.priority_refused  # already asked for: nothing to suggest
    retried = result.exchanges_retried
    slow_buses = _wire_bound(result)
    if slow_buses and t.overrun_fraction > BUSY_HOST:  # the wire, not the CPU: no priority helps
        console.print(
            f"[yellow]hint:[/] {100 * t.overrun_fraction:.1f} % of the deadlines were missed: "
            f"{' and '.join(slow_buses)} {'is' if len(slow_buses) == 1 else 'are'} too slow for "
            f"{1 / t.period:g} Hz (its start-up warning, printed before the show: the position read "
            "and goal write take most of the period on the wire); raise the baud rate (\\[buses.NAME] "
            "baud, written to the servos by smhw setup-motors), split them over more buses, or lower "
            "the rate (--rate, runtime.rate)"
        )
    elif not result.virtual and t.overrun_fraction > BUSY_HOST and 2 * retried >= t.overruns:
        console.print(  # a retry first waits out a reply timeout: the bus, not the CPU, is late
            f"[yellow]hint:[/] {100 * t.overrun_fraction:.1f} % of the deadlines were missed, and "
            f"exchanges were tried again {retried} times: each retry first waits out a reply "
            "timeout; check the cable, connectors, power and baud rate (smhw doctor --port ...)"
        )
    elif not result.virtual and not asked and t.overrun_fraction > BUSY_HOST:
        console.print(
            f"[yellow]hint:[/] {100 * t.overrun_fraction:.1f} % of the deadlines were missed; if other "
            "programs want the CPU, --priority 50 (runtime.priority) runs the loop at real-time "
            "priority (docs/runtime.md, 'Real-time priority')"
        )
    for line in fault_lines(result.faults):
        console.print(f"[red]fault:[/] {line}")
    wide = console.width >= 110
    faults = any(s.fault for s in result.servos)
    table = Table(  # compact, so that 80 columns hold every figure (a terminal's default width)
        title="Servos: worst tracking error |measured - goal| (°), goals clamped to the safe range or "
        "to the speed limit, position reads missed, exchanges tried again",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    columns = [
        "servo", *(["joint"] if wide else []), "bus:id", "track °", "range", "speed", "missed", "retries",
        *(["fault"] if faults else []),
    ]  # fmt: skip
    for col in columns:
        left = col in ("servo", "joint", "fault")
        table.add_column(col, justify="left" if left else "right", no_wrap=col not in ("joint", "fault"))
    for s in result.servos:
        joint = [s.joints[0] + (f" +{len(s.joints) - 1}" if len(s.joints) > 1 else "")] if wide else []
        table.add_row(
            s.name,
            *joint,
            f"{s.bus}:{s.id}",
            f"{math.degrees(s.worst_tracking):.2f}",
            str(s.range_clamps),
            str(s.velocity_clamps),
            str(s.missed_reads),
            str(s.retries),
            *([s.fault.cause if s.fault else ""] if faults else []),
        )
    console.print(table)
