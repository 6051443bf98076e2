"""The data model of a servo control table: registers and the servo models that hold them.

A control table is data, defined once per servo family (``dynamixel_x``, ``dynamixel_ax``,
``feetech``) and read by both the simulator (what a servo stores and refuses) and the drivers (what
a host may read and write, and how to convert it). Values on the wire are raw unsigned fields;
:meth:`Register.to_raw` / :meth:`Register.from_raw` apply the family's sign convention.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

from smhw.errors import ConfigError, SmhwError

Protocol = Literal["dxl2", "dxl1", "sts", "scs"]
Access = Literal["R", "RW"]
Area = Literal["EEPROM", "RAM"]
Sign = Literal["unsigned", "twos", "sign_magnitude"]
Encoder = Literal["wrapping", "counting", "clamped"]

ROLES = (
    "model_number",
    "firmware_version",
    "id",
    "baud_rate",
    "return_delay_time",
    "status_return_level",
    "homing_offset",
    "min_position_limit",
    "max_position_limit",
    "temperature_limit",
    "min_voltage_limit",
    "max_voltage_limit",
    "torque_enable",
    "goal_position",
    "goal_velocity",
    "acceleration",
    "present_position",
    "present_velocity",
    "present_load",
    "present_current",
    "present_voltage",
    "present_temperature",
    "moving",
    "hardware_error",
    "lock",
)
"""Cross-family meanings. Generic code (runtime, calibration, doctor) asks a model for the register
that plays a role (``model.role("present_voltage")``) instead of hard-coding each family's name."""


class UnknownModelError(ConfigError):
    """A servo model name smhw does not know."""


