"""smhw.sim: simulated servos on a simulated bus, byte-exact with the hardware.

In process::

    from smhw.sim import sim_bus
    from smhw.transport import SdkPort
    bus = sim_bus({1: "xl430-w250", 2: "xl330-m288"}, baudrate=1_000_000)
    port = SdkPort(bus.transport())          # what dynamixel_sdk / scservo_sdk take
    bus.servo(1).hand_to(1000, bus.clock.now())

Out of process: ``smhw sim serve --servo 1=xl430-w250`` (see docs/sim.md).
"""

from __future__ import annotations

import operator
from collections.abc import Mapping
from typing import SupportsIndex

from smhw.servos import get_model
from smhw.sim.bus import SimBus, SimBusError
from smhw.sim.clock import ClockError, MonotonicClock, VirtualClock
from smhw.sim.faults import FaultPlan
from smhw.sim.servo import AXServo, FeetechServo, Refusal, SimServo, SimSettingError, XServo, make_servo
from smhw.sim.transport import SimTransport

__all__ = [
    "AXServo",
    "ClockError",
    "FaultPlan",
    "FeetechServo",
    "MonotonicClock",
    "Refusal",
    "SimBus",
    "SimBusError",
    "SimServo",
    "SimSettingError",
    "SimTransport",
    "VirtualClock",
    "XServo",
    "make_servo",
    "sim_bus",
]


def sim_bus(
    servos: Mapping[int, str],
    *,
    baudrate: int | None = None,
    return_delay: int | None = None,
    faults: str | None = None,
    seed: int = 0,
) -> SimBus:
    """A bus of fresh servos ``{id: model name}`` on a virtual clock.

    ``baudrate`` (bps) is configured into every servo and used by the host; ``return_delay``
    (register units, 2 µs) likewise, e.g. 0 as LeRobot configures it. A value a servo cannot take
    is a :class:`SimBusError` naming the servo.
    """
    from smhw.sim.config import check_register

    made = []
    for sid, name in servos.items():
        model = get_model(name)
        regs: dict[str, int] = {}
        try:
            if baudrate is not None:
                regs[model.roles["baud_rate"]] = model.baud_value(baudrate)
            if return_delay is not None:
                if isinstance(return_delay, bool) or not isinstance(return_delay, SupportsIndex):
                    raise TypeError(f"return_delay must be a whole number (2 µs units), not {return_delay!r}")
                delay = model.roles["return_delay_time"]
                regs[delay] = check_register(model, delay, operator.index(return_delay))
        except (ValueError, TypeError) as exc:  # ConfigError is a ValueError
            reason = getattr(exc, "reason", str(exc))
            raise SimBusError(f"servo {sid} ({model.name}): {reason}") from None
        made.append(make_servo(model, sid, registers=regs))
    return SimBus(made, baudrate=baudrate, faults=faults, seed=seed)
