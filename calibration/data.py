"""The calibration file: per servo, how model angles map to ticks, and where it is safe to go.

One source of truth: this file. The runtime converts with it (:meth:`ServoCalibration.ticks`), the
calibration CLI writes it (atomically, :func:`save`), and on start the runtime compares it with the
servos' EEPROM (homing offset, limits); it never rewrites EEPROM unless asked.

Conventions. Ticks are Present Position readings as the servo reports them, i.e. with the homing
offset stored in the servo's EEPROM already applied. A servo's "angle" is the model-space coordinate
it drives (a joint angle, or for a coupled servo the weighted sum of the joints it drives), in rad:

    ticks = reference_ticks + direction * (angle - reference_angle) / rad_per_tick
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Literal

import platformdirs
import tomli_w
from pydantic import Field, ValidationInfo, field_validator, model_validator

from smhw import __version__
from smhw.calibration.offsets import homing_offset_limit
from smhw.errors import ConfigError
from smhw.fileio import atomic_write_text
from smhw.servos import MODEL_NAMES, get_model
from smhw.tomlconf import INTEGER, Table
from smhw.tomlconf import load as load_toml

FORMAT_VERSION = 1
Direction = Annotated[Literal[1, -1], INTEGER]
"""Which way a servo's ticks run for a positive angle: the integer 1 or -1."""


class ServoCalibration(Table):
    """The calibration of one servo (one actuator of the puppet's servo map).

    Strict types (:class:`~smhw.tomlconf.Table`): a quoted number or ``true`` is refused, not
    coerced (a hand-edited file that says ``direction = true`` means something the file format
    has no word for).
    """

    bus: str = Field(min_length=1, description="bus name in the puppet config")
    id: Annotated[int, Field(ge=0, le=253)]
    model: str
    homing_offset: int = Field(0, description="raw signed Homing Offset value expected in EEPROM (0: none)")
    direction: Direction = 1
    range_min: int = Field(description="lowest safe Present Position, ticks")
    range_max: int = Field(description="highest safe Present Position, ticks")
    reference_ticks: int = Field(description="Present Position in the reference pose, ticks")
    reference_angle: float = Field(0.0, description="model angle of the reference pose, rad")

    @field_validator("model")
    @classmethod
    def _known_model(cls, value: str) -> str:
        if value not in MODEL_NAMES:
            raise ValueError(f"unknown servo model {value!r}; known models: {', '.join(MODEL_NAMES)}")
        return value

    @field_validator("homing_offset")
    @classmethod
    def _offset_honoured(cls, value: int, info: ValidationInfo) -> int:
        name = info.data.get("model")
        if name is None:  # the model was refused already
            return value
        m = get_model(name)
        limit = homing_offset_limit(m)
        if limit == 0:
            if value != 0:
                raise ValueError(f"must be 0: the {m.name} has no homing offset register")
        elif abs(value) > limit:
            why = (
                f"the {m.name} firmware ignores larger offsets in position mode, so the file's ticks "
                "would mean other angles"
                if m.position_mode_offset_limit == limit
                else f"the {m.name}'s Homing Offset register holds no more"
            )
            raise ValueError(f"must be within -{limit}..{limit}: {why}; calibrate the servo again")
        return value

    @field_validator("reference_angle")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError("must be a finite number of radians")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> ServoCalibration:
        m = get_model(self.model)
        if self.range_min >= self.range_max:
            raise ValueError(f"range_min ({self.range_min}) must be below range_max ({self.range_max})")
        for name in ("range_min", "range_max", "reference_ticks"):
            v = getattr(self, name)
            if not m.position_min <= v <= m.position_max:
                raise ValueError(
                    f"{name} {v} is outside the {m.name} position range {m.position_min}..{m.position_max}"
                )
        if not self.range_min <= self.reference_ticks <= self.range_max:
            raise ValueError(
                f"reference_ticks {self.reference_ticks} is outside range_min..range_max "
                f"({self.range_min}..{self.range_max})"
            )
        return self

    @classmethod
    def default(cls, bus: str, id: int, model: str) -> ServoCalibration:
        """Uncalibrated: mid-range is angle 0, direction +1, the whole position range allowed."""
        m = get_model(model)
        return cls(
            bus=bus,
            id=id,
            model=m.name,
            range_min=m.position_min,
            range_max=m.position_max,
            reference_ticks=m.position_center,
        )

    @property
    def rad_per_tick(self) -> float:
        return get_model(self.model).position_scale

    def ticks(self, angle: float) -> float:
        """Model angle (rad) -> Present/Goal Position ticks (unrounded, unclamped)."""
        return self.reference_ticks + self.direction * (angle - self.reference_angle) / self.rad_per_tick

    def angle(self, ticks: float) -> float:
        """Present Position ticks -> model angle (rad)."""
        return self.reference_angle + self.direction * (ticks - self.reference_ticks) * self.rad_per_tick

    def angle_range(self) -> tuple[float, float]:
        """The calibrated range as model angles (low, high), rad."""
        a, b = self.angle(self.range_min), self.angle(self.range_max)
        return (a, b) if a <= b else (b, a)


class Calibration(Table):
    """A puppet's calibration file."""

    format: Annotated[Literal[1], INTEGER] = 1
    puppet: str = Field(min_length=1)
    created: str = Field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    smhw_version: str = __version__
    reference_pose: str = Field("reference", description="name of the pose the references were taken in")
    servos: dict[str, ServoCalibration] = Field(default_factory=dict)

    def with_servo(self, name: str, cal: ServoCalibration) -> Calibration:
        """A copy with one servo's calibration replaced (recalibrating one joint keeps the rest)."""
        servos = dict(self.servos)
        servos[name] = cal
        return self.model_copy(
            update={
                "servos": servos,
                "created": datetime.now(UTC).isoformat(timespec="seconds"),
                "smhw_version": __version__,
            }
        )


