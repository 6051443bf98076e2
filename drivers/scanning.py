"""Finding servos on a port: every driver, every baud rate asked for, one broadcast ping each.

Used by ``smhw scan`` and ``smhw doctor``; works on a serial device, a bus URL, or an already
open transport (a simulated bus in tests). The port is opened once and every driver runs over
that one transport in turn.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from smhw.drivers.bus import ServoBus
from smhw.drivers.connect import DEFAULT_BAUD, open_bus
from smhw.drivers.errors import BusError, BusUrlError
from smhw.drivers.registry import load_driver
from smhw.drivers.results import ServoInfo
from smhw.transport import Transport


@dataclass(frozen=True)
class Flavor:
    """One way of talking on the port: a driver and its options (e.g. Dynamixel protocol 1)."""

    driver: str
    options: tuple[tuple[str, Any], ...] = ()

    @property
    def label(self) -> str:
        opts = " ".join(f"{k}={v}" for k, v in self.options)
        return f"{self.driver} {opts}".strip()


def flavors(driver: str = "all", protocol: str = "2") -> list[Flavor]:
    """The drivers to try: ``driver`` is dynamixel, feetech, all, or a plugin's name."""
    dxl_protocols = {"1": (1,), "2": (2,), "all": (2, 1)}.get(protocol)
    if dxl_protocols is None:
        raise BusUrlError(f"--protocol must be 1, 2 or all, not {protocol!r}")
    dxl = [Flavor("dynamixel", (("protocol", p),)) for p in dxl_protocols]
    if driver == "all":
        return [*dxl, Flavor("feetech")]
    if driver == "dynamixel":
        return dxl
    load_driver(driver)  # an unknown name fails here, listing the known ones
    return [Flavor(driver)]


def parse_ids(text: str) -> list[int]:
    """``"0-252"``, ``"1,3,5-8"`` -> sorted IDs."""
    ids: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            first = int(lo)
            last = int(hi) if sep else first
        except ValueError:
            raise BusUrlError(f"--ids: {part!r} is not an ID or a range like 1-20") from None
        if not 0 <= first <= last <= 253:
            raise BusUrlError(f"--ids: {part!r} must lie within 0-253, low to high")
        ids.update(range(first, last + 1))
    if not ids:
        raise BusUrlError("--ids names no servo IDs")
    return sorted(ids)


def parse_bauds(text: str) -> list[int] | None:
    """``"all"`` -> None (every rate the driver supports); ``"1000000,57600"`` -> the rates."""
    if text.strip().lower() == "all":
        return None
    rates = []
    for part in text.split(","):
        try:
            rates.append(int(part))
        except ValueError:
            raise BusUrlError(f"--baud: {part!r} is not a baud rate (or 'all')") from None
    return rates


@dataclass
class Found:
    """A servo found by a scan, with what a quick look at it showed."""

    info: ServoInfo
    position: int | None = None
    voltage: float | None = None  # V
    temperature: float | None = None  # °C
    error: str | None = None  # hardware alarms or the reason the look failed
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        i = self.info
        return {
            "id": i.id,
            "model": i.model_name,
            "model_number": i.model_number,
            "firmware": i.firmware_text,
            "baud": i.baud,
            "driver": i.driver,
            "protocol": i.protocol,
            "position": self.position,
            "voltage": self.voltage,
            "temperature": self.temperature,
            "error": self.error,
        }


@contextmanager
def open_port(port: str | Transport, baud: int = DEFAULT_BAUD) -> Iterator[Transport]:
    """The transport behind ``port`` (a device path or bus URL), closed afterwards."""
    if not isinstance(port, str):
        yield port
        return
    if "://" in port:
        bus = open_bus(port)
        try:
            yield bus.transport
        finally:
            bus.close()
        return
    from smhw.drivers.serial_transport import SerialTransport

    transport = SerialTransport(port, baud)
    try:
        yield transport
    finally:
        transport.close()


def bus_for(flavor: Flavor, transport: Transport, **extra: Any) -> ServoBus:
    cls = load_driver(flavor.driver)
    return cls(transport, owns_transport=False, **dict(flavor.options), **extra)


@dataclass(frozen=True)
class Garbled:
    """Replies a scan heard but could not frame: the mark of two servos sharing an ID (or noise)."""

    flavor: Flavor
    baud: int
    ids: frozenset[int]
    """The IDs whose own pings were garbled (empty: the bytes named no ID, as in a broadcast ping)."""


def scan(
    transport: Transport,
    kinds: Sequence[Flavor],
    bauds: Iterable[int] | None,
    ids: Sequence[int],
    progress: Callable[[str, int], None] | None = None,
    look: bool = True,
    garbled: list[Garbled] | None = None,
) -> list[Found]:
    """Every servo that answers, for each driver and baud rate (None: all the driver supports).

    With ``look``, each servo's present position, voltage, temperature and hardware alarms are
    read as well (at the baud rate it was found at). Replies heard but not framed are appended to
    ``garbled`` when it is given.
    """
    found: list[Found] = []
    wanted = None if bauds is None else list(bauds)
    for kind in kinds:
        bus = bus_for(kind, transport)
        rates = wanted if wanted is not None else bus.supported_bauds()
        ids_here = [i for i in ids if i <= bus.max_id]
        tick = None if progress is None else functools.partial(progress, kind.label)
        hits = bus.scan(ids_here, rates, progress=tick)
        if garbled is not None:
            for rate, heard in sorted(bus.scan_garbled.items()):
                garbled.append(Garbled(kind, rate, frozenset(i for i in heard if i is not None)))
        entries = [Found(h) for h in hits]
        if look:
            _look(bus, entries)
        found.extend(entries)
    return _without_echoes(found)


def _without_echoes(found: list[Found]) -> list[Found]:
    """Drop an unknown-model hit where another driver recognised a servo at the same ID and baud.

    Dynamixel 1.0 and Feetech share their framing, so a Feetech servo also answers a Protocol 1.0
    ping, and shows up as an "unknown" Dynamixel too.
    """
    known = {(f.info.id, f.info.baud) for f in found if f.info.model is not None}
    return [f for f in found if f.info.model is not None or (f.info.id, f.info.baud) not in known]


def _look(bus: ServoBus, entries: list[Found]) -> None:
    home = bus.baudrate
    try:
        for entry in sorted(entries, key=lambda e: e.info.baud):
            model = entry.info.model
            if model is None:
                entry.error = "unknown model: no control table"
                continue
            if bus.baudrate != entry.info.baud:
                bus.set_baudrate(entry.info.baud)
            servo = entry.info.id
            try:
                bus.ping(servo)
                entry.position = _role(bus, servo, "present_position")
                volts = _role(bus, servo, "present_voltage")
                reg = model.role("present_voltage")
                entry.voltage = None if volts is None or reg is None else round(reg.to_si(volts), 2)
                temp = _role(bus, servo, "present_temperature")
                entry.temperature = None if temp is None else float(temp)
                alarms = bus.hardware_errors(servo)
                entry.error = ", ".join(alarms) if alarms else None
            except BusError as exc:
                entry.error = str(exc)
    finally:
        if bus.baudrate != home:
            bus.set_baudrate(home)


def _role(bus: ServoBus, servo: int, role: str) -> int | None:
    model = bus.model(servo)
    name = model.roles.get(role)
    return None if name is None else bus.read(servo, name)
