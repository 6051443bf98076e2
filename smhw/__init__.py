"""smhw: a sensory-motor driver for servo puppets.

The core package holds the movement model (kinematics, the sensory-motor loop, targets),
the fixed-rate runtime and the command line. Hardware access lives in ``smhw.drivers``,
the simulated servo bus in ``smhw.sim`` and calibration in ``smhw.calibration``.
"""

from pathlib import Path

# Imported straight from a source checkout (e.g. ``python -m smhw`` in the repository root), the
# sibling directories drivers/, calibration/ and sim/ must still resolve as smhw.drivers, ... just as
# the installed package maps them (pyproject.toml, package-dir).
_checkout = Path(__file__).resolve().parent.parent
if (_checkout / "pyproject.toml").is_file() and (_checkout / "sim" / "__init__.py").is_file():
    __path__.append(str(_checkout))

__all__ = ["__version__"]


def __getattr__(name: str) -> str:
    """``smhw.__version__``, looked up on first use: importlib.metadata costs about 30 ms, most of
    what ``import smhw`` would cost, and every command (and the window before ``smhw.cli.main``
    takes the stop signals) would pay it though only ``--version`` and a few files need it."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("smhw")
    except PackageNotFoundError:  # running from a source tree that was never installed
        found = "0.0.0+unknown"
    globals()["__version__"] = found
    return found
