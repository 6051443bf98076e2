"""One simulated servo: control-table memory, the firmware's rules, and its motion.

A :class:`SimServo` holds the control table as bytes, laid out from the model's table in
:mod:`smhw.servos` (the same data the drivers read), in the servo's byte order. Reads return those
bytes; writes are checked the way the firmware checks them and refused with a protocol-neutral
:class:`Refusal` that each wire protocol turns into its own error code. Physics
(:mod:`smhw.sim.motion`) is advanced lazily to the time of each packet, so it is deterministic and
costs nothing while the bus is idle.

Three families differ where the firmwares differ: :class:`XServo` (Dynamixel X, Protocol 2.0),
:class:`AXServo` (Dynamixel AX, Protocol 1.0) and :class:`FeetechServo` (SCS/STS). Use
:func:`make_servo` to get the right one for a model.

Positions in this API are ticks; ``actual`` is the shaft's encoder count before homing offset,
direction and turn bookkeeping, which the firmware applies to report Present Position.
"""

from __future__ import annotations

import enum
import math
import numbers
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from smhw.errors import SmhwError
from smhw.protocol.fields import ByteOrder, pack_raw, unpack_raw
from smhw.servos import Register, ServoModel
from smhw.servos.dynamixel_ax import ax_baud_bps
from smhw.sim import motion

OVERLOAD_TIME = 2.0
"""Seconds of saturated output before a Dynamixel reports an overload (Feetech: Protection Time)."""

BOOT_TIME = 0.05
"""Seconds a servo stays silent after power-on, REBOOT or FACTORY_RESET."""

AMBIENT = 25.0
"""Default ambient temperature (°C)."""

REST_STEP = 0.05
"""Step (s) of the physics and the monitors while nothing moves (heat still flows)."""

FULL_SPEED_TIME = 0.02
"""Seconds the shaft takes from rest to its top speed at the physical acceleration limit."""

# the physics constants, bound here for the step loop of SimServo.advance
_STEP, _FULL_LOAD_ERROR, _FRICTION, _VISCOUS = (
    motion.STEP,
    motion.FULL_LOAD_ERROR,
    motion.FRICTION,
    motion.VISCOUS,
)
_THERMAL_RISE, _THERMAL_TAU = motion.THERMAL_RISE, motion.THERMAL_TAU
_exp = math.exp


Live = tuple[Callable[[], int], bool]
"""How a present-state register is computed from the physics, and whether to clamp the value."""


SUPPLY_RANGE = (0.0, 30.0)
"""Supply voltages (V) a simulated servo may be given (0: unpowered)."""
AMBIENT_RANGE = (-40.0, 125.0)
"""Ambient temperatures (°C) a simulated servo may be given (electronics' rated range)."""


class SimSettingError(SmhwError, ValueError):
    """A simulated servo or bus given a setting that cannot be (not a number, out of range)."""


def _setting(name: str, value: object, allowed: tuple[float, float], unit: str) -> float:
    """``value`` as a float if it is a finite number within ``allowed``; else SimSettingError."""
    lo, hi = allowed
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        number = float(value)
        if lo <= number <= hi:  # (nan fails the comparison)
            return number
    raise SimSettingError(f"{name} must be a number within {lo:g}..{hi:g} {unit}, not {value!r}")


class Derived:
    """What the firmware derives from its control table (units, limits, flags), worked out once
    and kept until the next register write (:meth:`SimServo._derive`). Present-state registers
    never feed it, so publishing them keeps it valid."""

    __slots__ = (
        "baudrate",
        "direction",
        "drive_mode",
        "homing",
        "id",
        "mode",
        "overload_time",
        "position_max",
        "position_min",
        "profile_acceleration",
        "profile_amax",
        "profile_velocity",
        "profile_vmax",
        "return_delay",
        "shutdown",
        "status_return_level",
        "temperature_limit",
        "torque",
        "velocity_limit",
        "velocity_mode",
        "voltage_max",
        "voltage_min",
    )

    id: int
    baudrate: float
    return_delay: float
    status_return_level: int
    torque: bool
    velocity_mode: bool
    voltage_min: float
    voltage_max: float
    temperature_limit: int
    shutdown: int
    """The error bits that drop torque (Shutdown, Unloading Condition)."""
    overload_time: float
    # Dynamixel X only
    direction: int
    mode: int
    homing: int
    """The Homing Offset the firmware applies (0 when it ignores an invalid one)."""
    drive_mode: int
    profile_velocity: int
    profile_acceleration: int
    velocity_limit: float
    """Velocity Limit in ticks/s."""
    profile_vmax: float
    profile_amax: float
    """Velocity-based profile bounds in ticks/s and ticks/s² (Profile Velocity/Acceleration)."""
    position_min: int
    position_max: int


class Refusal(enum.Enum):
    """Why a servo refused an access; each protocol maps it to its own error code."""

    ACCESS = "access"  # read-only or undefined address, EEPROM while torque is on
    RANGE = "range"  # value outside the register's range
    LENGTH = "length"  # only part of a multi-byte register written
    LIMIT = "limit"  # outside a configured limit (position limits, velocity limit, ...)
    FAIL = "fail"  # cannot do it now (torque on during a shutdown, CLEAR while moving)


@dataclass(frozen=True)
class Layout:
    """Which register each byte of the control table belongs to, and how each register's value
    is encoded (the fast codecs: ``int.to_bytes``/``from_bytes`` where the field allows)."""

    size: int
    reg_at: tuple[Register | None, ...]
    codecs: Mapping[str, Codec]


@dataclass(frozen=True)
class Codec:
    """A register's place and encoding: ``signed`` is None when ``int.to_bytes`` cannot encode
    it (sign-magnitude, or big-endian words), so :meth:`Register.to_raw` and ``pack_raw`` do."""

    reg: Register
    start: int
    stop: int
    signed: bool | None
    lo: int
    hi: int
    """The range :meth:`SimServo._set_if` clamps to (what the field can carry)."""
    name: str
    writable: bool
    eeprom: bool
    """The register's name, whether the host may write it, whether it is in the EEPROM area:
    ``reg``'s, kept here for the write path."""

    def decode(self, data: bytes, byteorder: ByteOrder) -> int:
        """The signed value of the register's bytes ``data``."""
        if self.signed is None:
            return self.reg.from_raw(unpack_raw(bytes(data), byteorder))
        return int.from_bytes(data, "little", signed=self.signed)


_LAYOUTS: dict[str, Layout] = {}


def layout(model: ServoModel) -> Layout:
    """The byte -> register map of ``model``'s control table (built once per model)."""
    cached = _LAYOUTS.get(model.name)
    if cached is not None:
        return cached
    size = max(r.address + r.size for r in model.registers.values())
    reg_at: list[Register | None] = [None] * size
    codecs: dict[str, Codec] = {}
    for reg in model.registers.values():
        for a in range(reg.address, reg.address + reg.size):
            reg_at[a] = reg
        lo = -(1 << (8 * reg.size - 1)) if reg.sign != "unsigned" else 0
        hi = (1 << (8 * reg.size - (1 if reg.sign != "unsigned" else 0))) - 1
        if reg.sign == "sign_magnitude" and reg.sign_bit is not None:
            lo, hi = -((1 << reg.sign_bit) - 1), (1 << reg.sign_bit) - 1
        plain = reg.sign != "sign_magnitude" and (model.byteorder == "little" or reg.size == 1)
        signed = (reg.sign == "twos") if plain and reg.size in (1, 2, 4) else None
        start, stop = reg.address, reg.address + reg.size
        eeprom = reg.area == "EEPROM"
        codecs[reg.name] = Codec(reg, start, stop, signed, lo, hi, reg.name, reg.writable, eeprom)
    made = _LAYOUTS[model.name] = Layout(size, tuple(reg_at), codecs)
    return made


