"""Reading TOML files that users write, with errors that point at file, line and key.

``tomllib`` parses but forgets where things were. :func:`load` keeps the text so that a later
validation error (from pydantic or from hand-written checks) can be turned into a
:class:`~smhw.errors.ConfigError` naming the line of the offending key, via :class:`TomlFile.error`.
"""

from __future__ import annotations

import re
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from smhw.bundled import not_found
from smhw.errors import ConfigError
from smhw.textsource import suggest

KeyPath = Sequence[str | int]
M = TypeVar("M", bound=BaseModel)

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"""^\s*("[^"]*"|'[^']*'|[A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-]+)*)\s*=""")


def _split_dotted(key: str) -> list[str]:
    return [part.strip().strip("\"'") for part in key.split(".")]


@dataclass(frozen=True)
class TomlFile:
    """A parsed TOML file together with its text, for locating keys."""

    path: Path
    text: str
    data: dict[str, Any]

    def line_of(self, keypath: KeyPath) -> int | None:
        """Best-effort 1-based line of ``keypath`` (e.g. ``("target", 2, "tau")``); None if not found.

        Walks table headers (``[a.b]``, ``[[a]]`` with per-array counters) and ``key =`` lines.
        A path into an inline table or array resolves to the line of its outermost key.
        """
        want = [str(k) for k in keypath]
        if not want:
            return None
        counters: dict[tuple[str, ...], int] = {}
        table: list[str] = []
        best: int | None = None
        best_len = -1
        for lineno, line in enumerate(self.text.splitlines(), start=1):
            head = _HEADER.match(line)
            if head and not line.lstrip().startswith("#"):
                names = _split_dotted(head.group(2))
                if head.group(1) == "[[":
                    key = tuple(names)
                    counters[key] = counters.get(key, -1) + 1
                    table = [*names[:-1], names[-1], str(counters[key])]
                else:
                    table = names
                matched = _prefix_len(table, want)
                if matched == len(table) and matched > best_len:
                    best, best_len = lineno, matched
                continue
            m = _KEY.match(line)
            if not m:
                continue
            full = table + _split_dotted(m.group(1))
            matched = _prefix_len(full, want)
            if (matched == len(full) and matched > best_len) or (matched == len(want) and matched > best_len):
                best, best_len = lineno, matched
        return best

    def error(self, keypath: KeyPath, message: str) -> ConfigError:
        """A ConfigError for ``keypath`` with its line, ready to raise."""
        return ConfigError(message, file=self.path, line=self.line_of(keypath), key=format_key(keypath))

    def validate(self, model: type[M], data: Any = None, keyprefix: KeyPath = ()) -> M:
        """Validate ``data`` (default: the whole file) with a pydantic model.

        All problems are reported at once, one per line, each with its file:line and key.
        """
        try:
            return model.model_validate(self.data if data is None else data)
        except ValidationError as exc:
            raise self._from_validation(exc, keyprefix, model, self.data if data is None else data) from None

    def _from_validation(
        self, exc: ValidationError, keyprefix: KeyPath, model: type, data: Any
    ) -> ConfigError:
        problems = []
        first: tuple[KeyPath, str] | None = None
        for err in exc.errors():
            own = [p for p in err["loc"] if not _is_union_tag(p)]
            loc = [*keyprefix, *own]
            msg = _describe(err)
            key = msg.split(" ", 1)[0]
            if err.get("type") == "value_error" and key in _table_at(data, own):
                loc.append(key)  # a check across a table's keys that names one: point at that key's line
            if err.get("type") == "extra_forbidden" and own and isinstance(own[-1], str):
                allowed = _keys_at(model, own[:-1])
                if allowed:
                    msg = f"unknown key; {suggest(own[-1], allowed, 'the keys allowed here')}"
            if first is None:
                first = (loc, msg)
            line = self.line_of(loc)
            where = f"{self.path}:{line}" if line else str(self.path)
            problems.append(f"{where}: {format_key(loc) or '(top level)'}: {msg}")
        assert first is not None
        if len(problems) == 1:
            return self.error(first[0], first[1])
        combined = self.error(first[0], first[1])
        combined.args = ("\n".join(problems),)
        return combined


