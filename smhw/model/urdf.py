"""Chains from URDF files (robot puppets): revolute joints, their origins, axes and limits.

Only what the servo loop needs is read: the joints on the path from ``base_link`` to
``tip_link``. Fixed joints on the path fold into the next joint's origin (or into the end point);
``continuous`` joints get limits of +-pi unless overridden; prismatic, planar and floating joints
are refused. Errors name the URDF file and line.
"""

from __future__ import annotations

import math
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from smhw.bundled import not_found, referenced
from smhw.errors import ConfigError
from smhw.model.chains import Joint
from smhw.model.rotations import rpy_matrix, transform
from smhw.tomlconf import KeyPath, TomlFile


@dataclass
class _Element:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[_Element] = field(default_factory=list)

    def child(self, tag: str) -> _Element | None:
        return next((c for c in self.children if c.tag == tag), None)


def _parse(path: Path) -> _Element:
    """A tiny element tree that remembers line numbers (ElementTree does not)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise not_found(path, "URDF file") from None
    parser = xml.parsers.expat.ParserCreate()
    stack: list[_Element] = []
    root: list[_Element] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        el = _Element(tag, attrs, parser.CurrentLineNumber)
        (stack[-1].children if stack else root).append(el)
        stack.append(el)

    def end(tag: str) -> None:
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        raise ConfigError(
            f"XML error: {xml.parsers.expat.ErrorString(exc.code)}", file=path, line=exc.lineno
        ) from None
    if not root or root[0].tag != "robot":
        raise ConfigError("not a URDF file: the root element must be <robot>", file=path, line=1)
    return root[0]


def _floats(path: Path, el: _Element, attr: str, n: int, default: str) -> np.ndarray:
    text = el.attrs.get(attr, default)
    try:
        vals = [float(v) for v in text.split()]
    except ValueError:
        vals = []
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ConfigError(
            f"<{el.tag} {attr}=...> needs {n} finite numbers (got {text!r})", file=path, line=el.line
        )
    return np.array(vals)


@dataclass(frozen=True)
class _UJoint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float] | None
    line: int


def read_joints(path: Path) -> dict[str, _UJoint]:
    """Joints of a URDF by child link."""
    robot = _parse(path)
    out: dict[str, _UJoint] = {}
    for el in robot.children:
        if el.tag != "joint":
            continue
        name = el.attrs.get("name", "")
        kind = el.attrs.get("type", "")
        parent = el.child("parent")
        child = el.child("child")
        if (
            not name
            or parent is None
            or child is None
            or "link" not in parent.attrs
            or "link" not in child.attrs
        ):
            raise ConfigError(
                "<joint> needs a name, <parent link=...> and <child link=...>", file=path, line=el.line
            )
        origin_el = el.child("origin")
        origin = np.eye(4)
        if origin_el is not None:
            xyz = _floats(path, origin_el, "xyz", 3, "0 0 0")
            rpy = _floats(path, origin_el, "rpy", 3, "0 0 0")
            origin = transform(rpy_matrix(rpy), xyz)
        axis_el = el.child("axis")
        axis = _floats(path, axis_el, "xyz", 3, "1 0 0") if axis_el is not None else np.array([1.0, 0.0, 0.0])
        limits = None
        limit_el = el.child("limit")
        if limit_el is not None and kind == "revolute":
            lo = _floats(path, limit_el, "lower", 1, "0")[0]
            hi = _floats(path, limit_el, "upper", 1, "0")[0]
            limits = (float(lo), float(hi))
        out[child.attrs["link"]] = _UJoint(
            name, kind, parent.attrs["link"], child.attrs["link"], origin, axis, limits, el.line
        )
    return out


def chain_from_urdf(
    file: TomlFile, where: KeyPath, spec: object, scale: float
) -> tuple[tuple[Joint, ...], np.ndarray]:
    """Joints from ``spec.base_link`` to ``spec.tip_link`` of ``spec.urdf``, and the end offset.

    ``spec`` is a :class:`smhw.model.config.ChainSpec`; the end point is ``spec.end.xyz`` in the
    tip link's frame. ``scale`` multiplies the URDF's lengths (1 for metres).
    """
    from smhw.model.config import ChainSpec

    assert isinstance(spec, ChainSpec) and spec.urdf and spec.base_link and spec.tip_link
    path = referenced(file.path, spec.urdf)
    if path is None:
        here = file.path.parent.resolve()
        raise file.error((*where, "urdf"), f"{spec.urdf} not found (looked beside this file, in {here})")
    joints_by_child = read_joints(path)
    path_joints: list[_UJoint] = []
    link = spec.tip_link
    while link != spec.base_link:
        uj = joints_by_child.get(link)
        if uj is None:
            raise file.error(
                [*where, "tip_link"],
                f"{spec.urdf}: no joint chain leads from {spec.base_link!r} to {spec.tip_link!r}",
            )
        path_joints.append(uj)
        link = uj.parent
    path_joints.reverse()
    out: list[Joint] = []
    pending = np.eye(4)
    seen: set[str] = set()
    for uj in path_joints:
        origin = uj.origin.copy()
        origin[:3, 3] *= scale
        if uj.kind == "fixed":
            pending = pending @ origin
            continue
        if uj.kind not in ("revolute", "continuous"):
            raise ConfigError(
                f"joint {uj.name!r} is {uj.kind!r}: the sensory-motor model handles revolute joints only",
                file=path,
                line=uj.line,
            )
        n = float(np.linalg.norm(uj.axis))
        if n < 1e-9:
            raise ConfigError(f"joint {uj.name!r} has a zero-length axis", file=path, line=uj.line)
        lo, hi = uj.limits if uj.limits is not None else (-math.pi, math.pi)
        override = spec.joint_overrides.get(uj.name)
        rest = None
        if override is not None:
            if override.limits is not None:
                lo, hi = override.limits
            elif override.limits_deg is not None:
                lo, hi = math.radians(override.limits_deg[0]), math.radians(override.limits_deg[1])
            rest = (
                override.rest
                if override.rest is not None
                else (math.radians(override.rest_deg) if override.rest_deg is not None else None)
            )
        if lo > hi:
            raise ConfigError(
                f"joint {uj.name!r}: lower limit {lo} is above upper limit {hi}", file=path, line=uj.line
            )
        rest = min(max(0.0, lo), hi) if rest is None else rest
        if not lo <= rest <= hi:
            raise file.error(
                [*where, "joint_overrides", uj.name], f"rest angle {rest} outside limits [{lo}, {hi}]"
            )
        out.append(Joint(uj.name, len(out) - 1, pending @ origin, uj.axis / n, lo, hi, rest))
        seen.add(uj.name)
        pending = np.eye(4)
    for name in spec.joint_overrides:
        if name not in seen:
            raise file.error(
                [*where, "joint_overrides", name], f"no movable joint {name!r} between the chain's links"
            )
    if not out:
        raise file.error(
            [*where, "tip_link"], f"no movable joint between {spec.base_link!r} and {spec.tip_link!r}"
        )
    end_xyz = np.array(spec.end.xyz, dtype=float) * scale if spec.end is not None else np.zeros(3)
    end_offset: np.ndarray = pending[:3, :3] @ end_xyz + pending[:3, 3]
    return tuple(out), end_offset
