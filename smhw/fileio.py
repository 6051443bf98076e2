"""Writing files so that nothing is lost: a reader sees the old file or the new one, never half."""

from __future__ import annotations

import io
import os
import stat
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from smhw.errors import ConfigError

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _umask() -> int:
    """The process's umask, read without changing it where the OS tells (Linux), since setting it
    to read it back would give a file another thread creates meanwhile mode 0666."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def check_output(path: str | Path) -> Path:
    """An output file's directory must exist: a typo in an output path is an error naming it."""
    target = Path(path)
    if not target.parent.is_dir():
        raise ConfigError(f"its directory {target.parent} does not exist", file=target)
    return target


def refuse_overwriting(output: str | Path, inputs: Mapping[str, str | Path | None], key: str) -> None:
    """An output must not replace a file the same command reads (``--record show.toml`` would
    leave the user's show, config or program as the output): a ConfigError at ``key`` naming
    both. ``inputs`` maps what each input is ("the show", "the puppet config") to its path
    (None: not given)."""
    out = Path(output)
    for what, path in inputs.items():
        if path is None:
            continue
        given = Path(path)
        same = out.resolve() == given.resolve()
        if not same and out.exists() and given.exists():
            same = os.path.samefile(out, given)
        if same:  # the input's own path only when it is written another way (a link, ../)
            also = "" if str(given) == str(output) else f" ({given})"
            raise ConfigError(
                f"{output} is {what}{also}: the output would overwrite it; give another file", key=key
            )


RECORDING_START = b"t,"
"""How every recording (smhw play, smhw generate) begins: its CSV header's first column."""


def refuse_recording_over(output: str | Path, inputs: Mapping[str, str | Path | None], key: str) -> None:
    """A recording must never replace an input: none of ``inputs`` (as :func:`refuse_overwriting`),
    and no existing file that is not itself a recording, so that a show, a gesture or lexicon file,
    a config or a calibration a caller did not list is safe too. An earlier recording may be
    replaced (recording a show again); so may a device (``/dev/null``) or a pipe."""
    refuse_overwriting(output, inputs, key)
    try:
        if not stat.S_ISREG(os.stat(output).st_mode):
            return  # nothing there, or a device (/dev/null) or a pipe: nothing to lose
        with open(output, "rb") as f:
            head = f.read(len(RECORDING_START))
    except OSError:
        return  # not there, or not readable: writing it says why
    if head and head != RECORDING_START:
        raise ConfigError(
            f"{output} exists and is not a recording (a recording starts with the header 't,...'): "
            "the output would overwrite it; give another file",
            key=key,
        )


def atomic_write_text(path: str | Path, text: str, *, make_parents: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"), make_parents=make_parents)


def save_figure(fig: Figure, path: str | Path, **savefig: Any) -> Path:
    """A matplotlib figure to ``path`` (format from the suffix), atomically like any output: a
    missing directory or a refusal is an error naming the file, not a traceback."""
    buf = io.BytesIO()
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    try:
        fig.savefig(buf, format=fmt, **savefig)
    except ValueError as exc:  # matplotlib: "Format 'x' is not supported"
        raise ConfigError(f"cannot draw it: {exc}", file=Path(path)) from None
    return atomic_write_bytes(path, buf.getvalue())


def atomic_write_bytes(path: str | Path, data: bytes, *, make_parents: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically: a temporary file beside it, fsync, then rename.

    A crash or an error mid-write leaves the previous file intact and no temporary file behind.
    The file gets the mode of the file it replaces, else the usual one for a new file (0666 less
    the umask), not the temporary file's 0600. A missing directory is an error (a typo in an
    output path must not create a tree) unless ``make_parents`` (the calibration's own
    directory); so is any OS refusal, named with the file, and a file marked read-only. A
    symbolic link stays one: the file it points to is what is replaced.
    """
    given = Path(path)
    target = Path(os.path.realpath(given))
    if make_parents:
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create its directory: {exc.strerror or exc}", file=given) from None
    else:
        check_output(given)
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except OSError:
        mode = 0o666 & ~_umask()
    else:
        if not mode & 0o222:
            raise ConfigError(f"is read-only (mode {mode:04o}): not replaced", file=given)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise ConfigError(f"cannot write here: {exc.strerror or exc}", file=given) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), mode)
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise ConfigError(f"cannot write it: {exc.strerror or exc}", file=given) from None
        raise
    return given
