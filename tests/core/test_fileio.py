"""atomic_write_text: whole files or none, the usual permissions, no directories made by a typo."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest

from smhw.errors import ConfigError
from smhw.fileio import atomic_write_text, save_figure


@pytest.fixture
def umask_022() -> Iterator[None]:
    old = os.umask(0o022)
    yield
    os.umask(old)


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_a_new_file_gets_0666_less_the_umask_not_0600(tmp_path: Path, umask_022: None) -> None:
    out = atomic_write_text(tmp_path / "a.toml", "x = 1\n")
    assert out.read_text() == "x = 1\n" and mode(out) == 0o644
    os.umask(0o077)
    assert mode(atomic_write_text(tmp_path / "b.toml", "")) == 0o600


def test_a_replaced_file_keeps_its_mode(tmp_path: Path, umask_022: None) -> None:
    f = tmp_path / "cal.toml"
    f.write_text("old\n")
    f.chmod(0o640)
    atomic_write_text(f, "new\n")
    assert f.read_text() == "new\n" and mode(f) == 0o640


def test_a_missing_directory_is_an_error_unless_asked_to_make_it(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"typo/x\.toml: its directory .*typo does not exist"):
        atomic_write_text(tmp_path / "typo" / "x.toml", "")
    assert not (tmp_path / "typo").exists()
    made = atomic_write_text(tmp_path / "cfg" / "calibration" / "x.toml", "y\n", make_parents=True)
    assert made.read_text() == "y\n"


def test_an_os_refusal_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^/proc/x\.toml: cannot write here"):
        atomic_write_text("/proc/x.toml", "")


def test_a_failure_mid_write_leaves_the_old_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    f = tmp_path / "t.toml"
    f.write_text("old\n")

    def full(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(ConfigError, match=r"t\.toml: cannot write it: No space left on device"):
        atomic_write_text(f, "new\n")
    assert f.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.toml"]


def test_a_figure_is_saved_whole_or_refused_by_name(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    png = save_figure(fig, tmp_path / "a.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert save_figure(fig, tmp_path / "a.svg").read_text().lstrip().startswith("<?xml")
    with pytest.raises(ConfigError, match=r"nodir/a\.png: its directory"):
        save_figure(fig, tmp_path / "nodir" / "a.png")
    with pytest.raises(ConfigError, match=r"a\.xyz: cannot draw it: Format 'xyz' is not supported"):
        save_figure(fig, tmp_path / "a.xyz")


def test_a_symbolic_link_stays_a_link_and_its_file_is_replaced(tmp_path: Path) -> None:
    real = tmp_path / "dotfiles" / "cal.toml"
    real.parent.mkdir()
    real.write_text("old\n")
    link = tmp_path / "cal.toml"
    link.symlink_to(real)
    atomic_write_text(link, "new\n")
    assert link.is_symlink() and real.read_text() == "new\n"
    assert sorted(p.name for p in real.parent.iterdir()) == ["cal.toml"]


def test_a_read_only_file_is_not_replaced(tmp_path: Path) -> None:
    f = tmp_path / "keep.toml"
    f.write_text("mine\n")
    f.chmod(0o444)
    with pytest.raises(ConfigError, match=r"keep\.toml: is read-only \(mode 0444\): not replaced"):
        atomic_write_text(f, "new\n")
    assert f.read_text() == "mine\n"
