"""The README's first command: the signing puppet greets you on the simulated bus.

:func:`run_demo` loads ``configs/signer.toml`` (two arms and two tendon hands, 22 Dynamixel X servos
on two buses), compiles a short utterance of the gesture language (``hello``, ``more`` from the
lexicon in ``configs/gestures``), plays it through the whole
runtime on the in-process simulator (start-up checks, ramp in, the show at 100 Hz, ramp to rest,
torque off), prints the summary, and writes a picture of the hands' paths and speed profiles.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from smhw.bundled import resolve_config
from smhw.errors import ConfigError
from smhw.model.targets import Target
from smhw.runtime.config import Puppet
from smhw.runtime.session import PlayResult

UTTERANCE = """\
utterance:
    hello
    pause 0.3
    more
"""
"""The demo's sequence: a wave hello, then "more" with both hands, from the gesture lexicon in
``configs/gestures`` (next to the signer's config)."""

SIGNER = Path("configs") / "signer.toml"


def signer_config() -> Path:
    """``configs/signer.toml`` of the working directory (a checkout, maybe edited), else the
    bundled signer (``smhw.configs``)."""
    here = Path.cwd() / SIGNER
    return here if here.exists() else resolve_config("signer")


def demo_targets(puppet: Puppet, config: Path) -> list[Target]:
    """The demo utterance compiled for ``puppet``, with the lexicon next to its ``config`` if
    there is one (a config copied elsewhere uses the bundled lexicon, as ``smhw play`` does)."""
    from smhw.gesture.library import compile_gesture

    here = config.parent / "gestures"
    return compile_gesture(UTTERANCE, puppet.body, search_path=[here] if here.is_dir() else [])


def run_demo(
    picture: str | Path = "signer-demo.png",
    *,
    record: str | Path | None = "signer-demo.csv",
    config: str | Path | None = None,
    console: Console | None = None,
) -> PlayResult:
    """Play the demo sequence on the simulated signer; print the summary; write ``picture`` (PNG).

    Returns the run's summary. ``record`` (CSV) is what the picture is drawn from (None: a
    temporary file).
    """
    import tempfile

    from smhw.runtime.buses import simulated_buses
    from smhw.runtime.config import load_puppet
    from smhw.runtime.session import play
    from smhw.runtime.summary import print_summary

    check_outputs(picture, record)  # before the show, which takes a while
    out = console or Console()
    path = resolve_config(config) if config is not None else signer_config()
    puppet = load_puppet(path)
    targets = demo_targets(puppet, path)
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(record) if record is not None else Path(tmp) / "demo.csv"
        out.print(
            f"[bold]{puppet.name}[/]: {len(puppet.servos)} servos on buses {', '.join(puppet.buses)} "
            f"(simulated), {len(targets)} targets from the gesture language"
        )
        result = play(puppet, targets, simulated_buses(puppet), record=csv)
        print_summary(result, out)
        path = draw(csv, picture, title=f"{puppet.name} on the simulated bus: hello, more")
    out.print(f"wrote {path}" + (f" and {record}" if record is not None else ""))
    return result


def draw(recording: str | Path, picture: str | Path, title: str) -> Path:
    """The hands' paths, speed profiles and joint angles (``smhw.viz.plot``)."""
    from smhw.viz.plot import plot_recording

    return plot_recording(recording, picture, title=title)


def check_outputs(picture: str | Path, record: str | Path | None) -> None:
    """The files the demo writes must be writable where they are named, checked before the show
    (which takes a while) rather than after it: each directory exists, neither path is a
    directory, the picture's suffix is a format matplotlib draws, and the two are not one file."""
    from matplotlib.backend_bases import FigureCanvasBase

    from smhw.fileio import check_output

    for flag, name in (("--picture", picture), ("--record", record)):
        if name is None:
            continue
        path = check_output(name)
        if path.is_dir():
            raise ConfigError(f"{name} is a directory; give a file name", key=flag)
    formats = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(picture).suffix.lstrip(".").lower()
    if suffix and suffix not in formats:
        raise ConfigError(
            f"{picture}: cannot draw .{suffix}; use .png or one of {', '.join(sorted(formats))}",
            key="--picture",
        )
    if record is not None and Path(picture).resolve() == Path(record).resolve():
        raise ConfigError(f"{picture} is also the --record file; give them different names", key="--picture")