class SimServo:
    """A servo on the simulated bus. Not thread-safe; the bus owns the time.

    The shaft starts at ``position`` (rad, on the control table's scale: 0 rad is tick 0, as
    ``position`` in a sim config file) or ``position_ticks`` (an encoder count, as
    ``position_ticks`` in the file); default: mid-range. ``registers``
    overrides control-table values (signed, by name) as if they had been configured earlier and,
    for EEPROM items, saved; ``voltage`` is the supply (default: the model's nominal voltage).
    """

    def __init__(
        self,
        model: ServoModel,
        servo_id: int = 1,
        *,
        position: float | None = None,
        position_ticks: float | None = None,
        registers: Mapping[str, int] | None = None,
        voltage: float | None = None,
        ambient: float = AMBIENT,
        t: float = 0.0,
    ) -> None:
        try:
            ticks = start_ticks(model, position, position_ticks)
        except SimSettingError as exc:
            raise SimSettingError(f"servo {servo_id} ({model.name}): {exc}") from None
        self.model = model
        self._layout = layout(model)
        # register names of the roles read on every packet or physics step, looked up once
        self._torque_name = self._role("torque_enable")
        self._baud_name = self._role("baud_rate")
        self._delay_reg = model.register(self._role("return_delay_time"))
        self._level_name = self._role("status_return_level")
        self._position_name = self._role("present_position")
        self._voltage_names = (self._role("min_voltage_limit"), self._role("max_voltage_limit"))
        self._temperature_name = self._role("temperature_limit")
        self._top_speed_at = (math.nan, 0.0)  # (supply voltage, top speed) last computed
        self._codecs = self._layout.codecs
        self._size = self._layout.size
        self._derived: Derived | None = None  # None: a register changed since it was derived
        self.roster_changes = 0
        """Counts the changes to this servo's ID, baud rate, power (boot time) or plug: what a
        bus's memory of the servos that hear it depends on (:meth:`SimBus.listeners`)."""
        self._derived_from: frozenset[str] = frozenset()  # the registers it was derived from
        self.mem = bytearray(self._layout.size)
        """The control table's bytes as the host reads them; change it only through the API."""
        self._values: dict[str, int] = {}
        self._fresh: set[str] = set()  # live registers published since the state last changed
        self._live_in: dict[tuple[int, int], tuple[str, ...]] = {}
        self._indirect = self._indirect_map()
        self._indirect_span = (min(self._indirect), max(self._indirect) + 1) if self._indirect else (0, 0)
        lo, hi = self._indirect_span
        self._plain = {
            (c.start, c.stop - c.start): c for c in self._codecs.values() if c.start >= hi or c.stop <= lo
        }
        """Each register outside the indirect data, by (address, size): a read or write of
        exactly it touches plain memory."""
        self._plain_reads: dict[tuple[int, int], tuple[str, ...]] = {}
        """(address, length) of reads seen so far that touch plain memory only -> the live
        registers they overlap."""
        self.actual = ticks
        self.shaft_velocity = 0.0
        self.follower = motion.Follower(self.actual)
        self.output = 0.0
        self.ambient = ambient  # (checked by the property)
        self.temperature = self._ambient
        self.supply_voltage = model.nominal_voltage if voltage is None else voltage
        self.held = False
        self.plugged = True
        self.t = t
        self.ready_at = t
        self.powered_at = t
        self.registered: tuple[int, bytes] | None = None
        self.latched = 0
        self.live = 0
        self._overload_for = 0.0
        self._turns = 0.0
        self._bounds: tuple[Derived | None, float, float, float] = (None, math.nan, 0.0, 0.0)
        """The derived values and supply voltage of the last profile's bounds, and the bounds
        (:meth:`XServo._plan`)."""
        self._still: tuple[object, ...] | None = None
        """:meth:`_still_key` when the last :meth:`advance` ended on a fixed point, else None."""
        self.backup: bytes | None = None
        self._live = self._live_registers()
        self._factory_defaults()
        self._set("id", servo_id)
        for name, value in (registers or {}).items():
            self._set(name, value)
        self.image = bytearray(self.mem)  # what survives a power cycle (the EEPROM part of it)
        self.power_on(t, boot=0.0)  # a new servo was powered up before the bus started

    # -- identity and plain register access --------------------------------------------------
    @property
    def id(self) -> int:
        return (self._derived or self._derive()).id

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.model.name} id={self.id}>"

    def reg(self, name: str) -> Register:
        return self.model.register(name)

    def has(self, name: str) -> bool:
        return name in self.model.registers

    def get(self, name: str) -> int:
        """A register's signed value as the memory holds it now (call :meth:`advance` first)."""
        value = self._values.get(name)
        if value is None:
            reg = self.model.register(name)
            raw = unpack_raw(bytes(self.mem[reg.address : reg.address + reg.size]), self.model.byteorder)
            value = self._values[name] = reg.from_raw(raw)
        return value

    def _set(self, name: str, value: int) -> None:
        if self._values.get(name) != value:
            self._store(self.model.register(name), value)

    def _store(self, reg: Register, value: int) -> None:
        """Encode ``value`` into memory. ``mem`` is only ever changed here (or cleared with the
        decoded-value cache and the derived values, or by :meth:`write`'s and :meth:`_publish`'s
        inline copies of it), so :meth:`get` can answer from the cache."""
        self._put(self._codecs[reg.name], value)
        if reg.name in self._derived_from:
            self._underive()

    def _underive(self) -> None:
        """Drop the derived values (the registers they came from changed)."""
        self._derived = None
        self.roster_changes += 1  # the ID or the baud rate may have changed

    def _put(self, codec: Codec, value: int) -> None:
        """:meth:`_store` for present-state registers, which the derived values never read."""
        value = int(value)
        signed = codec.signed
        if signed is None:
            reg = codec.reg
            data = pack_raw(reg.to_raw(value), reg.size, self.model.byteorder)
        else:
            try:
                data = value.to_bytes(codec.stop - codec.start, "little", signed=signed)
            except OverflowError:
                codec.reg.to_raw(value)  # raises the ValueError that names the register
                raise
        self.mem[codec.start : codec.stop] = data
        self._values[codec.reg.name] = value

    def _set_if(self, name: str, value: int) -> None:
        if self._values.get(name) == value:
            return
        codec = self._codecs.get(name)
        if codec is not None:
            self._store(codec.reg, max(codec.lo, min(codec.hi, int(value))))

    def _get_if(self, name: str, default: int = 0) -> int:
        return self.get(name) if name in self.model.registers else default

    def _role(self, role: str) -> str:
        name = self.model.roles.get(role)
        if name is None:
            raise KeyError(f"{self.model.name} has no register for {role}")
        return name

    def _factory_defaults(self) -> None:
        self.mem[:] = bytes(len(self.mem))
        self._values.clear()
        self._underive()
        for reg in self.model.registers.values():
            default = reg.default
            if default is None and reg.name.startswith("indirect_address_"):
                default = self._indirect_default(reg)
            if default is not None:
                self._store(reg, default)

    def _indirect_default(self, reg: Register) -> int:
        n = reg.name.removeprefix("indirect_address_")
        return self.model.register(f"indirect_data_{n}").address

    # -- units --------------------------------------------------------------------------------
    @property
    def baudrate(self) -> float:
        return (self._derived or self._derive()).baudrate

    @property
    def return_delay(self) -> float:
        return (self._derived or self._derive()).return_delay

    @property
    def status_return_level(self) -> int:
        return (self._derived or self._derive()).status_return_level

    @property
    def torque_on(self) -> bool:
        return (self._derived or self._derive()).torque

    def _derive(self) -> Derived:
        """Work out :class:`Derived` from the registers as they are now.

        Every register read on the way (through :meth:`get`, here and in the family hooks) is
        noted in ``_derived_from``; a write to any of them drops the derived values
        (:meth:`_store`), a write to any other register keeps them."""
        d = Derived()
        read: set[str] = set()
        plain_get = self.get

        def get(name: str) -> int:
            read.add(name)
            return plain_get(name)

        self.get = get  # type: ignore[method-assign]  # the family hooks read through it too
        try:
            self._derive_into(d, get)
        finally:
            del self.get
        self._derived_from = frozenset(read)
        self._derived = d
        return d

    def _derive_into(self, d: Derived, get: Callable[[str], int]) -> None:
        d.id = get("id")
        value = get(self._baud_name)
        if self.model.protocol == "dxl1":
            d.baudrate = ax_baud_bps(value)
        else:
            d.baudrate = float(self.model.baud_rates.get(value, 0))
        reg = self._delay_reg
        d.return_delay = get(reg.name) * (reg.scale or 2e-6)
        d.status_return_level = get(self._level_name)
        d.torque = get(self._torque_name) != 0
        d.velocity_mode = self._velocity_mode()
        lo, hi = self._voltage_names
        d.voltage_min, d.voltage_max = get(lo) * 0.1, get(hi) * 0.1
        d.temperature_limit = get(self._temperature_name)
        d.shutdown, d.overload_time = self._protection()
        self._derive_family(d)

    @property
    def top_speed(self) -> float:
        """Fastest shaft speed (ticks/s) at the present supply voltage."""
        voltage, speed = self._top_speed_at
        if voltage != self._supply_voltage:
            voltage = self._supply_voltage
            scale = max(0.0, voltage / self.model.nominal_voltage)
            speed = self.model.max_speed / self.model.position_scale * scale
            self._top_speed_at = (voltage, speed)
        return speed

    @property
    def top_acceleration(self) -> float:
        """Physical acceleration limit (ticks/s²): full speed in :data:`FULL_SPEED_TIME`."""
        return self.top_speed / FULL_SPEED_TIME

    @property
    def present_position(self) -> int:
        self.refresh()
        return self.get(self._position_name)

    @property
    def booting(self) -> bool:
        return self.t < self.ready_at

    def available(self, t: float) -> bool:
        """Plugged in and powered up at time ``t``: hears the bus and may answer."""
        return self.plugged and t >= self.ready_at

    # -- lifecycle ----------------------------------------------------------------------------
    def power_on(self, t: float, boot: float = BOOT_TIME) -> None:
        """Power-up (also the end of a brown-out or replug): RAM to defaults, EEPROM from image.

        The servo stays silent for ``boot`` seconds while its firmware starts.
        """
        self.t = max(self.t, t)
        keep = bytes(self.image)
        self._factory_defaults()
        for reg in self.model.registers.values():
            if reg.area == "EEPROM":
                self.mem[reg.address : reg.address + reg.size] = keep[reg.address : reg.address + reg.size]
        self._values.clear()
        self._underive()
        self.latched = 0
        self.live = 0
        self._overload_for = 0.0
        self.registered = None
        self.output = 0.0
        self.shaft_velocity = 0.0
        self.powered_at = self.t
        self.ready_at = self.t + boot
        self._reset_turns()
        self.follower.reset(self.actual)
        self._touch()
        self._publish()
        self._on_power_on()
        self._touch()
        self._publish()

    def reboot(self, t: float) -> None:
        self.advance(t)
        self.power_on(t)

    def unplug(self, t: float) -> None:
        self.advance(t)
        self.plugged = False
        self.roster_changes += 1

    def plug(self, t: float) -> None:
        self.t = max(self.t, t)
        self.plugged = True
        self.roster_changes += 1
        self.power_on(t)

    def factory_reset(self, option: int, t: float) -> None:
        """FACTORY_RESET: 0xFF everything, 0x01 all but ID, 0x02 all but ID and baud; then reboot."""
        keep_id = self.id
        baud_name = self._role("baud_rate")
        keep_baud = self.get(baud_name)
        self._factory_defaults()
        if option in (0x01, 0x02):
            self._set("id", keep_id)
        if option == 0x02:
            self._set(baud_name, keep_baud)
        self.image = bytearray(self.mem)
        self.reboot(t)

    # -- the host's view: reads and writes ------------------------------------------------------
    def _targets(self, address: int, length: int) -> range | list[int] | None:
        """Memory addresses behind ``length`` bytes at ``address`` (indirect items resolved):
        a ``range`` when no indirect item is involved, None when out of the table."""
        if address < 0 or length < 0 or address + length > self._layout.size:
            return None
        return range(address, address + length)

    def read(self, address: int, length: int, t: float) -> bytes | Refusal:
        self.advance(t)
        names = self._plain_reads.get((address, length))
        if names is None:
            lo, hi = self._indirect_span
            end = address + length
            if length > 0 and address >= 0 and end <= self._size and (address >= hi or end <= lo):
                names = self._plain_reads[address, length] = self._live_overlapping(address, length)
        if names is not None:  # plain memory, the usual read (what _targets gives as a range)
            if names:  # (after a step, none is fresh)
                self._publish(names)
            return bytes(self.mem[address : address + length])
        targets = self._targets(address, length)
        if targets is None or length == 0:
            self.refresh()
            return Refusal.ACCESS
        mem = self.mem
        if isinstance(targets, range):
            self.refresh(address, length)
            return bytes(mem[targets.start : targets.stop])
        self.refresh()
        return bytes(mem[a] for a in targets)

    def check_write(self, address: int, data: bytes) -> Refusal | dict[str, int]:
        """Validate a write without applying it: the new values by register name, or a refusal."""
        codec = self._plain.get((address, len(data)))
        if codec is not None:
            # exactly one whole register in plain memory, the usual write: no staging needed
            reg = codec.reg
            if not reg.writable:
                return Refusal.ACCESS
            value = codec.decode(data, self.model.byteorder)
            one = {reg.name: value}
            refusal = self._validate(reg, value, one)
            return one if refusal is None else refusal
        targets = self._targets(address, len(data))
        if targets is None or not data:
            return Refusal.ACCESS
        reg_at = self._layout.reg_at
        staged = dict(zip(targets, data, strict=True))
        regs: dict[str, Register] = {}
        for a in targets:
            at = reg_at[a]
            if at is None or not at.writable:
                return Refusal.ACCESS
            regs[at.name] = at
        values: dict[str, int] = {}
        for name, reg in regs.items():
            span = range(reg.address, reg.address + reg.size)
            if any(a not in staged for a in span) and not self._partial_writes_ok():
                return Refusal.LENGTH
            raw = unpack_raw(bytes(staged.get(a, self.mem[a]) for a in span), self.model.byteorder)
            values[name] = reg.from_raw(raw)
        for name, value in values.items():
            refusal = self._validate(regs[name], value, values)
            if refusal is not None:
                return refusal
        return values

    def write(self, address: int, data: bytes, t: float) -> Refusal | None:
        """A WRITE as the firmware does it: all or nothing."""
        self.advance(t)
        codec = self._plain.get((address, len(data)))
        if codec is not None:
            # :meth:`check_write` and :meth:`apply` for one whole register, the usual write
            if not codec.writable:
                return Refusal.ACCESS
            name = codec.name
            signed = codec.signed
            if signed is None:
                value = codec.decode(data, self.model.byteorder)
            else:
                value = int.from_bytes(data, "little", signed=signed)
            refusal = self._validate(codec.reg, value, {name: value})
            if refusal is not None:
                return refusal
            values = self._values
            old = values.get(name)
            if old is None:
                old = self.get(name)
            if signed is None:
                self._store(codec.reg, value)
            else:  # _store, inline: the bytes received are the value's encoding
                self.mem[codec.start : codec.stop] = data
                values[name] = value
                if name in self._derived_from:
                    self._underive()
            if codec.eeprom and self._persist_eeprom():
                span = slice(codec.start, codec.stop)
                self.image[span] = self.mem[span]
            self._on_write(name, old, value)
            self._fresh.clear()
            if value != old:  # the state changed, most likely: no fixed point to compare with
                self._still = None
            return None
        checked = self.check_write(address, data)
        if isinstance(checked, Refusal):
            return checked
        self.apply(checked)
        return None

    def apply(self, values: Mapping[str, int]) -> None:
        """Store already validated values (by register name) and run the firmware's reactions,
        in address order."""
        registers = self.model.registers
        if len(values) == 1:  # the usual write: one register
            ((name, new),) = values.items()
            reg = registers[name]
            old = self.get(name)
            self._store(reg, new)
            if reg.area == "EEPROM" and self._persist_eeprom():
                span = slice(reg.address, reg.address + reg.size)
                self.image[span] = self.mem[span]
            self._on_write(name, old, new)
            self._fresh.clear()
            return
        changes = []
        for name in sorted(values, key=lambda n: registers[n].address) if len(values) > 1 else values:
            reg = registers[name]
            old = self.get(name)
            self._store(reg, values[name])
            if reg.area == "EEPROM" and self._persist_eeprom():
                self.image[reg.address : reg.address + reg.size] = self.mem[
                    reg.address : reg.address + reg.size
                ]
            changes.append((name, old, values[name]))
        for name, old, new in changes:
            self._on_write(name, old, new)
        self._touch()

    # -- hands on the servo (tests, scripts, calibration) ---------------------------------------
    def move_by_hand(self, delta_ticks: float, t: float) -> None:
        """Turn the shaft by ``delta_ticks`` as a hand would; with torque on the servo fights back."""
        self.advance(t)
        self.actual += delta_ticks
        if not self.torque_on:
            self.follower.reset(self.actual)
        self._touch()

    def hand_to(self, present_position: int, t: float) -> None:
        """Move the shaft by hand until Present Position reads ``present_position``."""
        self.advance(t)
        self.move_by_hand(present_position - self.present_position, t)

    # -- the world around it ----------------------------------------------------------------
    @property
    def supply_voltage(self) -> float:
        """The supply at the servo's terminals (V): a finite number in 0..30 (0: no supply)."""
        return self._supply_voltage

    @supply_voltage.setter
    def supply_voltage(self, volts: float) -> None:
        self._supply_voltage = _setting("supply_voltage", volts, SUPPLY_RANGE, "V")

    @property
    def ambient(self) -> float:
        """The air around the servo (°C), where its temperature settles at rest."""
        return self._ambient

    @ambient.setter
    def ambient(self, celsius: float) -> None:
        self._ambient = _setting("ambient", celsius, AMBIENT_RANGE, "°C")

    def hold(self, t: float) -> None:
        """Block the shaft where it is (a hand or an obstacle); the motor strains against it."""
        self.advance(t)
        self.held = True

    def release(self, t: float) -> None:
        """Let go of a shaft :meth:`hold` blocked, at time ``t``: it moves again."""
        self.advance(t)
        self.held = False

    # -- time -----------------------------------------------------------------------------------
    def advance(self, t: float) -> None:
        """Run the physics and the firmware's monitors up to time ``t``.

        Steps are :data:`motion.STEP` while something moves and :data:`REST_STEP` at rest. A
        shaft that follows its planned position profile needs no short steps: the profile gives
        its state at any time, so it goes in steps of up to :data:`REST_STEP` too (heat and the
        monitors then use the state at the end of the step). Each step is, in order: the
        physics (the trajectory point, the shaft, the motor output), heat and overload timing,
        the error checks and a protective shutdown. A step that leaves everything as it was (a
        booted servo at rest, torque off or holding its goal exactly, at the ambient
        temperature) ends the loop: the steps after it would change nothing either.
        """
        if t <= self.t:
            return
        if not self.plugged:
            self.t = t
            return
        if self._still is not None and self._still == self._still_key():
            # at the fixed point the last call ended on, nothing the steps depend on changed
            # since: they would leave every value as it is; only the clock moves on
            self.t = t
            self._fresh.clear()
            return
        remaining = t - self.t
        d = self._derived or self._derive()
        velocity_mode = d.velocity_mode  # registers and supply: fixed until t
        top = top_floor = -1.0  # the top speed, worked out at the first step that needs it
        f = self.follower
        # the state the steps update, in locals (written back at the end)
        now = self.t
        actual = self.actual
        velocity = self.shaft_velocity
        output = self.output
        temperature = self.temperature
        still = False
        torque, held, ready_at = d.torque, self.held, self.ready_at  # fixed but for a shutdown
        while remaining > 1e-12:
            booted = now >= ready_at
            short = False
            # physics: the trajectory point, the shaft, the motor output
            if not torque:
                dt = REST_STEP if remaining > REST_STEP else remaining
                velocity = output = 0.0
                f.reset(actual)
            elif (
                booted
                and not held
                and not velocity_mode
                and not f.active
                and velocity == 0.0
                and f.pos - actual == 0.0
            ):  # at rest on the goal: a rest step that leaves the shaft as it is (quicker)
                dt = REST_STEP if remaining > REST_STEP else remaining
                f.vel = velocity = output = 0.0
                actual = f.pos
            else:
                if top < 0.0:
                    voltage, top = self._top_speed_at
                    if voltage != self._supply_voltage:
                        top = self.top_speed
                    top_floor = 1e-9 if top < 1e-9 else top  # max(top, 1e-9)
                on_profile = abs(f.pos - actual) < 1e-9
                tracking = not velocity_mode and not held and f.peak <= top and on_profile and booted
                if not tracking:
                    settled = not f.active and not velocity_mode and (held or on_profile) and velocity == 0.0
                    short = not settled
                step = _STEP if short else REST_STEP
                dt = step if step < remaining else remaining
                if not booted:
                    velocity = output = 0.0
                    f.reset(actual)
                else:
                    if velocity_mode:
                        self._track_velocity(dt)
                    else:
                        f.step(dt)
                    if held:
                        velocity = 0.0
                    else:
                        gap = f.pos - actual
                        limit = top * dt
                        if abs(gap) > limit:
                            move = math.copysign(limit, gap)
                            actual += move
                            velocity = move / dt
                        else:
                            actual = f.pos
                            velocity = f.vel
                    # motion.output_fraction
                    u = (f.pos - actual) / _FULL_LOAD_ERROR
                    if velocity:
                        ratio = abs(velocity) / top_floor
                        u += math.copysign(_FRICTION + _VISCOUS * (ratio if ratio < 1.0 else 1.0), velocity)
                    u = u if u < 1.0 else 1.0
                    output = u if u > -1.0 else -1.0
            # heat (motion.heat) and overload timing
            steady = self._ambient + _THERMAL_RISE * output * output
            temperature = steady + (temperature - steady) * _exp(-dt / _THERMAL_TAU)
            if output >= 0.99 or output <= -0.99:  # abs(output) >= 0.99
                self._overload_for += dt
            else:
                self._overload_for = 0.0
            # errors and protective shutdown
            live = 0
            if not d.voltage_min <= self._supply_voltage <= d.voltage_max:
                live = self._ERROR_BITS[0]
            if temperature > d.temperature_limit:
                live |= self._ERROR_BITS[1]
            if self._overload_for >= d.overload_time:
                live |= self._ERROR_BITS[2]
            self.live = live
            if live and live & d.shutdown & ~self.latched:
                self.actual = actual
                self._shut_down(live & d.shutdown)
                output = 0.0
                d = self._derived or self._derive()
                torque = d.torque
            elif (
                not short
                and booted
                and output == 0.0
                and temperature == steady
                and velocity == 0.0
                and f.pos == actual
                and f.vel == 0.0
                and not f.active
                and not velocity_mode
            ):
                still = True
                break  # a fixed point: the steps left would repeat this one exactly
            now += dt
            remaining -= dt
        self.actual = actual
        self.shaft_velocity = velocity
        self.output = output
        self.temperature = temperature
        self.t = t
        self._fresh.clear()
        # (not at position 0.0: keys compare -0.0 equal to 0.0, and a step copies the sign)
        self._still = self._still_key() if still and actual != 0.0 else None

    def _still_key(self) -> tuple[object, ...]:
        """Everything a physics step reads or writes, except the time: equal keys before two
        steps at a fixed point mean equal steps (:meth:`advance`)."""
        f = self.follower
        return (
            self._derived,
            self.ready_at,
            self.held,
            self._supply_voltage,
            self._ambient,
            self.latched,
            self.live,
            self._overload_for,
            self.actual,
            self.shaft_velocity,
            self.output,
            self.temperature,
            f.pos,
            f.vel,
            f.target,
            f.peak,
            f.active,
        )

    def _shut_down(self, bits: int) -> None:
        """Error ``bits`` listed in Shutdown / Unloading Condition latch and drop torque."""
        self.latched |= bits
        self._set("torque_enable", 0)
        self.follower.reset(self.actual)
        self.output = 0.0

    def refresh(self, address: int = 0, length: int | None = None) -> None:
        """Bring the present-state registers (position, load, ...) up to date with the physics:
        all of them, or those overlapping ``length`` bytes at ``address``.

        Done lazily, before a read and only for what it reads, instead of after every step."""
        if len(self._fresh) == len(self._live):
            return
        if length is None:
            self._publish()
            return
        names = self._live_in.get((address, length))
        if names is None:
            names = self._live_overlapping(address, length)
        self._publish(names)

    def _live_overlapping(self, address: int, length: int) -> tuple[str, ...]:
        """The live registers that overlap ``length`` bytes at ``address`` (remembered)."""
        spans = ((n, self.model.registers[n]) for n in self._live)
        end = address + length
        names = tuple(n for n, r in spans if r.address < end and address < r.address + r.size)
        self._live_in[(address, length)] = names
        return names

    def _touch(self) -> None:
        """The physics or the firmware state changed: every live register must be recomputed."""
        self._fresh.clear()

    def _publish(self, names: Iterable[str] | None = None) -> None:
        """Write live registers (default: all not yet fresh) from the physics."""
        fresh = self._fresh
        live = self._live
        values = self._values
        codecs = self._codecs
        for name in live if names is None else names:
            if name not in fresh:
                compute, clamp = live[name]
                fresh.add(name)
                value = compute()
                if values.get(name) != value:
                    codec = codecs[name]
                    if clamp:
                        value = max(codec.lo, min(codec.hi, int(value)))
                    signed = codec.signed
                    if signed is None or type(value) is not int:
                        self._put(codec, value)
                        continue
                    try:  # _put, inline, for the usual field
                        data = value.to_bytes(codec.stop - codec.start, "little", signed=signed)
                    except OverflowError:
                        self._put(codec, value)  # raises the error that names the register
                        raise
                    self.mem[codec.start : codec.stop] = data
                    values[name] = value

    def _track_velocity(self, dt: float) -> None:
        goal = max(-self.top_speed, min(self.top_speed, self._goal_velocity_ticks()))
        self.follower.drive(goal, self._velocity_ramp(), dt)

    def _velocity_ramp(self) -> float:
        """Acceleration (ticks/s²) of velocity-mode ramps."""
        return self.top_acceleration

    # -- family hooks ---------------------------------------------------------------------------
    _ERROR_BITS = (0, 0, 0)
    """The family's error bits for (input voltage, overheat, overload), as the monitors set them."""

    def _protection(self) -> tuple[int, float]:
        """(the error bits that drop torque, seconds of saturated output before an overload)."""
        return 0, math.inf

    def _derive_family(self, d: Derived) -> None:
        """Add the family's own derived values to ``d``."""

    def _indirect_map(self) -> dict[int, int]:
        return {}

    def _partial_writes_ok(self) -> bool:
        return True

    def _persist_eeprom(self) -> bool:
        return True

    def _validate(self, reg: Register, value: int, values: Mapping[str, int]) -> Refusal | None:
        if (reg.min is not None and value < reg.min) or (reg.max is not None and value > reg.max):
            return Refusal.RANGE
        return None

    def _on_write(self, name: str, old: int, new: int) -> None:
        pass

    def _on_power_on(self) -> None:
        pass

    def _reset_turns(self) -> None:
        pass

    def _velocity_mode(self) -> bool:
        return False

    def _goal_velocity_ticks(self) -> float:
        return 0.0

    def _live_registers(self) -> dict[str, Live]:
        """The present-state registers of this family and how each is computed from the physics
        (``clamp``: fit the value into the field instead of failing)."""
        return {}

    def status_error(self) -> int:
        """The error byte every status packet carries (before per-instruction errors)."""
        return 0

    # -- shared helpers for the families --------------------------------------------------------
    def _measured_voltage(self) -> float:
        return max(0.0, self._supply_voltage - 0.3 * abs(self.output))

    def _set_goal_to_present(self) -> None:
        self._set_if(self._role("goal_position"), self.present_position)


