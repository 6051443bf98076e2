"""Puppet configs: the model's body, the buses, the servo map, calibration and runtime settings.

A puppet file is a body file (``smhw.model.config.BodySpec``: chains written out, or taken from
``base = "human.toml"``) with four more tables (docs/runtime.md)::

    [buses.right]                  # one table per serial chain
    url = "dynamixel:///dev/ttyUSB0"   # optional: --bus sim / --bus URL choose at run time
    baud = 1_000_000

    [servos.r_elbow]               # one table per servo, named as you like
    bus = "right"
    id = 4
    model = "xm430-w350"
    joint = "right_arm.elbow_flex"           # one model joint ...
    # joints = { "right_hand.index_mcp_flex" = 1.0, "right_hand.index_pip" = 0.75 }   # ... or a coupling
    max_velocity = 4.0             # rad/s of the servo; default: the model's no-load speed

    [calibration.r_elbow]          # optional, until `smhw calibrate` writes the calibration file
    direction = -1

    [runtime]
    rate = 100                     # Hz, bus cycles
    stop = "rest"                  # rest | hold | off

Every mistake is a :class:`~smhw.errors.ConfigError` naming file, line and key, raised before any
bus is opened.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, ValidationError

from smhw.bundled import resolve_config
from smhw.calibration.data import (
    Calibration,
    Direction,
    ServoCalibration,
    default_path,
    range_overlap_problem,
    require_servos,
)
from smhw.calibration.data import load as load_calibration
from smhw.errors import ConfigError
from smhw.model.chains import Body
from smhw.model.config import BodySpec, build_body
from smhw.realtime import PRIORITY_MAX
from smhw.runtime.clock import SPIN_S
from smhw.servos import MODEL_NAMES, ServoModel, get_model
from smhw.sim.config import BusSpec as SimBusSpec
from smhw.sim.config import ServoSpec as SimServoSpec
from smhw.sim.config import check_bus
from smhw.textsource import suggest
from smhw.tomlconf import KeyPath, Table, TomlFile, load

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Policy = Literal["rest", "hold", "off"]
"""What the puppet does when a show ends or stops: ramp to the rest pose then torque off; keep
holding the last pose with torque on; torque off at once."""


class BusSpec(Table):
    """One serial chain of servos."""

    url: str | None = None
    """Bus URL (``dynamixel:///dev/ttyUSB0``); ``smhw play --bus`` overrides it."""
    baud: Annotated[int, Field(gt=0)] = 1_000_000
    retries: Annotated[int, Field(ge=0, le=5)] = 1
    """Extra tries of a lost reply within one cycle (more costs the cycle's deadline)."""
    latency_ms: Annotated[float, Field(ge=0, le=100)] | None = None
    """USB adapter latency allowed in reply deadlines (default: the driver's; 1 ms on the simulator)."""
    return_delay: Annotated[float, Field(ge=0, le=508e-6, allow_inf_nan=False)] | Literal["keep"] = 0.0
    """Return Delay Time (s) set on this bus's servos at start where it differs (0 to 508e-6, in
    2 µs steps); "keep" leaves the servos' own (smhw.runtime.settings)."""


class ServoSpec(Table):
    """One servo of the servo map: where it is and which model joints it drives."""

    bus: str
    id: Annotated[int, Field(ge=0, le=253)]
    model: str
    joint: str | None = None
    """``"<chain>.<joint>"``: the servo angle is that joint's angle."""
    joints: dict[str, Annotated[float, Field(allow_inf_nan=False)]] | None = None
    """Coupling ``{"<chain>.<joint>" = c}``: servo angle = sum of c x joint angle (a tendon finger)."""
    max_velocity: Positive | None = None
    """rad/s of the servo angle; goals that would move faster are clamped. Default: the model's
    no-load speed."""


class CalibrationSpec(Table):
    """A calibration written in the puppet file (fields of ``smhw.calibration.data.ServoCalibration``);
    missing fields take the uncalibrated defaults (mid-range is angle 0, direction +1, full range)."""

    homing_offset: int | None = None
    direction: Direction | None = None
    range_min: int | None = None
    range_max: int | None = None
    reference_ticks: int | None = None
    reference_angle: Annotated[float, Field(allow_inf_nan=False)] | None = None


class WatchdogSpec(Table):
    """When a servo counts as failed (checked every cycle; slow registers every ``slow_every``)."""

    missed_cycles: Annotated[int, Field(ge=1, le=1000)] = 5
    """Consecutive cycles without a position reply after which a servo has stopped answering."""
    max_temperature: Annotated[float, Field(gt=0, le=150)] | None = None
    """°C; default: the servo's Temperature Limit minus 5 °C (before its own shutdown)."""
    min_voltage: Positive | None = None
    """V; default: the servo's Min Voltage Limit."""
    max_voltage: Positive | None = None
    """V; default: the servo's Max Voltage Limit."""
    on_fault: Literal["stop", "continue"] = "stop"
    """stop: the whole puppet follows ``runtime.fault``; continue: the failed servo is turned off and
    left out, the rest of the show goes on."""


RATE_MIN, RATE_MAX = 1.0, 2000.0
"""Hz: the cycle rates a show may run at (``runtime.rate``, ``--rate``). Below 1 Hz a ramp or a
target is one cycle long and the summary cannot say what the puppet did; above 2 kHz no serial
bus answers in a period."""


class RuntimeSpec(Table):
    rate: Annotated[float, Field(ge=RATE_MIN, le=RATE_MAX, allow_inf_nan=False)] = 100.0
    """Bus cycles per second (the model integrates at its own rate in between)."""
    slow_every: Annotated[int, Field(ge=1, le=10_000)] = 10
    """Read voltage, temperature and torque state every this many cycles."""
    spin: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = SPIN_S
    """s: on hardware, busy-wait this long before each deadline instead of sleeping (a sleep can
    wake late); a value of at least the period never sleeps, at the cost of a CPU core."""
    priority: Annotated[int, Field(ge=0, le=PRIORITY_MAX)] = 0
    """Linux real-time priority (SCHED_FIFO, 1-99) of the loop and its bus threads during a show
    on hardware; 0: the normal scheduler. Needs root or an rtprio limit; when refused the show
    runs with the normal scheduler and the summary says so (docs/runtime.md)."""
    ramp_time: Positive = 1.0
    """s: shortest ramp from the present pose to the show's start pose, and to the rest pose."""
    ramp_speed: Positive = 1.0
    """rad/s: peak servo speed of a ramp (long moves take longer than ramp_time)."""
    start_tolerance: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.05
    """rad: how far outside its safe range a servo may be at start (it is pulled in); further is an error."""
    stop: Policy = "rest"
    """What happens when the show ends or is stopped (Ctrl-C)."""
    fault: Policy = "rest"
    """What happens when the watchdog stops the show."""
    watchdog: WatchdogSpec = WatchdogSpec()


class PuppetSpec(BodySpec):
    """A puppet file: a body plus buses, servo map, calibration and runtime settings."""

    name: Annotated[str, Field(min_length=1)]
    """Names the puppet in messages and its calibration file (``calibration/NAME.toml``).
    Required: a default would give every unnamed puppet one shared calibration file."""
    buses: dict[str, BusSpec] = Field(min_length=1)
    servos: dict[str, ServoSpec] = Field(min_length=1)
    calibration: dict[str, CalibrationSpec] = Field(default_factory=dict)
    runtime: RuntimeSpec = RuntimeSpec()


@dataclass(frozen=True)
class Servo:
    """One servo of the puppet, resolved against the body and its calibration."""

    name: str
    bus: str
    id: int
    model: ServoModel
    joints: tuple[tuple[str, str, float], ...]
    """(chain, joint, coefficient) for each model joint it drives."""
    calibration: ServoCalibration
    max_velocity: float
    """rad/s of the servo angle."""

    @property
    def label(self) -> str:
        """How messages name it: servo name, joints, bus and ID."""
        joints = " + ".join(
            f"{c:g}·{ch}.{j}" if len(self.joints) > 1 else f"{ch}.{j}" for ch, j, c in self.joints
        )
        return f"{self.name} ({joints}; bus {self.bus!r}, id {self.id})"


@dataclass(frozen=True)
class Puppet:
    """A loaded puppet config: everything the runtime needs, checked."""

    name: str
    path: Path
    body: Body
    buses: dict[str, BusSpec]
    servos: tuple[Servo, ...]
    runtime: RuntimeSpec
    calibration_source: str
    """Where the calibration came from: a file path, ``"config"`` or ``"default"``."""

    def servo(self, name: str) -> Servo:
        for s in self.servos:
            if s.name == name:
                return s
        raise KeyError(name)

    def unknown_servo_message(self, name: str) -> str:
        """The message for a servo name this puppet lacks, the one text wherever a name is given
        (a check's read, ``start_angles``, a calibration steps file): the closest names, else all."""
        hint = suggest(str(name), [s.name for s in self.servos], "its servos")
        return f"{self.name} has no servo {name!r}; {hint}"

    def on_bus(self, bus: str) -> tuple[Servo, ...]:
        return tuple(s for s in self.servos if s.bus == bus)

    @property
    def calibrated(self) -> bool:
        return self.calibration_source != "default"


def load_puppet(path: str | Path, *, calibration: str | Path | None = None) -> Puppet:
    """Read and check a puppet config.

    The calibration comes from ``calibration`` (a file written by ``smhw calibrate``), else from
    the puppet's default calibration file (``smhw.calibration.data.default_path``) if it exists,
    else from the ``[calibration]`` tables of the config, else the uncalibrated default.
    ``path`` is a file or the name of a bundled config (``"signer"``, ``smhw configs``).
    """
    file = load(resolve_config(path))
    if "buses" not in file.data and "servos" not in file.data:
        raise file.error(
            ("servos",),
            "this is a body config, not a puppet: a puppet config adds [buses.NAME] and [servos.NAME] "
            "tables (docs/runtime.md)",
        )
    require_name(file)
    spec = file.validate(PuppetSpec)
    body = build_body(file, spec)
    _check_buses(file, spec)
    cal_source, cal_file = _calibration_source(spec.name, calibration)
    if cal_file is not None:
        expected = {name: (s.bus, s.id, get_model(s.model).name) for name, s in spec.servos.items()}
        require_servos(cal_file, expected, cal_source, spec.name)
    servos = tuple(_servo(file, spec, body, name, s, cal_file, cal_source) for name, s in spec.servos.items())
    _check_joints_driven_once(file, spec, servos)
    return Puppet(
        name=spec.name,
        path=file.path,
        body=body,
        buses=dict(spec.buses),
        servos=servos,
        runtime=spec.runtime,
        calibration_source=cal_source
        if cal_file is not None
        else ("config" if spec.calibration else "default"),
    )


def require_name(file: TomlFile) -> None:
    """A puppet config must say ``name = "..."``; the error suggests one from the file's name."""
    if "name" in file.data:
        return
    suggested = "".join(c if c.isalnum() else "_" for c in file.path.stem).strip("_") or "my_puppet"
    raise file.error(
        ("name",),
        f'a puppet config needs a name, e.g. name = "{suggested}" at the top: it names the puppet in '
        "messages and its calibration file (calibration/NAME.toml), which every unnamed puppet "
        "would otherwise share",
    )


def _check_buses(file: TomlFile, spec: PuppetSpec) -> None:
    names = list(spec.buses)
    for name, s in spec.servos.items():
        if s.bus not in spec.buses:
            raise file.error(
                ("servos", name, "bus"), f"unknown bus {s.bus!r}; the buses are {', '.join(names)}"
            )
        if s.model.strip().lower() not in MODEL_NAMES:
            raise file.error(
                ("servos", name, "model"), f"unknown servo model {s.model!r}; known: {', '.join(MODEL_NAMES)}"
            )
    for bus, bspec in spec.buses.items():
        members = [(name, s) for name, s in spec.servos.items() if s.bus == bus]
        if not members:
            raise file.error(("buses", bus), "no servo is on this bus; remove it or give it servos")
        if bspec.url is not None:
            problem = url_driver_problem(bus, bspec.url, [(n, get_model(s.model)) for n, s in members])
            if problem is not None:
                raise file.error(("buses", bus, "url"), problem)
        sim_spec = SimBusSpec([SimServoSpec(s.id, get_model(s.model)) for _, s in members], baud=bspec.baud)

        def locate(
            key: KeyPath, message: str, members: list[tuple[str, ServoSpec]] = members, bus: str = bus
        ) -> ConfigError:
            if key and key[0] == "servo":
                i = int(key[1])
                name, s = members[i]
                if key[2] == "id":
                    clash = [n for n, o in members[:i] if o.id == s.id]
                    if clash:
                        message = (
                            f"ID {s.id} on bus {s.bus!r} is already servo {clash[0]!r}'s: "
                            "IDs must be unique on a bus"
                        )
                return file.error(("servos", name, str(key[2])), message)
            return file.error(("buses", bus, *[str(k) for k in key]), message)

        check_bus(sim_spec, locate)


SPEAKS = {
    "dxl2": "Dynamixel protocol 2.0",
    "dxl1": "Dynamixel protocol 1.0",
    "sts": "Feetech",
    "scs": "Feetech",
}
"""What each servo protocol is, in messages (the two Feetech families share one driver)."""
URL_FOR = {
    "dxl2": "a dynamixel:// URL (protocol 2 is its default: no ?protocol=1)",
    "dxl1": "a dynamixel:// URL with ?protocol=1",
    "sts": "a feetech:// URL",
    "scs": "a feetech:// URL",
}
"""The bus URL that talks to each servo protocol, in messages."""


def url_driver_problem(bus: str, url: str, servos: Sequence[tuple[str, ServoModel]]) -> str | None:
    """Why the built-in driver a bus URL names cannot talk to the bus's servo models, or None.

    Checked before the port is opened, so that a Feetech arm behind ``dynamixel://`` is named as
    such even when the port does not exist. URLs of other drivers (plugins, ``sim``) are left to
    the driver's own check once the bus is open (``smhw.runtime.buses``)."""
    from smhw.drivers.url import BusUrlError, parse_bus_url

    try:
        parsed = parse_bus_url(url)
    except BusUrlError:
        return None  # opening it says what is wrong with the URL
    if parsed.scheme == "dynamixel":
        speaks = "dxl1" if dict(parsed.query).get("protocol", "2").strip() == "1" else "dxl2"
    elif parsed.scheme == "feetech":
        speaks = "sts"
    else:
        return None
    wrong = [(name, m) for name, m in servos if SPEAKS[m.protocol] != SPEAKS[speaks]]
    return wrong_driver_message(bus, url, speaks, wrong) if wrong else None


def wrong_driver_message(
    bus: str, target: object, speaks: str, wrong: Sequence[tuple[str, ServoModel]]
) -> str:
    """Why ``target`` (a URL or an open bus, whose driver speaks protocol ``speaks``) cannot talk
    to the ``wrong`` (name, model) servos of ``bus``, and the URL to give instead."""
    by_model: dict[str, list[str]] = {}
    for name, m in wrong:
        by_model.setdefault(m.name, []).append(name)
    who = ", ".join(f"{', '.join(names)} ({model})" for model, names in by_model.items())
    protocol = wrong[0][1].protocol  # one family per bus (checked when the config was loaded)
    return (
        f"bus {bus!r}: {who} speak {SPEAKS[protocol]}, which {target} ({SPEAKS[speaks]}) cannot talk "
        f"to; give {URL_FOR[protocol]}"
    )


def device_url(bus: str, path: str, servos: Sequence[ServoModel]) -> str:
    """The bus URL of a bare device path (``/dev/ttyUSB0``, ``COM3``) for a bus of these servo
    models: the driver and protocol their models speak (one family per bus, checked at load)."""
    from smhw.servos import PROTOCOL_FAMILY

    protocol = servos[0].protocol
    return f"{PROTOCOL_FAMILY[protocol]}://{path}" + ("?protocol=1" if protocol == "dxl1" else "")


def _calibration_source(puppet: str, given: str | Path | None) -> tuple[str, Calibration | None]:
    if given is not None:
        return str(given), load_calibration(given)
    default = default_path(puppet)
    if default.exists():
        return str(default), load_calibration(default)
    return "default", None


def _servo(
    file: TomlFile,
    spec: PuppetSpec,
    body: Body,
    name: str,
    s: ServoSpec,
    cal_file: Calibration | None,
    cal_source: str,
) -> Servo:
    where: KeyPath = ("servos", name)
    model = get_model(s.model)
    if (s.joint is None) == (s.joints is None):
        raise file.error(
            where, 'give exactly one of joint = "<chain>.<joint>" or joints = { "<chain>.<joint>" = c, ... }'
        )
    coupling = {s.joint: 1.0} if s.joint is not None else dict(s.joints or {})
    if not coupling:
        raise file.error([*where, "joints"], "a coupling needs at least one joint")
    joints = []
    for full, c in coupling.items():
        key: KeyPath = [*where, "joint"] if s.joint is not None else [*where, "joints", full]
        chain, joint = _resolve_joint(file, key, body, full)
        if c == 0.0:
            raise file.error(key, "a coupling coefficient of 0 drives nothing; leave the joint out")
        joints.append((chain, joint, float(c)))
    cal = cal_file.servos[name] if cal_file is not None else _config_calibration(file, spec, name, s, model)
    if s.max_velocity is not None and s.max_velocity > model.max_speed * (1 + 1e-9):
        as_rad = math.radians(s.max_velocity)  # a value meant as °/s, the usual slip
        meant = f" ({s.max_velocity:g} °/s is {as_rad:.2f} rad/s)" if as_rad <= model.max_speed else ""
        raise file.error(
            [*where, "max_velocity"],
            f"{s.max_velocity:g} rad/s is faster than an {model.name} can turn (its no-load speed is "
            f"{model.max_speed:.2f} rad/s = {math.degrees(model.max_speed):.0f} °/s): max_velocity is "
            f"in rad/s of the servo angle{meant}; leave it out for the model's top speed",
        )
    vmax = s.max_velocity if s.max_velocity is not None else model.max_speed
    servo = Servo(name, s.bus, s.id, model, tuple(joints), cal, vmax)
    _check_range_overlaps_limits(file, spec, body, servo, cal_source if cal_file is not None else None)
    return servo


def _resolve_joint(file: TomlFile, key: KeyPath, body: Body, full: str) -> tuple[str, str]:
    chain, dot, joint = full.partition(".")
    if not dot or not joint:
        raise file.error(key, f"{full!r} is not <chain>.<joint> (e.g. right_arm.elbow_flex)")
    if chain not in body.chain_names:
        raise file.error(key, f"unknown chain {chain!r}; this body has {', '.join(body.chain_names)}")
    c = body.chain(chain)
    if joint not in c.joint_names:
        raise file.error(key, f"chain {chain!r} has no joint {joint!r}; it has {', '.join(c.joint_names)}")
    return chain, joint


def _config_calibration(
    file: TomlFile, spec: PuppetSpec, name: str, s: ServoSpec, model: ServoModel
) -> ServoCalibration:
    unknown = sorted(set(spec.calibration) - set(spec.servos))
    if unknown:
        raise file.error(
            ("calibration", unknown[0]),
            f"no servo {unknown[0]!r} in [servos]; calibrated servos must be in the servo map",
        )
    base = ServoCalibration.default(s.bus, s.id, model.name)
    entry = spec.calibration.get(name)
    if entry is None:
        return base
    values = base.model_dump()
    values.update({k: v for k, v in entry.model_dump().items() if v is not None})
    try:
        return ServoCalibration.model_validate(values)
    except ValidationError as exc:
        errors = exc.errors()
        message = "; ".join(str(e["msg"]).removeprefix("Value error, ") for e in errors)
        named = [str(k) for k in errors[0]["loc"][:1]] + message.replace("..", " ").split()
        raise file.error(_calibration_key(spec, name, named), message) from None


def _calibration_key(spec: PuppetSpec, name: str, named: list[str]) -> KeyPath:
    """Where a problem with the config's ``[calibration.NAME]`` is shown: the first key of
    ``named`` (the field a check names, then the words of its message) written in that table,
    else the table's header; ``servos.NAME`` when the config has no such table."""
    entry = spec.calibration.get(name)
    if entry is None:
        return ("servos", name)
    written = entry.model_fields_set
    key = next((k for k in named if k in written), None)
    return ("calibration", name, key) if key is not None else ("calibration", name)


def _check_range_overlaps_limits(
    file: TomlFile, spec: PuppetSpec, body: Body, servo: Servo, cal_source: str | None
) -> None:
    """The servo's calibrated range must overlap what its joints allow; the error names the
    calibration file's line when the calibration came from one (``cal_source``), else the config's."""
    lo, hi = joint_limit_image(body, servo)
    problem = range_overlap_problem(servo.calibration, lo, hi)
    if problem is None:
        return
    key, message = problem
    if cal_source is not None:
        raise load(cal_source).error(("servos", servo.name, *([key] if key else [])), message)
    suspects = [key] if key else []
    suspects += ["reference_angle", "reference_ticks", "direction", "range_min", "range_max"]
    raise file.error(_calibration_key(spec, servo.name, suspects), message)


def joint_limit_image(body: Body, servo: Servo) -> tuple[float, float]:
    """The servo angles the joints' limits allow: sum of c x [lower, upper] (interval arithmetic)."""
    lo = hi = 0.0
    for chain, joint, c in servo.joints:
        j = body.chain(chain).joints[body.chain(chain).joint_index(joint)]
        a, b = c * j.lower, c * j.upper
        lo += min(a, b)
        hi += max(a, b)
    return lo, hi


def _check_joints_driven_once(file: TomlFile, spec: PuppetSpec, servos: tuple[Servo, ...]) -> None:
    owner: dict[tuple[str, str], str] = {}
    for s in servos:
        for chain, joint, _ in s.joints:
            other = owner.get((chain, joint))
            if other is not None:
                written = ("joints", f"{chain}.{joint}") if spec.servos[s.name].joints else ("joint",)
                key: KeyPath = ("servos", s.name, *written)  # the key the file wrote, at its line
                raise file.error(
                    key, f"joint {chain}.{joint} is already driven by servo {other!r}; one servo per joint"
                )
            owner[(chain, joint)] = s.name


__all__ = [
    "BusSpec",
    "CalibrationSpec",
    "Policy",
    "Puppet",
    "PuppetSpec",
    "RuntimeSpec",
    "Servo",
    "ServoSpec",
    "WatchdogSpec",
    "device_url",
    "joint_limit_image",
    "load_puppet",
    "require_name",
    "url_driver_problem",
]