def default_path(puppet: str) -> Path:
    """Where a puppet's calibration lives unless ``--calibration FILE`` says otherwise.

    ``$SMHW_CONFIG_DIR/calibration/<puppet>.toml`` if set, else the user's config directory
    (``~/.config/smhw/calibration/<puppet>.toml`` on Linux).
    """
    root = os.environ.get("SMHW_CONFIG_DIR")
    base = Path(root) if root else platformdirs.user_config_path("smhw")
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in puppet)
    return base / "calibration" / f"{safe}.toml"


def load(path: str | Path) -> Calibration:
    """Read and validate a calibration file; any problem is a ConfigError naming file, line and key."""
    doc = load_toml(path)
    fmt = doc.data.get("format")
    if isinstance(fmt, int) and fmt > FORMAT_VERSION:
        raise doc.error(
            ("format",), f"format {fmt} is newer than this smhw understands ({FORMAT_VERSION}); upgrade smhw"
        )
    return doc.validate(Calibration)


def save(cal: Calibration, path: str | Path) -> Path:
    """Write atomically: a temporary file in the same directory, fsync, then rename over the target.

    A reader never sees a half-written file, and a crash leaves the previous calibration intact.
    """
    data = cal.model_dump(mode="json")
    text = (
        f"# smhw calibration of {cal.puppet!r}; written by smhw {cal.smhw_version}.\n"
        "# Ticks are Present Position readings (homing offset applied); angles in rad.\n"
        + tomli_w.dumps(data)
    )
    return atomic_write_text(path, text, make_parents=True)


def check_destination(path: str | Path, *, default: bool = False) -> Path:
    """Check, before any step or EEPROM write, that :func:`save` can write ``path``.

    The file must not be a directory or read-only, and its directory must exist and take a new
    file (probed by creating and removing one). Only the user's own calibration directory
    (``default``: the path is :func:`default_path`'s) may be missing: save() creates it. A typo in
    ``--calibration DIR/x.toml`` is an error naming the path, never a new tree.
    """
    given = Path(path)
    target = Path(os.path.realpath(given))
    if target.is_dir():
        raise ConfigError(f"is a directory; give the file to write, e.g. {given / 'NAME.toml'}", file=given)
    if target.exists() and not os.stat(target).st_mode & 0o222:
        raise ConfigError(
            "is read-only: it cannot be replaced (make it writable, or choose another file)", file=given
        )
    folder = target.parent
    if not folder.exists():
        if not default:
            raise ConfigError(
                f"its directory {folder} does not exist: create it, or choose another file", file=given
            )
        while not folder.exists():  # save() creates the missing part: the first existing one must take it
            folder = folder.parent
    if not folder.is_dir():
        raise ConfigError(f"{folder} is not a directory", file=given)
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise ConfigError(f"cannot write in {folder}: {exc.strerror or exc}", file=given) from None
    os.close(fd)
    os.unlink(probe)
    return given


def require_servos(
    cal: Calibration, expected: dict[str, tuple[str, int, str]], source: str | Path, puppet: str | None = None
) -> None:
    """Check that a calibration is of ``puppet`` (its config's name; None: not checked) and covers
    its servos (name -> (bus, id, model)) as configured.

    A mismatch is an error naming the servo, never silently patched: the file may belong to
    another build of the puppet.
    """
    if puppet is not None and cal.puppet != puppet:
        raise ConfigError(
            f"this calibration is of puppet {cal.puppet!r}, not {puppet!r}: give the file of this puppet "
            f"with --calibration, or calibrate it (smhw calibrate)",
            file=source,
        )
    problems = []
    for name, (bus, sid, model) in expected.items():
        c = cal.servos.get(name)
        if c is None:
            problems.append(f"servo {name!r} is not calibrated")
        elif (c.bus, c.id, c.model) != (bus, sid, model):
            problems.append(
                f"servo {name!r} was calibrated as {c.model} id {c.id} on bus {c.bus!r}, "
                f"the config says {model} id {sid} on bus {bus!r}"
            )
    for name in sorted(set(cal.servos) - set(expected)):
        problems.append(f"servo {name!r} is in the calibration but not in the config")
    if problems:
        raise ConfigError("calibration does not match the puppet: " + "; ".join(problems), file=source)


def range_overlap_problem(c: ServoCalibration, lo: float, hi: float) -> tuple[str | None, str] | None:
    """Why a servo's calibrated range cannot serve joints that allow servo angles [lo, hi] (rad):
    (the key to name below the servo's table, or None for the table itself; the message), or None
    when the ranges overlap. The key is ``reference_angle`` when it lies outside [lo, hi] too (the
    likely mistake); otherwise direction, reference or range may be wrong."""
    a, b = c.angle_range()
    if not (b < lo or a > hi):
        return None
    key = "reference_angle" if not lo <= c.reference_angle <= hi else None
    return key, (
        f"its calibrated range [{a:.3f}, {b:.3f}] rad does not overlap what its joints allow "
        f"[{lo:.3f}, {hi:.3f}] rad: check direction, reference_ticks, reference_angle (rad) and the range"
    )


def check_limits(cal: Calibration, limits: Mapping[str, tuple[float, float]], source: str | Path) -> None:
    """Check that every servo's calibrated range overlaps the servo angles its joints allow
    (``limits``: name -> (low, high), rad); a ConfigError names the calibration file's line
    (:func:`range_overlap_problem`)."""
    for name, (lo, hi) in limits.items():
        c = cal.servos.get(name)
        problem = None if c is None else range_overlap_problem(c, lo, hi)
        if problem is not None:
            key, message = problem
            raise load_toml(source).error(("servos", name, *([key] if key else [])), message)
