"""The errors a servo bus raises: one hierarchy under :class:`smhw.errors.SmhwError`.

Every message names the servo and the register (or instruction) involved and, where there is a
fix, says it. The classes also inherit the matching built-in (``TimeoutError``, ``OSError``,
``ValueError``) so generic handlers keep working.

::

    SmhwError
    ├── ConfigError
    │   ├── BusUrlError            bad bus URL or option (lists the allowed keys/values)
    │   └── DriverNotFoundError    unknown driver name, or a plugin that cannot be loaded
    └── BusError                   anything that went wrong talking to a bus
        ├── PortError (OSError)    the port itself: missing device, no permission, busy, unplugged
        ├── NoReplyError (TimeoutError)      a servo did not answer (after N tries)
        ├── CorruptReplyError      a reply with a bad CRC/checksum or malformed (after N tries)
        ├── ServoStatusError       the servo answered with an error number / hardware error bits
        ├── ServoValueError (ValueError)     refused before sending: out of range, read-only, ...
        │   └── EepromTorqueError  EEPROM write while torque is on
        ├── UnknownServoError      a servo whose model number smhw has no table for
        ├── ServoRegisterError (also UnknownRegisterError)  register the model does not have
        ├── UnsupportedError (NotImplementedError)  not in this protocol (REBOOT on Feetech, ...)
        └── TorqueError            torque on/off failed for some servos (``failures`` lists them)
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import ClassVar

from smhw.errors import ConfigError, SmhwError
from smhw.servos import UnknownRegisterError


class BusUrlError(ConfigError):
    """A bus URL or bus option that is wrong; the message lists what is allowed."""


class DriverNotFoundError(ConfigError):
    """A driver name that is not registered, or whose module cannot be imported."""


class BusError(SmhwError):
    """Something went wrong talking to a servo bus.

    ``servo`` is the servo ID (None for the whole bus), ``register`` the register name or
    ``instruction`` the instruction involved, when known.
    """

    def __init__(
        self,
        message: str,
        *,
        servo: int | None = None,
        register: str | None = None,
        instruction: str | None = None,
    ) -> None:
        self.servo = servo
        self.register = register
        self.instruction = instruction
        super().__init__(message)


class PortError(BusError, OSError):
    """The serial port cannot be used: missing, no permission, busy, or gone mid-transaction."""

    def __init__(self, message: str, *, port: str) -> None:
        self.port = port
        super().__init__(message)


def _where(servo: int | None, register: str | None, instruction: str | None) -> str:
    what = f"servo {servo}" if servo is not None else "bus"
    if register is not None:
        what += f", register {register}"
    if instruction is not None:
        what += f" ({instruction})"
    return what


class _AfterTries(BusError):
    """A transaction that failed on every try; subclasses say how and what to check."""

    outcome: ClassVar[str]
    default_hint: ClassVar[str]

    def __init__(
        self,
        *,
        servo: int,
        instruction: str,
        register: str | None = None,
        tries: int = 1,
        detail: str = "",
    ) -> None:
        self.tries = tries
        hint = detail or self.default_hint
        super().__init__(
            f"{_where(servo, register, instruction)}: {self.outcome} after {tries} "
            f"{'try' if tries == 1 else 'tries'}; {hint}",
            servo=servo,
            register=register,
            instruction=instruction,
        )


class NoReplyError(_AfterTries, TimeoutError):
    """A servo sent no reply before the deadline, on every try."""

    outcome = "no reply"
    default_hint = "check its ID, baud rate, power and cable"


class CorruptReplyError(_AfterTries):
    """A reply arrived but was damaged (CRC/checksum mismatch, truncated, wrong length)."""

    outcome = "corrupt reply"
    default_hint = "noise on the line, a loose cable, or two servos sharing this ID"


class ServoStatusError(BusError):
    """The servo answered, reporting an error: an error number and/or hardware error bits.

    ``error_number`` is the instruction error (Dynamixel 2.0: 1..7, 0 for none); ``hardware_bits``
    the decoded hardware alarms (overload, overheating, input voltage, ...) as names.
    """

    def __init__(
        self,
        *,
        servo: int,
        instruction: str,
        register: str | None = None,
        status: int,
        error_number: int = 0,
        error_name: str = "",
        hardware_bits: Iterable[str] = (),
    ) -> None:
        self.status = status
        self.error_number = error_number
        self.error_name = error_name
        self.hardware_bits = tuple(hardware_bits)
        parts = []
        if error_number:
            parts.append(f"error {error_number} ({error_name})")
        if self.hardware_bits:
            parts.append("hardware error: " + ", ".join(self.hardware_bits))
        if not parts:
            parts.append(f"status byte 0x{status:02X}")
        super().__init__(
            f"{_where(servo, register, instruction)}: servo reports " + "; ".join(parts),
            servo=servo,
            register=register,
            instruction=instruction,
        )


class ServoValueError(BusError, ValueError):
    """A value or request refused before anything was sent (range, read-only, size)."""

    def __init__(self, message: str, *, servo: int | None, register: str) -> None:
        where = f"servo {servo}, register {register}" if servo is not None else f"register {register}"
        super().__init__(f"{where}: {message}", servo=servo, register=register)


class EepromTorqueError(ServoValueError):
    """An EEPROM register written while the servo's torque is on (the servo would refuse it)."""


class UnknownServoError(BusError):
    """A servo answered with a model number smhw has no control table for."""

    def __init__(self, *, servo: int, model_number: int, family: str, known: Iterable[str]) -> None:
        self.model_number = model_number
        super().__init__(
            f"servo {servo}: model number {model_number} is not a known {family} servo "
            f"(known: {', '.join(known)})",
            servo=servo,
        )


class ServoRegisterError(UnknownRegisterError, BusError):
    """A register name the servo's model does not have (the message names servo and model)."""

    def __init__(self, *, servo: int, model: str, name: str, known: Iterable[str]) -> None:
        UnknownRegisterError.__init__(self, model, name, known)
        message = f"servo {servo}: {self.args[0]}"
        self.args = (message,)
        self.servo = servo
        self.register = name
        self.instruction = None


class UnsupportedError(BusError, NotImplementedError):
    """An operation the bus's protocol does not have (e.g. REBOOT on Feetech)."""


class TorqueError(BusError):
    """Turning torque on or off failed for some servos; the others were still switched.

    ``failures`` maps each servo that failed to its error.
    """

    def __init__(self, *, on: bool, failures: dict[int, BusError]) -> None:
        self.failures = dict(failures)
        ids = ", ".join(str(i) for i in sorted(failures))
        first = failures[min(failures)]
        super().__init__(
            f"torque {'on' if on else 'off'} failed for servo(s) {ids} (the others were switched); "
            f"first error: {first}",
            servo=min(failures),
            register="torque_enable",
        )