def _table_at(data: Any, path: Sequence[object]) -> Mapping[str, Any]:
    """The table at ``path`` in parsed TOML data ({} when the path leads elsewhere)."""
    for part in path:
        if isinstance(data, Mapping) and isinstance(part, str):
            data = data.get(part)
        elif isinstance(data, list) and isinstance(part, int) and 0 <= part < len(data):
            data = data[part]
        else:
            return {}
    return data if isinstance(data, Mapping) else {}


def _keys_at(model: Any, path: Sequence[object]) -> list[str]:
    """The keys the pydantic ``model`` allows at ``path`` (field names, or aliases), found by
    following its annotations through tables, lists and unions; [] when they cannot be told."""
    kinds = [model]
    for part in path:
        nxt: list[Any] = []
        for kind in _members(kinds):
            origin = typing.get_origin(kind)
            if isinstance(kind, type) and issubclass(kind, BaseModel) and isinstance(part, str):
                field = next((f for n, f in kind.model_fields.items() if part in (n, f.alias)), None)
                if field is not None:
                    nxt.append(field.annotation)
            elif origin in (dict, Mapping) and isinstance(part, str):
                nxt.append(typing.get_args(kind)[1])
            elif origin in (list, tuple, Sequence) and isinstance(part, int):
                nxt.extend(typing.get_args(kind)[:1])
        kinds = nxt
    keys: list[str] = []
    for kind in _members(kinds):
        if isinstance(kind, type) and issubclass(kind, BaseModel):
            keys += [f.alias or n for n, f in kind.model_fields.items()]
    return keys


def _members(kinds: Sequence[Any]) -> list[Any]:
    """The types of ``kinds`` with unions, Optional and Annotated opened up."""
    out: list[Any] = []
    todo = list(kinds)
    while todo:
        kind = todo.pop(0)
        origin = typing.get_origin(kind)
        if origin is typing.Annotated:
            todo.insert(0, typing.get_args(kind)[0])
        elif origin in (typing.Union, types.UnionType):
            todo[:0] = list(typing.get_args(kind))
        else:
            out.append(kind)
    return out


def _is_union_tag(part: object) -> bool:
    # pydantic inserts the union member's name (e.g. "function-after[...]") into the location
    return isinstance(part, str) and ("[" in part or part.startswith("function-"))


def _describe(err: Any) -> str:
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        return "unknown key (not allowed here; check the spelling)"
    if kind == "missing":
        return "required key is missing"
    msg = str(err.get("msg", "invalid value"))
    msg = msg.removeprefix("Value error, ")
    if "input" in err and kind not in ("missing",):
        shown = repr(err["input"])
        if len(shown) <= 60:
            msg += f" (got {shown})"
    return msg


def _prefix_len(have: Sequence[str], want: Sequence[str]) -> int:
    n = 0
    for a, b in zip(have, want, strict=False):
        if a != b:
            break
        n += 1
    return n


def format_key(keypath: KeyPath) -> str:
    """``("target", 2, "tau")`` -> ``target[2].tau``."""
    out = ""
    for part in keypath:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def load(path: str | Path) -> TomlFile:
    """Read and parse a TOML file; a missing file or a syntax error becomes a ConfigError."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise not_found(p) from None
    except IsADirectoryError:
        raise ConfigError("is a directory, expected a TOML file", file=p) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not UTF-8 text ({exc.reason})", file=p) from None
    return loads(text, p)


def loads(text: str, path: str | Path = "<string>") -> TomlFile:
    """Parse TOML text; ``path`` is only used in messages."""
    p = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
        reason = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(exc))
        line = int(m.group(1)) if m else None
        col = int(m.group(2)) if m else None
        raise ConfigError(f"TOML syntax error: {reason}", file=p, line=line, column=col) from None
    return TomlFile(path=p, text=text, data=data)
