"""Reading TOML files that users write, with errors that point at file, line and key.

``tomllib`` parses but forgets where things were. :func:`load` keeps the text so that a later
validation error (from pydantic or from hand-written checks) can be turned into a
:class:`~smhw.errors.ConfigError` naming the line of the offending key, via :class:`TomlFile.error`.

Every schema of such a file is a :class:`Table`: the one definition of how strict its values are.
"""

from __future__ import annotations

import ast
import inspect
import itertools
import re
import textwrap
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, GetCoreSchemaHandler, Strict, ValidationError
from pydantic_core import CoreSchema, core_schema

from smhw.bundled import not_found
from smhw.errors import ConfigError
from smhw.textsource import suggest

KeyPath = Sequence[str | int]
M = TypeVar("M", bound=BaseModel)

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"""^\s*("[^"]*"|'[^']*'|[A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-]+)*)\s*=""")


class Table(BaseModel):
    """Base of every schema of a file users write (body, puppet, calibration, targets, world, ...).

    Unknown keys are errors, and values are never converted from one TOML type to another
    (pydantic's strict mode): a quoted number (``rate = "100"``), ``true`` or ``1`` where the other
    belongs, a float where a whole number belongs (``id = 5.0``) are errors naming file, line and
    key. An integer is fine where a float belongs (``rate = 100``). Two kinds of field say so
    on their annotation, as strict mode alone would get them wrong: tuples take TOML arrays
    (:data:`ARRAY`), and a ``Literal`` of integers takes only integers (:data:`INTEGER`).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


ARRAY = Strict(False)
"""On a tuple field of a :class:`Table` (``Annotated[tuple[float, float], ARRAY]``): a TOML array
is taken, which strict mode refuses (it wants a Python tuple). The items stay strict."""


class _Integer:
    """See :data:`INTEGER`."""

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> CoreSchema:
        allowed = " or ".join(str(v) for v in typing.get_args(source))

        def integer(value: Any) -> Any:
            if type(value) is not int:
                raise ValueError(f"must be the integer {allowed}")
            return value

        return core_schema.no_info_before_validator_function(integer, handler(source))


INTEGER = _Integer()
"""On a ``Literal`` of integers in a :class:`Table` (``Annotated[Literal[1, -1], INTEGER]``): the
value must be written as one of those integers. pydantic's Literal, even strict, takes ``true``
and ``1.0`` for 1."""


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
        for own, errs in _by_value(exc.errors(), data):
            err = errs[0]
            loc = [*keyprefix, *own]
            msg = _describe(err) if len(errs) == 1 else _describe_union(errs, _unit_of(model, own))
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


def _follow(model: Any, path: Sequence[object]) -> tuple[list[Any], Any]:
    """The types the pydantic ``model`` allows at ``path``, found by following its annotations
    through tables, lists and unions; and the doc of the field the last key names (its
    description, else its docstring; None when no field has one)."""
    kinds: list[Any] = [model]
    doc: Any = None
    for part in path:
        nxt: list[Any] = []
        doc = None
        for kind in _members(kinds):
            origin = typing.get_origin(kind)
            if isinstance(kind, type) and issubclass(kind, BaseModel) and isinstance(part, str):
                name = next((n for n, f in kind.model_fields.items() if part in (n, f.alias)), None)
                if name is not None:
                    info = kind.model_fields[name]
                    doc = info.description or _attribute_docs(kind).get(name)
                    nxt.append(info.annotation)
            elif origin in (dict, Mapping) and isinstance(part, str):
                nxt.append(typing.get_args(kind)[1])
            elif origin in (list, tuple, Sequence) and isinstance(part, int):
                nxt.extend(typing.get_args(kind)[:1])
        kinds = nxt
    return kinds, doc


def _keys_at(model: Any, path: Sequence[object]) -> list[str]:
    """The keys the pydantic ``model`` allows at ``path`` (field names, or aliases); [] when they
    cannot be told."""
    keys: list[str] = []
    for kind in _members(_follow(model, path)[0]):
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


def _by_value(errors: Sequence[Any], data: Any) -> list[tuple[list[str | int], list[Any]]]:
    """pydantic's errors as (location in the file, errors there). A value that fits no member of a
    union gets one error per member, each at the value's location plus the member's name
    ("constrained-float", "literal['keep']"): those are told apart from keys by the data (a name
    that is not a key of the table there), dropped, and the member errors grouped into one."""
    out: list[tuple[list[str | int], list[Any]]] = []
    for err in errors:
        own, tagged = _file_location(err, data)
        if tagged and out and out[-1][0] == own and out[-1][1][0].get("_tagged"):
            out[-1][1].append(err)
            continue
        out.append((own, [{**err, "_tagged": tagged}]))
    return out


def _file_location(err: Any, data: Any) -> tuple[list[str | int], bool]:
    """The error's location with pydantic's union member names left out, and whether any was."""
    loc = list(err["loc"])
    own: list[str | int] = []
    tagged = False
    here = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(part, int):
            own.append(part)
            here = here[part] if isinstance(here, list) and 0 <= part < len(here) else None
        elif isinstance(here, Mapping) and part in here:
            own.append(part)
            here = here[part]
        elif last and err.get("type") in ("missing", "extra_forbidden"):
            own.append(part)  # a key the table lacks (or has but may not)
        else:
            tagged = True
    return own, tagged


_BOUNDS = {
    "less_than_equal": ("at most", "le"),
    "less_than": ("less than", "lt"),
    "greater_than_equal": ("at least", "ge"),
    "greater_than": ("more than", "gt"),
}
_KINDS = {
    "float_type": "a number",
    "float_parsing": "a number",
    "finite_number": "a finite number",
    "int_type": "a whole number",
    "int_parsing": "a whole number",
    "int_from_float": "a whole number",
    "string_type": "a string",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "dict_type": "a table",
    "model_type": "a table",
    "model_attributes_type": "a table",
    "list_type": "an array",
    "tuple_type": "an array",
}


def _describe_union(errs: Sequence[Any], unit: str | None) -> str:
    """One message for a value that fits none of a union's members: what each would allow."""
    allowed: list[str] = []
    for err in errs:
        kind, ctx = err.get("type", ""), err.get("ctx") or {}
        if kind in _BOUNDS and _BOUNDS[kind][1] in ctx:
            word, name = _BOUNDS[kind]
            bound = ctx[name]
            text = f"{word} {bound:g}" if isinstance(bound, float) else f"{word} {bound}"
            text += f" {unit}" if unit else ""
        elif kind == "literal_error" and "expected" in ctx:
            text = re.sub(r"'([^']*)'", r'"\1"', str(ctx["expected"]))  # as TOML writes a string
        elif kind in _KINDS:
            text = _KINDS[kind] + (f" in {unit}" if unit and _KINDS[kind].endswith("number") else "")
        else:
            text = str(err.get("msg", "valid")).removeprefix("Value error, ").removeprefix("Input should be ")
        if text not in allowed:
            allowed.append(text)
    msg = "must be " + ", or ".join(allowed)
    shown = repr(errs[0].get("input"))
    return msg + (f" (got {shown})" if "input" in errs[0] and len(shown) <= 60 else "")


_UNIT = re.compile(r"\((s|ms|µs|m|rad|rad/s|Hz|s\^2|V|°C|%)\)|^(s|ms|m|rad|rad/s|Hz)\b[ ,]")


def _unit_of(model: Any, path: Sequence[object]) -> str | None:
    """The unit a field's description (or docstring) gives, e.g. "Return Delay Time (s) ...", or
    "rad/s of the servo angle"; None when it gives none."""
    doc = _follow(model, path)[1]
    m = _UNIT.search(doc) if isinstance(doc, str) else None
    return (m.group(1) or m.group(2)) if m else None


def _attribute_docs(model: type) -> dict[str, str]:
    """The docstrings written under a model's fields (the project documents fields that way)."""
    out: dict[str, str] = {}
    for cls in reversed(model.__mro__):
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)) or cls is BaseModel:
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for a, b in itertools.pairwise(body):
            if (
                isinstance(a, ast.AnnAssign)
                and isinstance(a.target, ast.Name)
                and isinstance(b, ast.Expr)
                and isinstance(b.value, ast.Constant)
                and isinstance(b.value.value, str)
            ):
                out[a.target.id] = b.value.value
    return out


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
