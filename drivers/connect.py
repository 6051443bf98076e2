"""``open_bus``: from a URL (or a transport, or a simulated bus) to a ready :class:`ServoBus`.

The URL's scheme names the driver; the port is a serial device. ``sim://`` builds an in-process
simulated bus instead of opening a port, and the driver follows from the simulated servos'
protocol, so the real driver and the SDK's packet code run underneath either way::

    sim://?servo=1:xl430-w250&servo=2:xl330-m288&baud=1000000
    sim://?servo=1:sts3215&faults=drop:0.05&seed=3&return_delay=0
    sim:///home/me/arm-bus.toml        (smhw.sim's TOML bus description, docs/sim.md)

sim options: ``servo`` (repeatable, ``ID:MODEL`` or ``ID=MODEL``), ``baud``, ``return_delay``
(register units of 2 µs, for every servo), ``faults`` (smhw.sim's fault SPEC), ``seed``, plus the
driver's own options (``retries``, ``latency_ms``, ``fast_sync_read``). To keep a handle on the
simulated servos, build the bus with :func:`smhw.sim.sim_bus` and pass it to :func:`open_bus`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from smhw.drivers.bus import ServoBus
from smhw.drivers.errors import BusUrlError
from smhw.drivers.latency import latency_timer
from smhw.drivers.registry import load_driver
from smhw.drivers.url import (
    BusUrl,
    Option,
    check_keywords,
    int_option,
    parse_bus_url,
    parse_options,
    str_option,
)
from smhw.errors import ConfigError
from smhw.servos.model import UnknownModelError
from smhw.transport import Transport

if TYPE_CHECKING:
    from smhw.sim import SimBus

DEFAULT_BAUD = 1_000_000


class LatencyWarning(UserWarning):
    """The USB adapter's latency timer will slow every transaction (with the fix in the text)."""


def _servo_option(text: str) -> tuple[int, str]:
    if not isinstance(text, str):
        raise ValueError(f"{text!r} is not ID:MODEL text (e.g. '1:xl430-w250')")
    sep = ":" if ":" in text else "="
    sid, _, model = text.partition(sep)
    try:
        servo = int(sid)
    except ValueError:
        raise ValueError(f"{text!r} is not ID:MODEL (e.g. 1:xl430-w250)") from None
    if not model:
        raise ValueError(f"{text!r} is not ID:MODEL (e.g. 1:xl430-w250)")
    return servo, model.strip().lower()


SIM_OPTIONS: dict[str, Option] = {
    "servo": Option(_servo_option, "a simulated servo, ID:MODEL (repeat for each servo)", repeat=True),
    "return_delay": Option(int_option(0, 254), "Return Delay Time of every servo, 2 µs units"),
    "faults": Option(str_option, "fault SPEC of the simulated bus, e.g. drop:0.05,noise:1%"),
    "seed": Option(int_option(0, 2**63 - 1), "seed of the fault generator"),
}


def open_bus(target: str | Transport | SimBus, *, driver: str | None = None, **options: Any) -> ServoBus:
    """A bus for ``target``: a URL, a :class:`~smhw.transport.Transport`, or a SimBus.

    Keyword options are the URL's query keys (``baud``, ``retries``, ``latency_ms``,
    ``protocol``, ``fast_sync_read``, ...) and override them.
    """
    if isinstance(target, str):
        url = parse_bus_url(target)
        if url.scheme == "sim":
            return _open_sim_url(url, driver, options)
        if driver is not None and driver != url.scheme:
            raise BusUrlError(
                f"bus URL {target!r} names driver {url.scheme!r}, but driver={driver!r} was given"
            )
        cls = load_driver(url.scheme)
        opts = parse_options(url, cls.options)
        opts.update(check_keywords(options, cls.options, f"open_bus({target!r})"))
        if not url.port:
            raise BusUrlError(f"bus URL {target!r} names no port; write e.g. {url.scheme}:///dev/ttyUSB0")
        return _open_serial(cls, url.port, opts)
    sim_protocol = getattr(target, "protocol", None)
    if hasattr(target, "transport") and callable(target.transport) and isinstance(sim_protocol, str):
        return _open_sim(target, driver, options)  # type: ignore[arg-type]
    if driver is None:
        raise BusUrlError("open_bus(transport) needs driver=..., e.g. driver='dynamixel'")
    cls = load_driver(driver)
    opts = check_keywords(options, cls.options, f"open_bus(driver={driver!r})")
    return cls(target, **opts)  # type: ignore[arg-type]


