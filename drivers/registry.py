"""Which driver class serves a driver name: smhw's own plus the ``smhw.drivers`` entry points.

Names map to ``"module:Class"`` strings and are imported only when a bus of that kind is opened,
so a broken optional driver breaks only itself: one that cannot be imported, is not a ServoBus
subclass, leaves abstract methods unimplemented or has a constructor that does not take a
transport and keyword options is refused with an error naming it when (and only when) its name
is used. A separate package adds a driver without touching
smhw by declaring, in its own pyproject.toml::

    [project.entry-points."smhw.drivers"]
    mydriver = "mypackage.bus:MyBus"     # a subclass of smhw.drivers.ServoBus

A plugin claiming one of smhw's own names (``dynamixel``, ``feetech``) does not replace it: smhw's
driver is used and a :class:`DriverPluginWarning` names the plugin. Two plugins claiming one
name break only that name (opening it names both). Never silent shadowing. Only registered names
are ever imported: a URL cannot make smhw import an arbitrary module.
"""

from __future__ import annotations

import importlib
import inspect
import warnings
from dataclasses import dataclass
from importlib import metadata
from typing import TYPE_CHECKING

from smhw.drivers.errors import DriverNotFoundError

if TYPE_CHECKING:
    from smhw.drivers.bus import ServoBus

ENTRY_POINT_GROUP = "smhw.drivers"

BUILTIN_DRIVERS: dict[str, str] = {
    "dynamixel": "smhw.drivers.dynamixel:DynamixelBus",
    "feetech": "smhw.drivers.feetech:FeetechBus",
}
"""smhw's own drivers (also found in a source checkout without install metadata)."""


@dataclass(frozen=True)
class DriverEntry:
    name: str
    target: str  # "module:Class"
    origin: str  # "smhw" or the distribution that declared the entry point


class DriverPluginWarning(UserWarning):
    """A driver plugin's entry point that smhw ignores (it claims one of smhw's own names)."""


_entries: dict[str, DriverEntry] | None = None
_clashes: dict[str, tuple[DriverEntry, DriverEntry]] = {}
"""Names two plugins claim: each breaks only itself (load_driver names both)."""


def _entry_point_entries() -> list[DriverEntry]:
    out = []
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        origin = f"{dist.name} {dist.version}" if dist is not None else "an installed package"
        out.append(DriverEntry(ep.name, ep.value.strip(), origin))
    return out


def driver_entries(*, refresh: bool = False) -> dict[str, DriverEntry]:
    """All usable driver names, merged on first use. A plugin claiming a built-in name is
    ignored with a DriverPluginWarning; a name two plugins claim is left out (see load_driver)."""
    global _entries
    if _entries is not None and not refresh:
        return _entries
    merged = {name: DriverEntry(name, target, "smhw") for name, target in BUILTIN_DRIVERS.items()}
    clashes: dict[str, tuple[DriverEntry, DriverEntry]] = {}
    for entry in _entry_point_entries():
        seen = merged.get(entry.name) or (clashes[entry.name][0] if entry.name in clashes else None)
        if seen is None:
            merged[entry.name] = entry
        elif seen.target == entry.target:
            continue  # the same class declared twice (an editable install and a wheel, say)
        elif seen.origin == "smhw":
            warnings.warn(
                DriverPluginWarning(
                    f"driver plugin {entry.origin} declares {entry.name!r} = {entry.target!r} in the "
                    f"{ENTRY_POINT_GROUP!r} entry points, but {entry.name!r} is smhw's own driver, which is "
                    "used; rename the plugin's entry point to use it"
                ),
                stacklevel=2,
            )
        else:
            merged.pop(entry.name, None)
            clashes[entry.name] = (seen, entry)
    _entries = merged
    _clashes.clear()
    _clashes.update(clashes)
    return merged


def driver_names() -> list[str]:
    return sorted(driver_entries())


def load_driver(name: str) -> type[ServoBus]:
    """The ServoBus subclass registered as ``name``; DriverNotFoundError naming the plugin and the
    cause if it cannot be used (checked before any bus is made)."""
    from smhw.drivers.bus import ServoBus

    entries = driver_entries()
    entry = entries.get(name)
    if entry is None:
        clash = _clashes.get(name)
        if clash is not None:
            a, b = clash
            raise DriverNotFoundError(
                f"driver name {name!r} is claimed twice: by {a.origin} ({a.target}) and by {b.origin} "
                f"({b.target}); uninstall one of them or rename its entry point in the "
                f"{ENTRY_POINT_GROUP!r} group"
            )
        known = sorted({*entries, *_clashes})
        raise DriverNotFoundError(f"unknown driver {name!r}; available drivers: {', '.join(known)}")
    module_name, _, attr = entry.target.partition(":")
    what = f"driver {name!r} ({entry.target}, from {entry.origin})"
    try:
        module = importlib.import_module(module_name)
        cls = getattr(module, attr) if attr else None
    except Exception as exc:  # an optional plugin may fail in any way; report which and why
        raise DriverNotFoundError(f"{what} cannot be loaded: {exc}") from exc
    if not (isinstance(cls, type) and issubclass(cls, ServoBus)):
        raise DriverNotFoundError(f"{what} is not a smhw.drivers.ServoBus subclass")
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(getattr(cls, "__abstractmethods__", ())))
        raise DriverNotFoundError(f"{what} cannot be used: it does not implement {missing}")
    try:
        inspect.signature(cls).bind(None, owns_transport=False)
    except TypeError as exc:
        raise DriverNotFoundError(
            f"{what} cannot be used: its constructor must take (transport, *, owns_transport=..., "
            f"options...) as ServoBus's does ({exc})"
        ) from None
    except ValueError:  # no signature to inspect (a C extension): let the call tell
        pass
    return cls
