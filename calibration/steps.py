"""``smhw calibrate --non-interactive --steps FILE``: the calibration flow from a script.

A steps file lists the flow's steps with how long each samples the servos; on hardware a person
or a jig moves the puppet meanwhile. With ``--bus sim`` there is nobody to move it, so the file
also scripts the hand (docs/calibration.md)::

    version = 1
    rate = 50                     # samples per second

    [sim.servos.shoulder_pan]     # simulator only: how the servo sits on its joint (hidden from
    zero = 3900                   # the calibration): shaft ticks at servo angle 0 (default mid-range),
    direction = -1                # shaft ticks per positive angle, and the homing offset in EEPROM
    homing_offset = 0             # before calibrating

    [[step]]
    do = "reference"              # the puppet is in the reference pose (on the simulator: put there)
    duration = 0.2

    [[step]]
    do = "sweep"
    duration = 6
    hand = { shoulder_pan = [-1.8, 1.8, 0.0] }   # simulator: servo angles (rad) visited in turn

    [[step]]
    do = "direction"
    duration = 1
    hand = { shoulder_pan = [0.3] }
    unplug = { wrist_flex = 0.5 }                 # simulator: unplug a servo 0.5 s into the step

The steps come in the flow's order: one or more ``reference``, then ``sweep``, then ``direction``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field

from smhw.bundled import resolve_steps
from smhw.calibration.data import Direction
from smhw.calibration.flow import PHASES, Calibrator, Reading
from smhw.calibration.puppet import reference_angle
from smhw.errors import ConfigError
from smhw.runtime.clock import Clock
from smhw.runtime.config import Puppet, Servo
from smhw.sim import SimBus
from smhw.sim.clock import VirtualClock as SimClock
from smhw.sim.config import BusSpec as SimBusSpec
from smhw.sim.config import ServoSpec as SimServoSpec
from smhw.sim.config import build_bus, check_register
from smhw.tomlconf import INTEGER, Table, TomlFile, load

Seconds = Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)]
DEFAULT_DURATION = {"reference": 0.2, "sweep": 5.0, "direction": 1.0}


class SimMount(Table):
    """How a simulated servo sits on its joint: what a real calibration has to find out."""

    zero: Annotated[float, Field(allow_inf_nan=False)] | None = None
    """Shaft position (ticks, before any homing offset) at servo angle 0; default mid-range."""
    direction: Direction = 1
    """Sign of the shaft's ticks for a positive servo angle."""
    homing_offset: int = 0
    """The servo's EEPROM Homing Offset before calibration."""


class SimSetup(Table):
    servos: dict[str, SimMount] = Field(default_factory=dict)


class Step(Table):
    do: Literal["reference", "sweep", "direction"]
    duration: Seconds | None = None
    """Seconds of sampling (default 0.2 reference, 5 sweep, 1 direction)."""
    hand: dict[str, list[Annotated[float, Field(allow_inf_nan=False)]]] = Field(default_factory=dict)
    """Simulator: servo angles (rad) each servo's hand visits in turn, evenly over the step."""
    unplug: dict[str, Annotated[float, Field(ge=0, allow_inf_nan=False)]] = Field(default_factory=dict)
    """Simulator: unplug these servos this many seconds into the step."""


class StepsFile(Table):
    version: Annotated[Literal[1], INTEGER] = 1
    rate: Annotated[float, Field(gt=0, le=1000, allow_inf_nan=False)] = 50.0
    """Samples per second."""
    sim: SimSetup | None = None
    step: list[Step] = Field(min_length=1)


@dataclass(frozen=True)
class Steps:
    """A checked steps file."""

    path: Path
    rate: float
    sim: SimSetup
    steps: tuple[Step, ...]
    file: TomlFile

    @property
    def scripts_hand(self) -> bool:
        return bool(self.sim.servos) or any(s.hand or s.unplug for s in self.steps)


def load_steps(path: str | Path, puppet: Puppet) -> Steps:
    """Read a steps file (or a bundled script's name, ``so101``) and check it against the puppet
    (servo names, step order)."""
    file = load(resolve_steps(path))
    spec = file.validate(StepsFile)
    names = {s.name for s in puppet.servos}
    sim = spec.sim or SimSetup()
    for name in sim.servos:
        if name not in names:
            raise file.error(("sim", "servos", name), puppet.unknown_servo_message(name))
    for name, mount in sim.servos.items():
        model = puppet.servo(name).model
        reg = model.role("homing_offset")
        if mount.homing_offset and reg is None:
            raise file.error(("sim", "servos", name, "homing_offset"), f"{model.name} has no homing offset")
        if reg is not None:
            try:
                check_register(model, reg.name, mount.homing_offset)
            except ConfigError as exc:
                raise file.error(("sim", "servos", name, "homing_offset"), exc.reason) from None
    order = PHASES
    last = -1
    for i, step in enumerate(spec.step):
        k = order.index(step.do)
        if k < last or k > last + 1:
            expected = order[last] if k < last else order[last + 1]
            raise file.error(
                ("step", i, "do"),
                f"{step.do!r} cannot come here: the steps go reference, sweep, direction (expected "
                f"{expected!r})",
            )
        last = k
        for table in ("hand", "unplug"):
            for name in getattr(step, table):
                if name not in names:
                    raise file.error(("step", i, table, name), puppet.unknown_servo_message(name))
    if last != len(order) - 1:
        raise file.error(("step",), f"the steps end at {order[last]!r}; they must go on to 'direction'")
    return Steps(file.path, spec.rate, sim, tuple(spec.step), file)


