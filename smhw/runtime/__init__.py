"""smhw.runtime: the fixed-rate loop that streams the sensory-motor model's joint commands to servos.

>>> from smhw.runtime import load_puppet, play, simulated_buses
>>> puppet = load_puppet("configs/signer.toml")
>>> result = play(puppet, targets, simulated_buses(puppet))      # doctest: +SKIP

Config format, joint map, safety policies and the recording: docs/runtime.md.
"""

from smhw.runtime.buses import Link, simulated_buses
from smhw.runtime.checks import (
    STARTUP_CHECKS,
    CheckContext,
    Finding,
    StartupError,
    StartupInterrupted,
    register_check,
)
from smhw.runtime.clock import Clock, MonotonicClock, VirtualClock
from smhw.runtime.config import Puppet, Servo, load_puppet
from smhw.runtime.jointmap import GoalLimiter, JointMap
from smhw.runtime.session import CycleHook, CycleInfo, PlayResult, ServoReport, Session, SessionError, play
from smhw.runtime.watchdog import FaultEvent

__all__ = [
    "STARTUP_CHECKS",
    "CheckContext",
    "Clock",
    "CycleHook",
    "CycleInfo",
    "FaultEvent",
    "Finding",
    "GoalLimiter",
    "JointMap",
    "Link",
    "MonotonicClock",
    "PlayResult",
    "Puppet",
    "Servo",
    "ServoReport",
    "Session",
    "SessionError",
    "StartupError",
    "StartupInterrupted",
    "VirtualClock",
    "load_puppet",
    "play",
    "register_check",
    "simulated_buses",
]
