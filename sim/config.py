"""Describing a simulated bus: ``--servo ID=MODEL`` arguments and TOML config files.

Both produce a :class:`BusSpec`, which :func:`build_bus` turns into a :class:`SimBus`. Every
mistake is a :class:`~smhw.errors.ConfigError` that names the file, line and key (or the
argument) and says what is allowed. The file format (docs/sim.md)::

    baud = 1000000            # bps; default: the servos' factory rate
    seed = 7                  # for the faults
    faults = "drop:0.01"      # SPEC, see smhw.sim.faults

    [[servo]]
    id = 1
    model = "xl430-w250"
    position = 3.1416         # rad (control-table scale, so 0 rad is tick 0); or position_ticks
    voltage = 11.1            # V supply; default: the model's nominal voltage
    registers = { return_delay_time = 0, homing_offset = -300 }
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import Field

from smhw.errors import ConfigError
from smhw.servos import MODEL_NAMES, ServoModel, UnknownRegisterError, get_model
from smhw.sim.bus import SimBus
from smhw.sim.clock import Clock
from smhw.sim.faults import FaultPlan, check_servo_ids, parse_spec
from smhw.sim.servo import SimSettingError, make_servo, start_ticks
from smhw.tomlconf import KeyPath, Table, TomlFile, load

FAMILY = {
    "dxl2": "Dynamixel Protocol 2.0",
    "dxl1": "Dynamixel Protocol 1.0",
    "sts": "Feetech",
    "scs": "Feetech",
}
MAX_ID = {"dxl2": 252, "dxl1": 253, "sts": 253, "scs": 253}


@dataclass
class ServoSpec:
    id: int
    model: ServoModel
    position_ticks: float | None = None
    voltage: float | None = None
    registers: dict[str, int] = field(default_factory=dict)


@dataclass
class BusSpec:
    servos: list[ServoSpec]
    baud: int | None = None
    faults: str = ""
    seed: int = 0
    faults_at: Callable[[str], ConfigError] | None = field(default=None, compare=False, repr=False)
    """Where ``faults`` was written (a message to a ConfigError naming the config file and line),
    when it came from a file."""


# -- the TOML file --------------------------------------------------------------------------------


class _ServoEntry(Table):
    id: int = Field(ge=0, le=253)
    model: str
    position: float | None = Field(default=None, allow_inf_nan=False)  # a finite number, or file:line
    position_ticks: int | None = None
    voltage: float | None = Field(default=None, gt=0, le=30, allow_inf_nan=False)
    registers: dict[str, int] = Field(default_factory=dict)


class _SimFile(Table):
    version: int = Field(default=1, ge=1, le=1)
    baud: int | None = Field(default=None, gt=0)
    seed: int = 0
    faults: str = ""
    servo: list[_ServoEntry] = Field(min_length=1)


def load_config(path: str | Path) -> BusSpec:
    """Read and check a sim config file."""
    f = load(path)
    if "servo" not in f.data and ("servos" in f.data or "buses" in f.data):
        key = "servos" if "servos" in f.data else "buses"
        raise f.error(
            (key,),
            "this is a puppet config, not a simulated bus: serve one of its buses with "
            f"smhw sim serve --puppet {f.path} [--bus NAME] (docs/sim.md)",
        )
    data = f.validate(_SimFile)
    try:
        parse_spec(data.faults, where="faults")
    except ConfigError as exc:
        raise f.error(("faults",), exc.reason) from None
    servos = []
    for i, entry in enumerate(data.servo):
        servos.append(_servo_from_entry(f, i, entry))
    spec = BusSpec(servos, data.baud, data.faults, data.seed, lambda m: f.error(("faults",), m))
    check_bus(spec, f.error)
    return spec


def _servo_from_entry(f: TomlFile, i: int, entry: _ServoEntry) -> ServoSpec:
    try:
        model = get_model(entry.model)
    except ConfigError as exc:
        raise f.error(("servo", i, "model"), exc.reason) from None
    ticks: float | None = None
    if entry.position is not None or entry.position_ticks is not None:
        key = "position" if entry.position is not None else "position_ticks"
        try:
            ticks = start_ticks(model, entry.position, entry.position_ticks)  # the API's rule
        except SimSettingError as exc:
            raise f.error(("servo", i, key), str(exc)) from None
    registers = {}
    for name, value in entry.registers.items():
        try:
            registers[name] = check_register(model, name, value)
        except ConfigError as exc:
            raise f.error(("servo", i, "registers", name), exc.reason) from None
    return ServoSpec(entry.id, model, ticks, entry.voltage, registers)


def check_register(model: ServoModel, name: str, value: int) -> int:
    """A register override must exist, be writable and be within the register's range."""
    try:
        reg = model.register(name)
    except UnknownRegisterError as exc:
        raise ConfigError(str(exc)) from None
    if not reg.writable:
        raise ConfigError(f"{model.name} register {name} is read-only")
    if (reg.min is not None and value < reg.min) or (reg.max is not None and value > reg.max):
        raise ConfigError(f"{model.name} {name} must be within {reg.min}..{reg.max}, not {value}")
    try:
        reg.to_raw(value)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return value