# ---- the simulator: puppet, mounts and a scripted hand -----------------------------------------


def simulated_puppet(puppet: Puppet, setup: SimSetup | None = None) -> dict[str, SimBus]:
    """In-process simulated buses for the puppet's servo map, every servo mounted as ``setup``
    says and standing in the reference pose."""
    mounts = (setup or SimSetup()).servos
    out: dict[str, SimBus] = {}
    for bus_name, spec in puppet.buses.items():
        servos = []
        for s in puppet.on_bus(bus_name):
            mount = mounts.get(s.name, SimMount())
            registers = {s.model.roles["return_delay_time"]: 0}
            if mount.homing_offset:
                registers[s.model.roles["homing_offset"]] = mount.homing_offset
            servos.append(
                SimServoSpec(
                    s.id,
                    s.model,
                    position_ticks=shaft(s, mount, reference_angle(puppet, s)),
                    registers=registers,
                )
            )
        out[bus_name] = build_bus(SimBusSpec(servos, baud=spec.baud), clock=SimClock(), name=bus_name)
    return out


def shaft(servo: Servo, mount: SimMount, angle: float) -> float:
    """Shaft ticks of a simulated servo at servo angle ``angle``."""
    zero = mount.zero if mount.zero is not None else float(servo.model.position_center)
    return zero + mount.direction * angle / servo.model.position_scale


class SimHand:
    """Moves torque-off simulated servos the way a steps file says."""

    def __init__(self, puppet: Puppet, sims: Mapping[str, SimBus], setup: SimSetup | None = None) -> None:
        self.puppet = puppet
        self.sims = dict(sims)
        self.mounts = (setup or SimSetup()).servos
        self._plans: dict[str, tuple[float, float, list[float], float]] = {}
        self._unplug: dict[str, float] = {}
        self.angles = {s.name: reference_angle(puppet, s) for s in puppet.servos}
        """The servo angle each hand holds now (rad)."""

    def plan(self, step: Step, t0: float, duration: float) -> None:
        """Start ``step`` at time ``t0``: its waypoints and unplug times."""
        self._plans = {
            name: (t0, duration, list(points), self.angles[name])
            for name, points in step.hand.items()
            if points
        }
        self._unplug = {name: t0 + dt for name, dt in step.unplug.items()}

    def at(self, t: float) -> None:
        """Bring every hand to where it is at time ``t``."""
        for name, when in list(self._unplug.items()):
            if t >= when:
                s = self.puppet.servo(name)
                self.sims[s.bus].unplug(s.id)
                del self._unplug[name]
        for name, (t0, duration, points, start) in self._plans.items():
            self._move(name, _along([start, *points], (t - t0) / duration))

    def _move(self, name: str, angle: float) -> None:
        s = self.puppet.servo(name)
        sim = self.sims[s.bus]
        servo = sim.servo(s.id)
        if not servo.plugged:
            return
        target = shaft(s, self.mounts.get(name, SimMount()), angle)
        servo.move_by_hand(target - servo.actual, sim.clock.now())
        self.angles[name] = angle


def _along(points: list[float], u: float) -> float:
    """The point a fraction ``u`` (0..1) of the way along a polyline visited at even times."""
    u = min(1.0, max(0.0, u))
    n = len(points) - 1
    if n == 0:
        return points[0]
    x = u * n
    i = min(math.floor(x), n - 1)
    return points[i] + (points[i + 1] - points[i]) * (x - i)


# ---- running the steps -----------------------------------------------------------------------

Progress = Callable[[Step, float, dict[str, Reading]], None]


def run_steps(
    cal: Calibrator,
    steps: Steps,
    clock: Clock,
    *,
    hand: SimHand | None = None,
    progress: Progress | None = None,
) -> None:
    """Drive ``cal`` (started) through the steps, sampling at the file's rate on ``clock``."""
    if steps.scripts_hand and hand is None:
        raise steps.file.error(
            ("sim",) if steps.sim.servos else ("step",), "hand, unplug and [sim] need --bus sim"
        )
    period = 1.0 / steps.rate
    for step in steps.steps:
        duration = step.duration if step.duration is not None else DEFAULT_DURATION[step.do]
        cal.begin(step.do)
        t0 = clock.now()
        if hand is not None:
            hand.plan(step, t0, duration)
        n = max(1, round(duration / period))
        for k in range(1, n + 1):
            t = t0 + k * period
            clock.sleep_until(t)
            if hand is not None:
                hand.at(t)
            readings = cal.sample()
            if progress is not None:
                progress(step, t - t0, readings)