class UnknownRegisterError(SmhwError, KeyError):
    """A register name that the servo model does not have."""

    def __init__(self, model: str, name: str, known: Iterable[str]) -> None:
        self.model = model
        self.name = name
        close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.5)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        super().__init__(f"{model} has no register {name!r}{hint}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


@dataclass(frozen=True)
class Register:
    """One control-table item, as the manual describes it.

    ``min``/``max`` bound the signed value a host may write (None: not bounded by the table);
    ``bounded_by`` names a register whose value bounds this one symmetrically at run time
    (e.g. ``goal_velocity`` within ±``velocity_limit``). ``scale`` converts one raw unit to SI
    (rad, rad/s, rad/s², A, V, degC, s) or to the unit in ``unit`` when there is no SI unit (%).
    """

    name: str
    address: int
    size: int
    access: Access
    area: Area
    default: int | None = None
    min: int | None = None
    max: int | None = None
    unit: str = ""
    scale: float | None = None
    sign: Sign = "unsigned"
    sign_bit: int | None = None
    bounded_by: str | None = None

    @property
    def writable(self) -> bool:
        return self.access == "RW"

    def to_raw(self, value: int) -> int:
        """Signed value -> unsigned field of ``size`` bytes; ValueError when it cannot be encoded."""
        bits = 8 * self.size
        if self.sign == "twos":
            if not -(1 << (bits - 1)) <= value < (1 << (bits - 1)):
                raise ValueError(f"{self.name}: {value} does not fit {self.size} signed bytes")
            return value & ((1 << bits) - 1)
        if self.sign == "sign_magnitude":
            assert self.sign_bit is not None
            mag = abs(value)
            if mag >= (1 << self.sign_bit):
                raise ValueError(
                    f"{self.name}: magnitude {mag} exceeds {(1 << self.sign_bit) - 1} "
                    f"(sign bit {self.sign_bit})"
                )
            return mag | (1 << self.sign_bit) if value < 0 else mag
        if not 0 <= value < (1 << bits):
            raise ValueError(f"{self.name}: {value} does not fit {self.size} unsigned bytes")
        return value

    def from_raw(self, raw: int) -> int:
        """Unsigned field -> signed value, by the register's sign convention."""
        bits = 8 * self.size
        raw &= (1 << bits) - 1
        if self.sign == "twos":
            return raw - (1 << bits) if raw & (1 << (bits - 1)) else raw
        if self.sign == "sign_magnitude":
            assert self.sign_bit is not None
            mag = raw & ((1 << self.sign_bit) - 1)  # bits above the sign bit carry nothing
            return -mag if raw & (1 << self.sign_bit) else mag
        return raw

    def check(self, value: int) -> None:
        """Raise ValueError naming the register and its range when ``value`` is outside it."""
        lo = self.min if self.min is not None else None
        hi = self.max if self.max is not None else None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ValueError(f"{self.name}: {value} is outside {lo}..{hi}")

    def to_si(self, value: int) -> float:
        if self.scale is None:
            raise ValueError(f"{self.name} has no unit conversion")
        return value * self.scale


@dataclass(frozen=True)
class ServoModel:
    """A servo model: identity, protocol, physical facts and its control table.

    ``position_scale`` is rad per position tick and ``position_center`` the tick of the middle of
    the range; ``max_speed`` (rad/s, no load, nominal voltage) and ``stall_torque`` (N·m) come from
    the vendor's specification and feed the simulator's dynamics and the runtime's velocity limits.

    How the firmware turns the shaft into Present Position (servo-protocols.md §3, §4.4), read by
    both the simulator and calibration:

    - ``encoder``: "wrapping" (Feetech STS: present = (shaft - offset) mod one turn), "counting"
      (Dynamixel X: present = shaft + offset, counted over turns while torque is off, brought back
      within one turn at power-on, REBOOT and torque on in position mode) or "clamped" (AX, SCS:
      no offset, the reading stops at the ends of the sensor).
    - ``homing_offset_sign``: change of Present Position per unit of Homing Offset (+1, -1, 0 = none).
    - ``position_mode_offset_limit``: largest |Homing Offset| the firmware honours in (current-based)
      position mode (Dynamixel X: 1024, e-manual Homing Offset (20)); None where the register
      range is the only limit.
    """

    name: str
    model_number: int
    protocol: Protocol
    registers: Mapping[str, Register]
    roles: Mapping[str, str]
    baud_rates: Mapping[int, int]
    position_scale: float
    position_min: int
    position_max: int
    nominal_voltage: float
    max_speed: float
    stall_torque: float
    byteorder: Literal["little", "big"] = "little"
    encoder: Encoder = "clamped"
    homing_offset_sign: int = 0
    position_mode_offset_limit: int | None = None
    _by_address: Mapping[int, Register] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ordered = dict(sorted(self.registers.items(), key=lambda kv: kv[1].address))
        object.__setattr__(self, "registers", MappingProxyType(ordered))
        object.__setattr__(self, "roles", MappingProxyType(dict(self.roles)))
        object.__setattr__(self, "baud_rates", MappingProxyType(dict(self.baud_rates)))
        object.__setattr__(self, "_by_address", MappingProxyType({r.address: r for r in ordered.values()}))
        for role, reg in self.roles.items():
            if role not in ROLES:
                raise ValueError(f"{self.name}: unknown role {role!r}")
            if reg not in self.registers:
                raise ValueError(f"{self.name}: role {role!r} names missing register {reg!r}")

    @property
    def position_center(self) -> int:
        return (self.position_min + self.position_max + 1) // 2

    @property
    def firmware(self) -> int:
        """The firmware version the (simulated) servo reports: its firmware register's default."""
        default = self.registers[self.roles["firmware_version"]].default
        assert default is not None
        return default

    @property
    def default_baud(self) -> int:
        """The factory baud rate in bps."""
        default = self.registers[self.roles["baud_rate"]].default
        assert default is not None
        return self.baud_rates[default]

    @property
    def ticks_per_turn(self) -> float:
        return 2 * 3.141592653589793 / self.position_scale

    def register(self, name: str) -> Register:
        try:
            return self.registers[name]
        except KeyError:
            raise UnknownRegisterError(self.name, name, self.registers) from None

    def role(self, role: str) -> Register | None:
        """The register playing ``role`` (see ROLES) on this model, or None if the model has none."""
        if role not in ROLES:
            raise KeyError(f"unknown role {role!r}; roles are {', '.join(ROLES)}")
        name = self.roles.get(role)
        return self.registers[name] if name is not None else None

    def at(self, address: int) -> Register | None:
        """The register that starts at ``address``, or None."""
        return self._by_address.get(address)

    def baud_value(self, bps: int) -> int:
        """The Baud Rate register value for ``bps``; ValueError listing the supported rates."""
        for value, rate in self.baud_rates.items():
            if rate == bps:
                return value
        rates = ", ".join(str(r) for r in sorted(set(self.baud_rates.values())))
        raise ValueError(f"{self.name} does not support {bps} bps; supported: {rates}")


def make_registers(rows: Iterable[tuple], eeprom_below: int) -> dict[str, Register]:
    """Build registers from compact table rows.

    A row is ``(address, size, name, access, default, min, max, unit, scale)`` optionally followed by
    ``sign``, ``sign_bit`` and ``bounded_by``; the area follows from the address (EEPROM below
    ``eeprom_below``).
    """
    out: dict[str, Register] = {}
    for row in rows:
        address, size, name, access, default, lo, hi, unit, scale, *rest = row
        sign: Sign = rest[0] if len(rest) > 0 else "unsigned"
        sign_bit = rest[1] if len(rest) > 1 else None
        bounded_by = rest[2] if len(rest) > 2 else None
        if name in out:
            raise ValueError(f"duplicate register {name!r}")
        out[name] = Register(
            name=name,
            address=address,
            size=size,
            access=access,
            area="EEPROM" if address < eeprom_below else "RAM",
            default=default,
            min=lo,
            max=hi,
            unit=unit,
            scale=scale,
            sign=sign,
            sign_bit=sign_bit,
            bounded_by=bounded_by,
        )
    return out