Locate = Callable[[KeyPath, str], ConfigError]
"""Turns a key path and a message into a ConfigError with file and line (``TomlFile.error``)."""


def check_bus(spec: BusSpec, locate: Locate | None = None) -> None:
    """One protocol per bus, unique IDs in range, a baud rate every servo can run at."""

    def fail(i: int, key: str, message: str) -> ConfigError:
        if locate is not None:
            return locate(("servo", i, key), message)
        s = spec.servos[i]
        return ConfigError(message, key=f"--servo {s.id}={s.model.name}")

    first = spec.servos[0].model
    seen: set[int] = set()
    for i, s in enumerate(spec.servos):
        if FAMILY[s.model.protocol] != FAMILY[first.protocol]:
            raise fail(
                i,
                "model",
                f"{s.model.name} speaks {FAMILY[s.model.protocol]} but {first.name} speaks "
                f"{FAMILY[first.protocol]}; one bus carries one protocol",
            )
        if not 0 <= s.id <= MAX_ID[s.model.protocol]:
            raise fail(i, "id", f"ID {s.id} is outside 0..{MAX_ID[s.model.protocol]} for {s.model.name}")
        if s.id in seen:
            raise fail(i, "id", f"ID {s.id} is used twice on one bus")
        seen.add(s.id)
    baud_error = (
        (lambda m: locate(("baud",), m)) if locate is not None else (lambda m: ConfigError(m, key="--baud"))
    )
    configured = [s for s in spec.servos if s.model.roles["baud_rate"] not in s.registers]
    if spec.baud is not None:
        for s in configured:
            try:
                s.model.baud_value(spec.baud)
            except ValueError as exc:
                raise baud_error(str(exc)) from None
    elif len({s.model.default_baud for s in configured}) > 1:
        detail = ", ".join(f"{s.model.name} {s.model.default_baud}" for s in configured)
        raise baud_error(f"the servos start at different baud rates ({detail}); choose one")


# -- command-line arguments -----------------------------------------------------------------------

_SERVO_ARG = re.compile(r"^\s*(\d+)\s*=\s*([A-Za-z0-9\-]+)\s*$")


def parse_servo_arg(text: str) -> ServoSpec:
    """``ID=MODEL`` (e.g. ``1=xl430-w250``)."""
    where = f"--servo {text}"
    m = _SERVO_ARG.match(text)
    if not m:
        raise ConfigError(
            f"expected ID=MODEL, e.g. 1=xl430-w250; models: {', '.join(MODEL_NAMES)}", key=where
        )
    try:
        model = get_model(m.group(2))
    except ConfigError as exc:
        raise ConfigError(exc.reason, key=where) from None
    return ServoSpec(int(m.group(1)), model)


def spec_from_args(
    servo_args: Sequence[str],
    config: str | Path | None = None,
    baud: int | None = None,
    faults: str | None = None,
    seed: int | None = None,
) -> BusSpec:
    """Combine a config file (if any) with command-line servos and overrides."""
    spec = load_config(config) if config is not None else BusSpec([])
    spec.servos += [parse_servo_arg(a) for a in servo_args]
    if not spec.servos:
        raise ConfigError(
            f"no servos: give --servo ID=MODEL (models: {', '.join(MODEL_NAMES)}) or --config FILE",
            key="--servo",
        )
    if baud is not None:
        spec.baud = baud
    if faults is not None:
        parse_spec(faults)
        spec.faults = faults
        spec.faults_at = None
    if seed is not None:
        spec.seed = seed
    check_bus(spec)
    _check_fault_targets(spec, "sim", "--faults" if faults is not None else "faults")
    return spec


def _check_fault_targets(spec: BusSpec, name: str, where: str) -> None:
    """:func:`check_servo_ids` for the spec's one bus, at the config file's line when the faults
    came from one (the servos may come from the file and the command line)."""
    try:
        check_servo_ids(spec.faults, {name: [s.id for s in spec.servos]}, where=where)
    except ConfigError as exc:
        if spec.faults_at is None:
            raise
        raise spec.faults_at(exc.reason) from None


# -- building it ----------------------------------------------------------------------------------


def build_bus(spec: BusSpec, clock: Clock | None = None, name: str = "sim") -> SimBus:
    """The bus a checked :class:`BusSpec` describes (its faults must name servos it has: a fault
    on a missing ID would silently do nothing)."""
    _check_fault_targets(spec, name, "faults")
    servos = []
    for s in spec.servos:
        registers = dict(s.registers)
        baud_name = s.model.roles["baud_rate"]
        if spec.baud is not None and baud_name not in registers:
            registers[baud_name] = s.model.baud_value(spec.baud)
        servos.append(
            make_servo(s.model, s.id, position_ticks=s.position_ticks, voltage=s.voltage, registers=registers)
        )
    bus = SimBus(
        servos, baudrate=spec.baud, faults=FaultPlan.parse(spec.faults, spec.seed), clock=clock, name=name
    )
    return bus