# -- Dynamixel X (Protocol 2.0) -------------------------------------------------------------------

X_VOLTAGE, X_OVERHEAT, X_ENCODER, X_SHOCK, X_OVERLOAD = 0x01, 0x04, 0x08, 0x10, 0x20
POSITION_MODES = (3, 5)
EXTENDED_MODE = 4
VELOCITY_MODE = 1


class XServo(SimServo):
    """Dynamixel X series firmware, as the e-manual describes it (servo-protocols.md §3).

    Present Position = direction · actual + turns + Homing Offset, where ``turns`` is the
    whole-turn count the firmware drops when it resets the position to within one turn (power-on,
    REBOOT, torque on in position mode, a change to position mode, CLEAR).
    """

    def __init__(self, model: ServoModel, *args: Any, **kwargs: Any) -> None:
        goal = model.registers.get("goal_position")
        plain = goal is not None and goal.area == "RAM" and goal.bounded_by is None
        self._plain_goal = goal if plain else None
        """Goal Position when a write of it alone is checked against the derived values only
        (:meth:`_validate`)."""
        super().__init__(model, *args, **kwargs)

    def _indirect_map(self) -> dict[int, int]:
        """Indirect Data address -> the address of the Indirect Address item that points it."""
        out = {}
        for reg in self.model.registers.values():
            if reg.name.startswith("indirect_data_"):
                n = reg.name.removeprefix("indirect_data_")
                out[reg.address] = self.model.register(f"indirect_address_{n}").address
        return out

    # memory ----------------------------------------------------------------------------------
    def _targets(self, address: int, length: int) -> range | list[int] | None:
        targets = super()._targets(address, length)
        lo, hi = self._indirect_span
        if targets is None or address >= hi or address + length <= lo:
            return targets
        out = []
        for a in targets:
            ptr = self._indirect.get(a)
            if ptr is not None:
                to = self.mem[ptr] | self.mem[ptr + 1] << 8
                if 0 <= to < self._layout.size and to not in self._indirect:
                    a = to
            out.append(a)
        return out

    def _partial_writes_ok(self) -> bool:
        return False

    @property
    def direction(self) -> int:
        return (self._derived or self._derive()).direction

    @property
    def mode(self) -> int:
        return (self._derived or self._derive()).mode

    def _homing_offset(self) -> int:
        return (self._derived or self._derive()).homing

    def _derive_family(self, d: Derived) -> None:
        get = self.get
        d.drive_mode = get("drive_mode")
        d.direction = -1 if d.drive_mode & 0x01 else 1
        d.mode = get("operating_mode")
        offset = get("homing_offset")
        # the e-manual: invalid offsets are ignored in single-turn position mode
        limit = self.model.position_mode_offset_limit
        d.homing = 0 if limit is not None and d.mode in POSITION_MODES and abs(offset) > limit else offset
        pv, pa = get("profile_velocity"), get("profile_acceleration")
        d.profile_velocity, d.profile_acceleration = pv, pa
        vel_unit = self.model.register("profile_velocity").scale or 0.0
        acc_unit = self.model.register("profile_acceleration").scale or 0.0
        ticks = 1.0 / self.model.position_scale
        d.velocity_limit = get("velocity_limit") * vel_unit * ticks
        d.profile_vmax = pv * vel_unit * ticks
        d.profile_amax = pa * acc_unit * ticks if pa else math.inf
        d.position_min, d.position_max = get("min_position_limit"), get("max_position_limit")

    def _reset_turns(self) -> None:
        res = self.model.ticks_per_turn
        raw = self.direction * self.actual + self._turns
        self._turns -= math.floor(raw / res) * res

    def _actual_for(self, present: float) -> float:
        d = self._derived or self._derive()
        return (present - d.homing - self._turns) * d.direction

    # writes ----------------------------------------------------------------------------------
    def _validate(self, reg: Register, value: int, values: Mapping[str, int]) -> Refusal | None:
        # registers are checked against each other as they will be after the write: ``values``
        # (the registers this write changes) first, the memory otherwise
        if reg is self._plain_goal and len(values) == 1:
            # the usual write, Goal Position alone: the other registers are as derived
            if (reg.min is not None and value < reg.min) or (reg.max is not None and value > reg.max):
                return Refusal.RANGE
            d = self._derived or self._derive()
            if d.mode in POSITION_MODES and not d.position_min <= value <= d.position_max:
                return Refusal.LIMIT
            return None
        name, get = reg.name, self.get
        if reg.area == "EEPROM" and self.torque_on:
            return Refusal.ACCESS
        if name.startswith("indirect_address_"):
            if not 64 <= value < self._layout.size:
                return Refusal.RANGE
            return None
        if (reg.min is not None and value < reg.min) or (reg.max is not None and value > reg.max):
            return Refusal.RANGE
        if name == "operating_mode":
            from smhw.servos.dynamixel_x import OPERATING_MODES

            if value not in OPERATING_MODES.get(self.model.name, (value,)):
                return Refusal.RANGE
        elif name == "protocol_type":
            from smhw.servos.dynamixel_x import PROTOCOL_TYPES

            # 1 (Protocol 1.0) is a real X430 setting, but the simulated servo cannot switch its
            # dialect: refused as out of range rather than stored and ignored (docs/sim.md)
            if value == 1 or value not in PROTOCOL_TYPES.get(self.model.name, (value,)):
                return Refusal.RANGE
        bounded = reg.bounded_by
        if bounded is not None:
            bound = values.get(bounded)
            if abs(value) > (get(bounded) if bound is None else bound):
                return Refusal.LIMIT
        if name == "goal_position":
            mode = values.get("operating_mode")
            if (get("operating_mode") if mode is None else mode) in POSITION_MODES:
                lo, hi = values.get("min_position_limit"), values.get("max_position_limit")
                if not (
                    (get("min_position_limit") if lo is None else lo)
                    <= value
                    <= (get("max_position_limit") if hi is None else hi)
                ):
                    return Refusal.LIMIT
        elif name == "profile_acceleration":
            drive, pv = values.get("drive_mode"), values.get("profile_velocity")
            drive = get("drive_mode") if drive is None else drive
            pv = get("profile_velocity") if pv is None else pv
            if drive & 0x04 and value > pv // 2:  # time-based profile
                return Refusal.LIMIT
        elif name == "torque_enable" and value and self.latched:
            return Refusal.FAIL
        return None

    def _on_write(self, name: str, old: int, new: int) -> None:
        if name == "goal_position":
            d = self._derived or self._derive()
            if not d.torque and self.get("drive_mode") & 0x08 and not self.latched:
                self._set("torque_enable", 1)
                self.follower.reset(self.actual)
            self._plan(new)
        elif name == "torque_enable" and new and not old:
            if self.mode in POSITION_MODES:
                self._reset_turns()
            self.follower.reset(self.actual)
            self._plan(self.get("goal_position"))
        elif name == "operating_mode" and new != old:
            self._set("profile_velocity", 0)
            self._set("profile_acceleration", 0)
            self._set("goal_pwm", self.get("pwm_limit"))
            if self.has("goal_current"):
                self._set("goal_current", self.get("current_limit"))
            if new in POSITION_MODES:
                self._reset_turns()
        elif name in ("homing_offset", "drive_mode"):
            if name == "drive_mode":
                self._reset_turns()
            self.follower.reset(self.actual)

    def _plan(self, goal: int) -> None:
        """A new profile from the present trajectory point to ``goal`` (a Goal Position write)."""
        d = self._derived or self._derive()
        target = (goal - d.homing - self._turns) * d.direction
        kept, voltage, vmax, amax = self._bounds
        if kept is not d or voltage != self._supply_voltage:
            vmax, amax = self._profile_bounds(d, target)
            # (a time-based profile's bounds depend on the distance: never kept)
            self._bounds = (None if d.drive_mode & 0x04 else d, self._supply_voltage, vmax, amax)
        self.follower.plan(target, vmax, amax)

    def _profile_bounds(self, d: Derived, target: float) -> tuple[float, float]:
        """The profile's top speed and acceleration (ticks/s, ticks/s²) for a move to ``target``:
        the registers' profile within the motor's limits at the present supply."""
        f = self.follower
        pv, pa = d.profile_velocity, d.profile_acceleration
        voltage, speed = self._top_speed_at
        if voltage != self._supply_voltage:
            speed = self.top_speed
        top = speed
        limit = d.velocity_limit
        if limit > 0 and limit < top:  # top = min(top, limit)
            top = limit
        if d.drive_mode & 0x04:  # time-based profile: pv = total ms, pa = accel ms
            distance = abs(target - f.pos)
            total, accel = pv / 1000.0, min(pa, pv // 2) / 1000.0
            if total > 0 and distance > 0:
                vmax = distance / max(total - accel, 1e-6)
                amax = vmax / accel if accel > 0 else math.inf
            else:
                vmax, amax = top, math.inf
        else:
            vmax = d.profile_vmax if pv else top
            amax = d.profile_amax
        top_acceleration = speed / FULL_SPEED_TIME
        # (min(vmax, top), min(amax, top_acceleration)), written out
        return top if top < vmax else vmax, top_acceleration if top_acceleration < amax else amax

    def _velocity_mode(self) -> bool:
        return self.get("operating_mode") in (VELOCITY_MODE, 0, 16)

    def _velocity_ramp(self) -> float:
        pa = self.get("profile_acceleration")
        unit = self.model.register("profile_acceleration").scale or 0.0
        return (
            min(pa * unit / self.model.position_scale, self.top_acceleration) if pa else self.top_acceleration
        )

    def _goal_velocity_ticks(self) -> float:
        ticks = 1.0 / self.model.position_scale
        if self.mode == VELOCITY_MODE:
            unit = self.model.register("goal_velocity").scale or 0.0
            return self.direction * self.get("goal_velocity") * unit * ticks
        # PWM (16) and current (0) modes: no-load speed proportional to the drive
        if self.mode == 16:
            frac = self.get("goal_pwm") / 885.0
        else:
            frac = self.get("goal_current") / max(1, self.get("current_limit"))
        return self.direction * frac * self.top_speed

    # status ----------------------------------------------------------------------------------
    _ERROR_BITS = (X_VOLTAGE, X_OVERHEAT, X_OVERLOAD)

    def _protection(self) -> tuple[int, float]:
        return self.get("shutdown"), OVERLOAD_TIME

    def status_error(self) -> int:
        return 0x80 if (self.latched | self.live) else 0

    def _on_power_on(self) -> None:
        self._set_goal_to_present()
        if self.get("startup_configuration") & 0x01:
            self._set("torque_enable", 1)
            self._plan(self.get("goal_position"))

    def _live_registers(self) -> dict[str, Live]:
        ticks_to = 1.0 / (self.model.register("present_velocity").scale or 1.0) * self.model.position_scale

        def present_position() -> int:
            d = self._derived or self._derive()
            return round(d.direction * self.actual + self._turns + d.homing)

        def moving() -> int:
            velocity_units = abs(self.shaft_velocity) * ticks_to
            return int(self.follower.active or velocity_units > self.get("moving_threshold"))

        def moving_status() -> int:
            f = self.follower
            status = 0
            if abs(f.target - self.actual) < max(1.0, self.get("moving_threshold")) and not f.active:
                status |= 0x01
            if f.active:
                status |= 0x02
                # profile type (bits 5-4): 11 trapezoidal, 10 triangular (acceleration without a
                # cruise: no Profile Velocity, or a move too short to reach it), 01 rectangular
                pv, pa = self.get("profile_velocity"), self.get("profile_acceleration")
                if pa:
                    status |= 0x30 if pv and f.cruises else 0x20
                elif pv:
                    status |= 0x10
            return status

        live: dict[str, Live] = {
            "present_position": (present_position, False),
            "present_velocity": (lambda: round(self.direction * self.shaft_velocity * ticks_to), True),
            "position_trajectory": (
                lambda: round(self.direction * self.follower.pos + self._turns + self._homing_offset()),
                True,
            ),
            "velocity_trajectory": (lambda: round(self.direction * self.follower.vel * ticks_to), True),
            "present_pwm": (lambda: round(self.direction * self.output * 885), True),
            "present_current": (
                lambda: round(self.direction * self.output * self.get("current_limit")),
                False,
            ),
            "present_load": (lambda: round(self.direction * self.output * 1000), False),
            "present_input_voltage": (lambda: round(self._measured_voltage() * 10), False),
            "present_temperature": (lambda: max(0, min(255, round(self.temperature))), False),
            "moving": (moving, False),
            "moving_status": (moving_status, False),
            "realtime_tick": (lambda: int((self.t - self.powered_at) * 1000) % 32768, False),
            "hardware_error_status": (lambda: self.latched | self.live, False),
            "registered_instruction": (lambda: int(self.registered is not None), False),
            "backup_ready": (lambda: int(self.backup is not None), True),
        }
        return {name: how for name, how in live.items() if self.has(name)}


# -- Dynamixel AX (Protocol 1.0) ------------------------------------------------------------------

AX_VOLTAGE, AX_ANGLE, AX_OVERHEAT, AX_RANGE, AX_CHECKSUM, AX_OVERLOAD, AX_INSTRUCTION = (
    0x01,
    0x02,
    0x04,
    0x08,
    0x10,
    0x20,
    0x40,
)


class AXServo(SimServo):
    """Dynamixel AX-12A firmware (Protocol 1.0): joint mode within the CW/CCW angle limits,
    wheel mode when both limits are 0; Lock (47) = 1 freezes the EEPROM area until power-off.

    Present Position is the encoder count clamped to 0..1023 (beyond is the 60° dead zone).
    Overload and overheat set their error bits and, if enabled in Shutdown (18), drop torque;
    writing Torque Enable = 1 again clears them once the cause is gone.
    """

    def _validate(self, reg: Register, value: int, values: Mapping[str, int]) -> Refusal | None:
        # Lock (47) = 1: "EEPROM area cannot be modified" (current e-manual; the old AX-12 manual
        # froze RAM 36-49 too), and it stays set until the power is cycled
        if self.get("lock") and (reg.area == "EEPROM" or (reg.name == "lock" and not value)):
            return Refusal.ACCESS
        refusal = super()._validate(reg, value, values)
        if refusal is not None:
            return refusal
        within = self.get("cw_angle_limit") <= value <= self.get("ccw_angle_limit")
        if reg.name == "goal_position" and not self._wheel_mode() and not within:
            return Refusal.LIMIT
        return None

    def _wheel_mode(self) -> bool:
        return self.get("cw_angle_limit") == 0 and self.get("ccw_angle_limit") == 0

    def _velocity_mode(self) -> bool:
        return self._wheel_mode()

    def _goal_velocity_ticks(self) -> float:
        raw = self.get("moving_speed")
        frac = (raw & 0x3FF) / 1023.0
        return (-frac if raw & 0x400 else frac) * self.top_speed

    def _on_write(self, name: str, old: int, new: int) -> None:
        if name == "torque_enable" and new:
            self.latched = 0
            if not old:
                self.follower.reset(self.actual)
                self._plan(self.get("goal_position"))
        elif name in ("goal_position", "moving_speed"):
            if not self.torque_on and name == "goal_position":
                self._set("torque_enable", 1)  # AX: a goal write turns torque on
                self.follower.reset(self.actual)
            self._plan(self.get("goal_position"))

    def _plan(self, goal: int) -> None:
        f = self.follower
        speed = self.get("moving_speed") & 0x3FF
        unit = self.model.register("moving_speed").scale or 0.0
        vmax = speed * unit / self.model.position_scale if speed else self.top_speed
        f.plan(float(goal), min(vmax, self.top_speed), self.top_acceleration)

    _ERROR_BITS = (AX_VOLTAGE, AX_OVERHEAT, AX_OVERLOAD)

    def _protection(self) -> tuple[int, float]:
        return self.get("shutdown"), OVERLOAD_TIME

    def status_error(self) -> int:
        return (self.live | self.latched) & 0x7F

    def _on_power_on(self) -> None:
        self._set_goal_to_present()

    def _live_registers(self) -> dict[str, Live]:
        unit = self.model.register("present_speed").scale or 1.0

        def present_speed() -> int:
            speed = min(1023, round(abs(self.shaft_velocity) * self.model.position_scale / unit))
            return -speed if self.shaft_velocity < 0 else speed

        return {
            "present_position": (lambda: max(0, min(1023, round(self.actual))), False),
            "present_speed": (present_speed, False),
            "present_load": (lambda: round(max(-1.0, min(1.0, self.output)) * 1023), False),
            "present_voltage": (lambda: round(self._measured_voltage() * 10), False),
            "present_temperature": (lambda: max(0, min(255, round(self.temperature))), False),
            "moving": (lambda: int(self.follower.active or self.shaft_velocity != 0.0), False),
            "registered": (lambda: int(self.registered is not None), False),
        }


# -- Feetech SCS/STS --------------------------------------------------------------------------

FT_VOLTAGE, FT_ANGLE, FT_OVERHEAT, FT_OVERCURRENT, FT_OVERLOAD = 0x01, 0x02, 0x04, 0x08, 0x20


class FeetechServo(SimServo):
    """Feetech SCS/STS firmware: accepts what it is sent (no range errors; the motion is kept
    within the angle limits), Lock = 1 keeps EPROM writes in RAM only, Torque Enable = 128 makes
    the present position read mid-range by setting the homing offset (STS).

    Present Position = actual − Homing Offset, wrapped to one turn on STS (0..4095) and clamped on
    SCS (0..1023). Errors in Unloading Condition (19) drop torque; writing torque on clears them.
    """

    def _persist_eeprom(self) -> bool:
        return self.get("lock") == 0

    def _validate(self, reg: Register, value: int, values: Mapping[str, int]) -> Refusal | None:
        return None  # Feetech firmware stores whatever fits the field

    def _offset(self) -> int:
        return self._get_if("homing_offset")

    def _resolution(self) -> int:
        return self.model.position_max + 1

    def _wraps(self) -> bool:
        return self.model.protocol == "sts"

    def _present(self) -> int:
        value = round(self.actual - self._offset())
        if self._wraps():
            return value % self._resolution()
        return max(0, min(self.model.position_max, value))

    def _velocity_mode(self) -> bool:
        return self._get_if("operating_mode") == 1

    def _goal_velocity_ticks(self) -> float:
        return float(self.get("goal_speed"))

    def _on_write(self, name: str, old: int, new: int) -> None:
        if name == "torque_enable":
            if new == 128 and self.has("homing_offset"):
                offset = round(self.actual) - self.model.position_center
                offset = max(-2047, min(2047, offset))
                self._set("homing_offset", offset)
                if self._persist_eeprom():
                    reg = self.model.register("homing_offset")
                    self.image[reg.address : reg.address + reg.size] = self.mem[
                        reg.address : reg.address + reg.size
                    ]
                self._set("torque_enable", 0)
            elif new:
                self.latched = 0
                if not old:
                    self.follower.reset(self.actual)
                    self._plan(self.get("goal_position"))
        elif name in ("goal_position", "goal_speed", "acceleration") and self.torque_on:
            self._plan(self.get("goal_position"))

    def _plan(self, goal: int) -> None:
        f = self.follower
        lo, hi = self.get("min_angle_limit"), self.get("max_angle_limit")
        if not (lo == 0 and hi == 0):  # both 0: multi-turn, no limits
            goal = max(lo, min(hi, goal))
        present = self._present()
        delta = goal - present  # position mode moves within the turn, never across the wrap
        speed = abs(self.get("goal_speed"))
        acc = self.get("acceleration")
        acc_unit = (self.model.register("acceleration").scale or 0.0) / self.model.position_scale
        vmax = min(float(speed), self.top_speed) if speed else self.top_speed
        amax = min(acc * acc_unit, self.top_acceleration) if acc and acc_unit else self.top_acceleration
        f.plan(self.actual + delta, vmax, amax)

    _ERROR_BITS = (FT_VOLTAGE, FT_OVERHEAT, FT_OVERLOAD)

    def _protection(self) -> tuple[int, float]:
        return self.get("unloading_condition"), self._get_if("protection_time", 200) * 0.01

    def status_error(self) -> int:
        return (self.live | self.latched) & 0x7F

    def _on_power_on(self) -> None:
        self._set_goal_to_present()

    def _live_registers(self) -> dict[str, Live]:
        live: dict[str, Live] = {
            "present_position": (self._present, False),
            "present_speed": (lambda: max(-32767, min(32767, round(self.shaft_velocity))), True),
            "present_load": (lambda: round(max(-1.0, min(1.0, self.output)) * 1000), True),
            "present_current": (
                lambda: abs(round(self.output * self._get_if("protection_current", 500))),
                True,
            ),
            "present_voltage": (lambda: round(self._measured_voltage() * 10), False),
            "present_temperature": (lambda: max(0, min(255, round(self.temperature))), False),
            "moving": (lambda: int(self.follower.active or self.shaft_velocity != 0.0), False),
            "servo_status": (lambda: self.live | self.latched, False),
            "async_write_flag": (lambda: int(self.registered is not None), True),
        }
        return {name: how for name, how in live.items() if self.has(name)}


def start_ticks(model: ServoModel, position: float | None, position_ticks: float | None) -> float:
    """The encoder count a servo starts at, from ``position`` (rad, control-table scale: 0 rad is
    tick 0) or ``position_ticks``; default mid-range. The one definition for the Python API and
    sim config files. A position must be finite and, in rad, one the servo can be sent to (its
    Goal Position range), which also catches a large encoder count given as ``position``. In
    Python an integer ``position`` (other than 0, the same place either way) is refused: 20 is
    an encoder count far more often than 20 rad. (A sim config file's ``position`` is a TOML
    float field: its integers are read as rad, as the file's comment says.)"""
    if position is not None and position_ticks is not None:
        raise SimSettingError("give position (rad) or position_ticks, not both")
    if position_ticks is not None:
        if isinstance(position_ticks, bool) or not isinstance(position_ticks, numbers.Real):
            raise SimSettingError(f"position_ticks must be a finite encoder count, not {position_ticks!r}")
        if not math.isfinite(position_ticks):
            raise SimSettingError(f"position_ticks must be a finite encoder count, not {position_ticks!r}")
        return float(position_ticks)
    if position is None:
        return float(model.position_center)
    if isinstance(position, numbers.Integral) and not isinstance(position, bool) and position != 0:
        raise SimSettingError(
            f"position is in rad, as a float; {position} is an integer, which reads as an encoder "
            f"count: give position_ticks={position} for ticks, or position={position}.0 for rad"
        )
    goal = model.register(model.roles["goal_position"])
    lo = (goal.min if goal.min is not None else 0) * model.position_scale
    hi = (goal.max if goal.max is not None else 2 * model.position_center) * model.position_scale
    rad = _setting(
        "position",
        position,
        (lo, hi),
        f"rad ({model.name}'s Goal Position range; an encoder count is position_ticks)",
    )
    return rad / model.position_scale


def make_servo(
    model: ServoModel,
    servo_id: int = 1,
    *,
    position: float | None = None,
    position_ticks: float | None = None,
    registers: Mapping[str, int] | None = None,
    voltage: float | None = None,
    ambient: float = AMBIENT,
    t: float = 0.0,
) -> SimServo:
    """The simulated servo for ``model``, with its family's firmware (see :class:`SimServo`:
    ``position`` in rad, ``position_ticks`` an encoder count, as in a sim config file)."""
    families: dict[str, type[SimServo]] = {
        "dxl2": XServo,
        "dxl1": AXServo,
        "sts": FeetechServo,
        "scs": FeetechServo,
    }
    return families[model.protocol](
        model,
        servo_id,
        position=position,
        position_ticks=position_ticks,
        registers=registers,
        voltage=voltage,
        ambient=ambient,
        t=t,
    )
