"""The puppet as calibration sees it: its servos, their reference angles, and the file to write.

Calibration reads puppet configs with the runtime's loader (smhw.runtime.config) but must not
depend on the calibration it is about to replace: a corrupted or mismatched file has to be
reported, not trip the loader. :func:`load_uncalibrated` therefore loads the config with a
neutral calibration (every servo uncalibrated).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from smhw.bundled import resolve_config
from smhw.calibration.data import (
    Calibration,
    ServoCalibration,
    check_limits,
    default_path,
    load,
    require_servos,
    save,
)
from smhw.calibration.problems import CalibrationError, Problem
from smhw.errors import ConfigError
from smhw.runtime.buses import rest_angle
from smhw.runtime.config import Puppet, PuppetSpec, Servo, joint_limit_image, load_puppet, require_name
from smhw.servos import get_model
from smhw.tomlconf import load as load_toml

REFERENCE_POSE = "rest"
"""The pose calibration takes its references in: the body's rest pose (every joint at its
``rest`` angle; 0 unless the config says otherwise, e.g. the URDF zero pose of an arm)."""


def load_uncalibrated(path: str | Path) -> Puppet:
    """The puppet config at ``path`` (or a bundled config's name) with every servo uncalibrated,
    whatever calibration file exists."""
    path = resolve_config(path)
    file = load_toml(path)
    require_name(file)  # as load_puppet: the suggestion, not "name: required key is missing"
    spec = file.validate(PuppetSpec)
    neutral = Calibration(
        puppet=spec.name,
        servos={
            name: ServoCalibration.default(s.bus, s.id, get_model(s.model).name)
            for name, s in spec.servos.items()
        },
    )
    with tempfile.TemporaryDirectory(prefix="smhw-cal-") as tmp:
        return load_puppet(path, calibration=save(neutral, Path(tmp) / "neutral.toml"))


def reference_angle(puppet: Puppet, servo: Servo) -> float:
    """The servo angle (rad) of the reference pose."""
    return rest_angle(puppet, servo)


def servo_angle_limits(puppet: Puppet, servo: Servo) -> tuple[float, float]:
    """The servo angles its joints' limits allow (rad)."""
    return joint_limit_image(puppet.body, servo)


def resolve_servos(puppet: Puppet, names: Sequence[str]) -> list[str]:
    """``--joint`` values (servo names, or ``chain.joint`` of a joint a servo drives) -> servo names."""
    out: list[str] = []
    by_joint = {f"{c}.{j}": s.name for s in puppet.servos for c, j, _ in s.joints}
    known = {s.name for s in puppet.servos}
    for text in names:
        name = text if text in known else by_joint.get(text)
        if name is None:
            raise ConfigError(
                f"{text!r} is neither a servo of {puppet.name} ({', '.join(s.name for s in puppet.servos)}) "
                "nor a joint one of them drives (chain.joint)",
                key="--joint",
            )
        if name not in out:
            out.append(name)
    return out


def expected_servos(puppet: Puppet) -> dict[str, tuple[str, int, str]]:
    return {s.name: (s.bus, s.id, s.model.name) for s in puppet.servos}


def calibration_path(puppet: Puppet, given: str | Path | None) -> Path:
    return Path(given) if given is not None else default_path(puppet.name)


def load_checked(puppet: Puppet, path: Path) -> Calibration:
    """The calibration file at ``path``, checked against ``puppet``: of this puppet, its servos as
    configured, each range within what its joints allow. Any problem is a ConfigError naming
    the calibration file (and its line where there is one)."""
    cal = load(path)
    require_servos(cal, expected_servos(puppet), path, puppet.name)
    check_limits(cal, {s.name: servo_angle_limits(puppet, s) for s in puppet.servos}, path)
    return cal


def previous_calibration(
    puppet: Puppet, path: Path, *, partial: bool, overwrite: bool = False
) -> Calibration | None:
    """The calibration already at ``path`` that a new one builds on or replaces.

    Recalibrating some joints (``partial``) keeps the others from it, so it must exist, be valid
    and match the puppet. A full calibration replaces it; a corrupted or mismatched one is only
    replaced with ``overwrite`` (it is kept as ``<file>.bak``), never silently.
    """
    if not path.exists():
        if partial:
            raise CalibrationError(
                f"no calibration at {path} to keep the other joints from: calibrate the whole puppet first "
                "(without --joint), or name the file with --calibration"
            )
        return None
    try:
        cal = load_checked(puppet, path)
    except ConfigError as exc:
        if partial or not overwrite:
            raise CalibrationError(
                f"the existing calibration {path} cannot be used: {exc}",
                [
                    Problem(
                        None,
                        "fix or move the file away"
                        + ("" if partial else ", or pass --overwrite to replace it (a copy is kept as .bak)"),
                    )
                ],
            ) from None
        return None
    return cal