def _open_serial(cls: type[ServoBus], port: str, opts: dict[str, Any]) -> ServoBus:
    from smhw.drivers.serial_transport import SerialTransport

    baud = int(opts.pop("baud", DEFAULT_BAUD))
    transport = SerialTransport(port, baud)
    timer = latency_timer(port)
    if timer is not None:
        if timer.too_high:
            warnings.warn(LatencyWarning(timer.advice()), stacklevel=3)
        opts.setdefault("latency_ms", float(timer.ms))
    try:
        return cls(transport, **opts)
    except BaseException:
        transport.close()
        raise


def _driver_for_protocol(protocol: str) -> tuple[str, dict[str, Any]]:
    if protocol == "dxl2":
        return "dynamixel", {"protocol": 2}
    if protocol == "dxl1":
        return "dynamixel", {"protocol": 1}
    return "feetech", {}


def _open_sim(sim: SimBus, driver: str | None, options: Mapping[str, Any]) -> ServoBus:
    name, implied = _driver_for_protocol(sim.protocol)
    if driver is not None and driver != name:
        raise BusUrlError(
            f"the simulated servos speak {sim.protocol}, which driver {name!r} serves, not {driver!r}"
        )
    cls = load_driver(name)
    opts = check_keywords({**implied, **options}, cls.options, "open_bus(<simulated bus>)")
    return cls(sim.transport(), **opts)


def _open_sim_url(url: BusUrl, driver: str | None, options: Mapping[str, Any]) -> ServoBus:
    from smhw.drivers.dynamixel import DynamixelBus
    from smhw.sim import SimBusError, sim_bus

    spec = {**DynamixelBus.options, **SIM_OPTIONS}  # every option a sim URL may carry
    opts = parse_options(url, spec)
    opts.update(check_keywords(options, spec, f"open_bus({url.text!r})"))
    items: list[tuple[int, str]] = opts.pop("servo", [])
    if url.port:
        stray = sorted({k for k in opts if k in SIM_OPTIONS or k == "baud"} | ({"servo"} if items else set()))
        if stray:
            where = f"the config file {url.port}"
            raise BusUrlError(f"bus URL {url.text!r}: {', '.join(stray)} belong in {where}, not the URL")
        from smhw.sim.config import build_bus, load_config

        bus = _open_sim(build_bus(load_config(url.port)), driver, opts)
        bus.sim = bus.transport.bus  # type: ignore[attr-defined]
        return bus
    if not items:
        raise BusUrlError(
            f"bus URL {url.text!r}: a sim URL needs servo=ID:MODEL items or a config file (sim:///path/bus.toml)"
        )
    _check_sim_servos(url, items, opts.get("baud"))
    try:
        sim = sim_bus(
            dict(items),
            baudrate=opts.pop("baud", None),
            return_delay=opts.pop("return_delay", None),
            faults=opts.pop("faults", None),
            seed=opts.pop("seed", 0),
        )
    except UnknownModelError as exc:
        raise BusUrlError(f"bus URL {url.text!r}: servo: {exc}") from None
    except (ConfigError, SimBusError) as exc:  # e.g. a fault aimed at a servo the URL does not have
        raise BusUrlError(f"bus URL {url.text!r}: {exc}") from None
    bus = _open_sim(sim, driver, opts)
    bus.sim = sim
    return bus


def _check_sim_servos(url: BusUrl, items: list[tuple[int, str]], baud: int | None) -> None:
    """The URL's servos checked by the rule ``smhw sim serve`` and a sim config file follow
    (:func:`smhw.sim.config.check_bus`: one protocol, each ID once and in range, a baud rate every
    servo runs at), its message naming the URL's item."""
    from smhw.servos import get_model
    from smhw.sim.config import BusSpec, ServoSpec, check_bus
    from smhw.tomlconf import KeyPath

    try:
        spec = BusSpec([ServoSpec(sid, get_model(name)) for sid, name in items], baud=baud)
    except UnknownModelError as exc:
        raise BusUrlError(f"bus URL {url.text!r}: servo: {exc}") from None

    def locate(path: KeyPath, message: str) -> BusUrlError:
        if path[0] == "servo":
            sid, name = items[int(path[1])]
            return BusUrlError(f"bus URL {url.text!r}: servo={sid}:{name}: {message}")
        return BusUrlError(f"bus URL {url.text!r}: {path[0]}: {message}")

    check_bus(spec, locate)
