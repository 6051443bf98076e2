"""The puppet's buses: opening them (hardware URLs or the in-process simulator), and driving them in
lock-step, one thread per bus on hardware.

A :class:`Link` is one bus with the puppet's servos on it. :class:`LockStep` runs one phase of a
cycle (read, or write) on every link and waits for all of them: on hardware each link has its own
worker thread, so the wire time of several USB adapters overlaps; on the virtual clock the links
run one after the other from the same instant (:meth:`smhw.runtime.clock.Clock.sync`), which gives
the same timing as parallel buses and keeps every run identical.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

from smhw import protocol
from smhw.arguments import argument, on_command_line
from smhw.drivers import PortError, ServoBus, open_bus
from smhw.drivers.url import parse_bus_url
from smhw.errors import ConfigError
from smhw.runtime.clock import SPIN_S, Clock, MonotonicClock, VirtualClock
from smhw.runtime.config import Puppet, Servo, wrong_driver_message
from smhw.sim import SimBus
from smhw.sim.clock import VirtualClock as SimClock
from smhw.sim.config import BusSpec as SimBusSpec
from smhw.sim.config import ServoSpec as SimServoSpec
from smhw.sim.config import build_bus
from smhw.sim.faults import seed_number
from smhw.tomlconf import load as load_toml

T = TypeVar("T")

SIM_LATENCY_MS = 1.0
"""Adapter latency assumed on the simulator: a well set-up FTDI adapter (latency timer 1 ms)."""

BusTarget = str | ServoBus | SimBus
"""What a bus can be opened from: a URL, an open driver bus, or a simulated bus."""


@dataclass
class Link:
    """One bus of the puppet and the servos on it."""

    name: str
    bus: ServoBus
    servos: tuple[int, ...]
    """Indices of this bus's servos in the puppet's servo tuple (= the joint map's order)."""
    ids: tuple[int, ...]
    sim: SimBus | None = None
    retries: int = 1
    owns: bool = True
    """Close the bus when the runtime ends (False for a bus the caller opened)."""

    def close(self) -> None:
        if self.owns:
            self.bus.close()


def wire_time(puppet: Puppet, link: Link, nbytes: int, replies: int = 0) -> float:
    """Seconds that ``nbytes`` take on the bus at its baud rate, plus the Return Delay Time of each
    of ``replies`` servos (the configured one; with ``"keep"`` the servos' own, unknown here: 0)."""
    spec = puppet.buses[link.name]
    delay = spec.return_delay if isinstance(spec.return_delay, float) else 0.0
    return protocol.wire_time(nbytes, spec.baud) + replies * delay


def simulated_buses(
    puppet: Puppet,
    start_angles: Mapping[str, float] | None = None,
    *,
    faults: str | Mapping[str, str] | None = None,
    seed: int = 0,
) -> dict[str, SimBus]:
    """In-process simulated buses built from the puppet's servo map (``--bus sim``).

    Servos are configured as a set-up puppet has them (the config's baud rate, Return Delay Time
    0; a calibrated puppet's homing offsets and position limits in EEPROM, as ``smhw calibrate``
    leaves them) and start at ``start_angles`` (servo name -> servo angle, rad; default: the
    body's rest pose). ``faults`` is a fault SPEC for every bus, or one per bus name; a fault
    aimed at a servo ID that no bus it applies to has is an error (it would do nothing).
    """
    from smhw.calibration.eeprom import expected_registers
    from smhw.calibration.offsets import encoder_of
    from smhw.sim.faults import check_servo_ids

    if faults:
        check_servo_ids(
            faults,
            {name: [s.id for s in puppet.on_bus(name)] for name in puppet.buses},
            where=argument("faults"),
        )
    seed = seed_number(seed, argument("seed"))
    start_angles = _start_angles(puppet, start_angles)

    out: dict[str, SimBus] = {}
    for bus_name, spec in puppet.buses.items():
        members = puppet.on_bus(bus_name)
        servos = []
        for s in members:
            angle = start_angles.get(s.name, rest_angle(puppet, s))
            ticks = _inside(s, s.calibration.ticks(angle))  # the Present Position to start at
            registers = {s.model.roles["return_delay_time"]: 0}
            if puppet.calibrated:
                registers |= expected_registers(s.model, s.calibration)
                mode = s.model.registers.get("operating_mode")  # Dynamixel X: 3, position control
                encoder = encoder_of(s.model, mode.default if mode is not None else None)
                offset = s.model.role("homing_offset")
                ticks = encoder.shaft_reading(ticks, registers.get(offset.name, 0) if offset else 0)
            servos.append(SimServoSpec(s.id, s.model, position_ticks=ticks, registers=registers))
        spec_faults = faults.get(bus_name, "") if isinstance(faults, Mapping) else (faults or "")
        sim_spec = SimBusSpec(servos, baud=spec.baud, faults=spec_faults, seed=seed)
        out[bus_name] = build_bus(sim_spec, clock=SimClock(), name=bus_name)
    return out


def _buses() -> str:
    """The argument that gives the buses: ``buses`` of play/Session, ``--bus`` of a command."""
    return "--bus" if on_command_line() else "buses"


def _start_angles(puppet: Puppet, given: Mapping[str, float] | None) -> dict[str, float]:
    """``start_angles`` checked: servo names of the puppet, finite angles (rad)."""
    out: dict[str, float] = {}
    names = [s.name for s in puppet.servos]
    for name, angle in (given or {}).items():
        if name not in names:
            raise ConfigError(puppet.unknown_servo_message(name), key="start_angles")
        try:
            value = float(angle)
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            raise ConfigError(
                f"{name}: must be a finite servo angle in rad, not {angle!r}", key="start_angles"
            )
        out[name] = value
    return out


def rest_angle(puppet: Puppet, servo: Servo) -> float:
    """The servo angle of the body's rest pose."""
    total = 0.0
    for chain, joint, c in servo.joints:
        ch = puppet.body.chain(chain)
        total += c * ch.joints[ch.joint_index(joint)].rest
    return total


def _inside(servo: Servo, ticks: float) -> float:
    cal = servo.calibration
    return min(max(ticks, float(cal.range_min)), float(cal.range_max))


def open_links(puppet: Puppet, targets: Mapping[str, BusTarget]) -> list[Link]:
    """Open every bus of the puppet. ``targets`` maps each bus name to a URL, a bus or a SimBus.

    On failure the buses opened so far are closed again (no half-open state).
    """
    missing = [b for b in puppet.buses if b not in targets]
    if missing:
        how = (
            f"give --bus sim, --bus URL (one per bus, in config order) or --bus {missing[0]}=URL"
            if on_command_line()
            else f"buses must map every bus of the puppet ({', '.join(puppet.buses)}) to a URL, a bus or "
            "a SimBus (simulated_buses(puppet))"
        )
        raise ConfigError(
            f"no URL for bus {missing[0]!r}: {how}, or a url in [buses.{missing[0]}]", file=puppet.path
        )
    unknown = [b for b in targets if b not in puppet.buses]
    if unknown:
        raise ConfigError(
            f"unknown bus {unknown[0]!r}; the puppet's buses are {', '.join(puppet.buses)}",
            key=_buses(),
        )
    ports: dict[str, str] = {}
    for name in puppet.buses:
        target = targets[name]
        if isinstance(target, str) and not target.startswith("sim:"):
            port = parse_bus_url(target).port
            if port in ports:
                raise ConfigError(
                    f"buses {ports[port]!r} and {name!r} are both on {port}: each bus is a port of its own "
                    "(one adapter per chain of servos)",
                    key=_buses(),
                )
            ports[port] = name
    links: list[Link] = []
    try:
        for name, spec in puppet.buses.items():
            target = targets[name]
            sim: SimBus | None = None
            owns = True
            if isinstance(target, ServoBus):
                bus, owns = target, False
                sim = getattr(target, "sim", None)
            elif isinstance(target, SimBus):
                sim = target
                options: dict[str, Any] = {"retries": spec.retries}
                options["latency_ms"] = spec.latency_ms if spec.latency_ms is not None else SIM_LATENCY_MS
                bus = open_bus(target, **options)
            else:
                try:
                    bus = _open_url(name, target, spec.baud, spec.retries, spec.latency_ms)
                except PortError as exc:  # name the bus: a puppet with two adapters has two ports
                    message = f"bus {name!r}: {exc}"
                    if target == spec.url and puppet.path is not None:
                        raise load_toml(puppet.path).error(("buses", name, "url"), message) from exc
                    raise PortError(message, port=exc.port) from exc
                sim = getattr(bus, "sim", None)
            members = [i for i, s in enumerate(puppet.servos) if s.bus == name]
            if sim is None:
                config = puppet.path if isinstance(target, str) and target == spec.url else None
                _check_driver(name, bus, [puppet.servos[i] for i in members], target, owns, config)
            links.append(
                Link(
                    name,
                    bus,
                    tuple(members),
                    tuple(puppet.servos[i].id for i in members),
                    sim=sim,
                    retries=spec.retries,
                    owns=owns,
                )
            )
    except BaseException:
        for link in links:
            link.close()
        raise
    return links


def _check_driver(
    name: str, bus: ServoBus, servos: Sequence[Servo], target: object, owns: bool, config: Path | None
) -> None:
    """The config's servo models must be ones the URL's driver can talk to: a Feetech arm behind a
    ``dynamixel://`` URL would otherwise just "not answer", every servo of it. ``config``: the
    puppet file, when the URL came from its ``[buses.NAME] url``."""
    wrong = [(s.name, s.model) for s in servos if not bus.speaks(s.model)]
    if not wrong:
        return
    if owns:
        bus.close()
    message = wrong_driver_message(name, target, bus.protocol, wrong)
    if config is not None:
        raise load_toml(config).error(("buses", name, "url"), message)
    raise ConfigError(message, key=_buses())


def _open_url(name: str, url: str, baud: int, retries: int, latency_ms: float | None) -> ServoBus:
    parsed = parse_bus_url(url)
    options: dict[str, Any] = {"retries": retries}
    if latency_ms is not None:
        options["latency_ms"] = latency_ms
    in_url = dict(parsed.query)
    if "baud" in in_url:
        given = in_url["baud"]
        if given.strip().isdigit() and int(given) != baud:  # not a number: open_bus says what is allowed
            raise ConfigError(
                f"bus {name!r}: the URL says baud={in_url['baud']} but [buses.{name}] baud = {baud}; "
                f"drop baud= from the URL (the config's rate is used), or change [buses.{name}] baud",
                key=_buses(),
            )
    else:
        options["baud"] = baud
    if parsed.scheme == "sim":
        options.setdefault("latency_ms", SIM_LATENCY_MS)
    return open_bus(url, **options)


def clock_for(links: Sequence[Link], *, pace: float = 0.0, spin: float = SPIN_S) -> Clock:
    """The loop's clock: virtual if every bus is simulated in process, real time if none is
    (busy-waiting the last ``spin`` s before each deadline)."""
    sims = [link.sim for link in links]
    if all(s is not None for s in sims):
        clock = VirtualClock(max(s.clock.now() for s in sims if s is not None), pace=pace)
        for s in sims:
            assert s is not None
            if not isinstance(s.clock, SimClock):
                raise ConfigError(f"simulated bus {s.name!r} is not on a virtual clock")
            clock.attach(s.clock)
        return clock
    if any(s is not None for s in sims):
        raise ConfigError(
            "cannot mix simulated and hardware buses in one puppet: "
            + ("give --bus sim for all or none" if on_command_line() else "simulate all of them or none")
        )
    return MonotonicClock(spin)


@dataclass
class Outcome(Generic[T]):
    """What one phase gave on one link: a value, or the exception it raised."""

    value: T | None = None
    error: BaseException | None = None


class LockStep:
    """Runs a function on every link and waits for all: one worker thread per link if ``threaded``."""

    def __init__(self, links: Sequence[Link], clock: Clock, threaded: bool) -> None:
        self.links = list(links)
        self.clock = clock
        self.threaded = threaded and len(self.links) > 1
        self._jobs: list[queue.SimpleQueue[Callable[[], None] | None]] = []
        self._threads: list[threading.Thread] = []
        if self.threaded:
            for link in self.links:
                jobs: queue.SimpleQueue[Callable[[], None] | None] = queue.SimpleQueue()
                t = threading.Thread(target=_work, args=(jobs,), name=f"smhw-bus-{link.name}", daemon=True)
                t.start()
                self._jobs.append(jobs)
                self._threads.append(t)

    def thread_ids(self) -> list[int]:
        """The Linux thread ids of the bus workers (none when not threaded)."""
        return [t.native_id for t in self._threads if t.native_id is not None]

    def run(self, fn: Callable[[Link], T]) -> list[Outcome[T]]:
        """``fn(link)`` on every link; never raises, each outcome holds the value or the error."""
        if not self.threaded:
            self.clock.sync()
            return [_outcome(fn, link) for link in self.links]
        outcomes: list[Outcome[T]] = [Outcome() for _ in self.links]
        done = threading.Semaphore(0)
        for jobs, link, out in zip(self._jobs, self.links, outcomes, strict=True):

            def job(link: Link = link, out: Outcome[T] = out) -> None:
                try:
                    got = _outcome(fn, link)
                    out.value, out.error = got.value, got.error
                finally:
                    done.release()

            jobs.put(job)
        for _ in self.links:
            done.acquire()
        return outcomes

    def close(self) -> None:
        for jobs in self._jobs:
            jobs.put(None)
        for t in self._threads:
            t.join(timeout=5.0)
        self._jobs.clear()
        self._threads.clear()


def _outcome(fn: Callable[[Link], T], link: Link) -> Outcome[T]:
    try:
        return Outcome(fn(link))
    except Exception as exc:  # reported to the loop, which decides; never kills a worker
        return Outcome(error=exc)


def _work(jobs: queue.SimpleQueue[Callable[[], None] | None]) -> None:
    while True:
        job = jobs.get()
        if job is None:
            return
        job()
