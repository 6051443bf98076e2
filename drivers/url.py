"""Bus URLs: ``<driver>://<port>?<options>``, parsed into a driver name, a port and typed options.

Examples::

    dynamixel:///dev/ttyUSB0?baud=1000000&protocol=2
    dynamixel:///dev/ttyUSB1?protocol=1
    feetech:///dev/ttyACM0?baud=1000000
    dynamixel://COM3?baud=57600                      (Windows)
    sim://?servo=1:xl430-w250&servo=2:xl330-m288     (in-process simulator; see smhw.drivers.connect)

Each driver declares the option keys it accepts (:class:`Option`); an unknown key or a bad value
is a :class:`~smhw.drivers.errors.BusUrlError` that lists what is allowed.
"""

from __future__ import annotations

import numbers
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qsl, unquote, urlsplit

from smhw.drivers.errors import BusUrlError


@dataclass(frozen=True)
class Option:
    """One URL/keyword option of a driver: how to parse its text and what it means."""

    parse: Callable[[Any], Any]
    """Text (from a URL) or a Python value (a keyword) to the typed value; ValueError says what
    is allowed. One definition for both, so a keyword gets the URL's checks."""
    help: str
    repeat: bool = False  # may be given several times; the value is then a list


def int_option(lo: int, hi: int) -> Callable[[Any], int]:
    """A whole number in ``lo..hi``, from URL text or a Python keyword's value (an int or an
    integral numpy type; a float or a bool is refused, not truncated)."""

    def parse(text: Any) -> int:
        if isinstance(text, str):
            try:
                value = int(text)
            except ValueError:
                raise ValueError(f"{text!r} is not an integer") from None
        else:
            if isinstance(text, bool) or not hasattr(type(text), "__index__"):
                raise ValueError(f"{text!r} is not an integer")
            value = operator.index(text)
        if not lo <= value <= hi:
            raise ValueError(f"{value} is outside {lo}..{hi}")
        return value

    return parse


def float_option(lo: float, hi: float) -> Callable[[Any], float]:
    """A number in ``lo..hi`` (so finite), from URL text or a Python keyword's value."""

    def parse(text: Any) -> float:
        if isinstance(text, bool) or not isinstance(text, str | numbers.Real):
            raise ValueError(f"{text!r} is not a number")
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{text!r} is not a number") from None
        if not lo <= value <= hi:
            raise ValueError(f"{value} is outside {lo:g}..{hi:g}")
        return value

    return parse


def choice_option(*choices: str) -> Callable[[Any], str]:
    def parse(text: Any) -> str:
        if text not in choices:
            raise ValueError(f"{text!r} is not one of {', '.join(choices)}")
        return str(text)

    return parse


def str_option(text: Any) -> str:
    """Any text (a keyword's value must be a str too)."""
    if not isinstance(text, str):
        raise ValueError(f"{text!r} is not text")
    return text


BAUD_RANGE = (300, 10_000_000)
"""The baud rates (bps) smhw accepts anywhere: a URL's ``baud``, ``--baud``, a serial transport."""

parse_baud = int_option(*BAUD_RANGE)
"""A baud rate from text; a ValueError says what is allowed (``0 is outside 300..10000000``)."""

COMMON_OPTIONS: dict[str, Option] = {
    "baud": Option(parse_baud, "baud rate in bps (default 1000000)"),
    "retries": Option(int_option(0, 20), "extra tries after a lost or corrupt reply (default 2)"),
    "latency_ms": Option(
        float_option(0.0, 1000.0),
        "adapter latency added twice to every deadline (default: the FTDI latency timer, else 4 ms)",
    ),
}
"""Options every driver accepts."""


@dataclass(frozen=True)
class BusUrl:
    scheme: str
    port: str
    query: tuple[tuple[str, str], ...]
    text: str


def parse_bus_url(text: str) -> BusUrl:
    """Split a bus URL; the scheme names the driver (or ``sim``)."""
    if "://" not in text:
        raise BusUrlError(
            f"bus URL {text!r} has no scheme; write e.g. dynamixel:///dev/ttyUSB0?baud=1000000 "
            "or feetech:///dev/ttyACM0"
        )
    parts = urlsplit(text)
    if parts.fragment:
        raise BusUrlError(f"bus URL {text!r}: '#' is not allowed")
    port = unquote(parts.netloc + parts.path)
    try:
        query = tuple(parse_qsl(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query)))
    except ValueError as exc:
        raise BusUrlError(f"bus URL {text!r}: malformed query {parts.query!r} ({exc})") from None
    return BusUrl(parts.scheme.lower(), port, query, text)


def parse_options(url: BusUrl, spec: Mapping[str, Option]) -> dict[str, Any]:
    """The URL's query as typed keyword options, checked against ``spec``."""
    out: dict[str, Any] = {}
    allowed = ", ".join(sorted(spec))
    for key, text in url.query:
        option = spec.get(key)
        if option is None:
            raise BusUrlError(f"bus URL {url.text!r}: unknown option {key!r}; allowed: {allowed}")
        try:
            value = option.parse(text)
        except ValueError as exc:
            raise BusUrlError(f"bus URL {url.text!r}: option {key}: {exc} ({option.help})") from None
        if option.repeat:
            out.setdefault(key, []).append(value)
        elif key in out:
            raise BusUrlError(f"bus URL {url.text!r}: option {key!r} given twice")
        else:
            out[key] = value
    return out


def check_keywords(given: Mapping[str, Any], spec: Mapping[str, Option], where: str) -> dict[str, Any]:
    """Keyword options checked as :func:`parse_options` checks a URL's (the Python-API twin):
    unknown keys and bad values are a BusUrlError naming the option. Returns the typed values."""
    unknown: Sequence[str] = sorted(set(given) - set(spec))
    if unknown:
        raise BusUrlError(f"{where}: unknown option {unknown[0]!r}; allowed: {', '.join(sorted(spec))}")
    out: dict[str, Any] = {}
    for key, value in given.items():
        option = spec[key]
        try:
            if option.repeat and isinstance(value, list | tuple):
                out[key] = [option.parse(v) for v in value]
            else:
                out[key] = option.parse(value)
        except ValueError as exc:
            raise BusUrlError(f"{where}: option {key}: {exc} ({option.help})") from None
    return out
