"""Raw register values <-> SI units (rad, rad/s, rad/s², A, V, °C, s), from each model's table.

The scale of every register is defined once, in smhw.servos (``Register.scale``); this module
only applies it. Positions convert tick for tick (tick 0 is 0 rad): the zero of a joint, its
direction and its range are calibration, not units (smhw.calibration).

>>> from smhw.servos import get_model
>>> round(to_si(get_model("xl430-w250"), "present_position", 2048), 4)
3.1416
>>> from_si(get_model("sts3215"), "present_voltage", 7.4)
74
"""

from __future__ import annotations

import math
import numbers

from smhw.drivers.errors import ServoValueError
from smhw.servos import Register, ServoModel


def _scaled(model: ServoModel, register: str | Register, servo: int | None = None) -> Register:
    reg = model.register(register) if isinstance(register, str) else register
    if reg.scale is None:
        raise ServoValueError(
            f"has no unit conversion on {model.name} (it is a raw code or flag); read()/write() it raw",
            servo=servo,
            register=reg.name,
        )
    return reg


def to_si(model: ServoModel, register: str | Register, raw: int, servo: int | None = None) -> float:
    """``raw`` (signed, as the bus returns it) in the register's SI unit (``Register.unit``)."""
    return _scaled(model, register, servo).to_si(raw)


def from_si(model: ServoModel, register: str | Register, value: float, servo: int | None = None) -> int:
    """The nearest raw value for ``value`` in SI units; ServoValueError (naming ``servo`` and the
    register) if it is not a finite number or is outside the table range."""
    reg = _scaled(model, register, servo)
    assert reg.scale is not None
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ServoValueError(
            f"{value!r} is not a finite number of {reg.unit} ({model.name}); nothing was sent",
            servo=servo,
            register=reg.name,
        )
    raw = round(value / reg.scale)
    if (reg.min is not None and raw < reg.min) or (reg.max is not None and raw > reg.max):
        lo = reg.min * reg.scale if reg.min is not None else float("-inf")
        hi = reg.max * reg.scale if reg.max is not None else float("inf")
        raise ServoValueError(
            f"{value:g} {reg.unit} is outside {lo:g}..{hi:g} {reg.unit} ({model.name})",
            servo=servo,
            register=reg.name,
        )
    return raw
