"""The sensory-motor model (Gibet et al., CSCC'99): kinematic chains driven toward targets.

>>> from smhw.model import Controller, Target, load_body
>>> ctl = Controller(load_body("human"))
>>> ids = ctl.add([Target("right_arm", 0.8, position=(0.30, -0.20, -0.25))])

The names below are loaded on first use (PEP 562), so ``import smhw.model`` (which every
``smhw.model.*`` import and the ``smhw`` command run) does not compile the loop's kernel.
See docs/model.md and docs/targets.md.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from smhw.model.chains import Body, Chain, Joint
    from smhw.model.config import load_body
    from smhw.model.controller import ChainStatus, Controller, ModelError, UnreachableTargetWarning
    from smhw.model.generate import generate
    from smhw.model.params import LoopParams
    from smhw.model.reference import ReferenceController
    from smhw.model.targets import (
        Target,
        TargetError,
        check_target,
        dumps_targets,
        load_targets,
        loads_targets,
        save_targets,
    )

_HOMES = {
    "Body": "chains",
    "Chain": "chains",
    "Joint": "chains",
    "load_body": "config",
    "ChainStatus": "controller",
    "Controller": "controller",
    "ModelError": "controller",
    "UnreachableTargetWarning": "controller",
    "generate": "generate",
    "LoopParams": "params",
    "ReferenceController": "reference",
    "Target": "targets",
    "TargetError": "targets",
    "check_target": "targets",
    "dumps_targets": "targets",
    "load_targets": "targets",
    "loads_targets": "targets",
    "save_targets": "targets",
}
"""Each exported name and the module it is defined in."""

__all__ = [
    "Body",
    "Chain",
    "ChainStatus",
    "Controller",
    "Joint",
    "LoopParams",
    "ModelError",
    "ReferenceController",
    "Target",
    "TargetError",
    "UnreachableTargetWarning",
    "check_target",
    "dumps_targets",
    "generate",
    "load_body",
    "load_targets",
    "loads_targets",
    "save_targets",
]


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'smhw.model' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"smhw.model.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
