"""The configs that ship with smhw: names that stand for them, `smhw configs`, editable copies."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.bundled import bundled, bundled_lexicon, export, resolve_config, root
from smhw.cli import main
from smhw.errors import ConfigError
from smhw.model.config import load_body
from smhw.runtime import load_puppet

ROOT = Path(__file__).resolve().parents[2]


def test_every_top_level_config_is_bundled_with_its_kind() -> None:
    found = bundled()
    assert sorted(found) == sorted(p.stem for p in (ROOT / "configs").glob("*.toml"))
    assert found["signer"].kind == "puppet" and found["human"].kind == "body"
    assert found["signer"].path.read_bytes() == (ROOT / "configs" / "signer.toml").read_bytes()
    assert found["so101"].summary.startswith("SO-101 follower arm")
    assert all(len(c.summary) <= 88 for c in found.values())


def test_a_name_stands_for_a_bundled_config_but_a_file_on_disk_wins(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert resolve_config("signer") == bundled()["signer"].path
    assert resolve_config("signer.toml") == bundled()["signer"].path
    assert load_puppet("signer").name == "signer"
    assert load_body("human").name
    mine = tmp_path / "signer.toml"
    mine.write_text("# my own\n")
    assert resolve_config("signer.toml") == Path("signer.toml")  # the user's file, as given


def test_a_missing_path_says_which_bundled_config_has_its_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # no configs/ here: the README's paths outside a checkout
    with pytest.raises(ConfigError) as err:
        load_puppet("configs/signer.toml")
    text = str(err.value)
    assert text.startswith("configs/signer.toml: file not found")
    assert "give `signer`" in text and "smhw configs export" in text
    with pytest.raises(ConfigError) as err:
        resolve_config("sgner")
    assert "biped, human, koch, signer, so101" in str(err.value)


def test_export_copies_everything_and_never_overwrites_unasked(tmp_path: Path) -> None:
    dest = tmp_path / "mine"
    written = export(dest)
    sources = sorted(p.relative_to(root()) for p in root().rglob("*") if p.is_file())
    assert sorted(p.relative_to(dest) for p in written) == sources
    hello = bundled_lexicon() / "hello.gesture"
    assert (dest / "gestures" / "hello.gesture").read_bytes() == hello.read_bytes()
    edited = dest / "signer.toml"
    edited.write_text("# edited\n")
    with pytest.raises(ConfigError, match=f"would overwrite {len(sources)} file"):
        export(dest)
    assert edited.read_text() == "# edited\n"  # refused before anything was copied
    export(dest, force=True)
    assert edited.read_bytes() == bundled()["signer"].path.read_bytes()
    assert load_puppet(edited).name == "signer"  # an exported config works from where it is


def test_the_configs_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["configs"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[3].split()[:2] == ["signer", "puppet"]
    assert main(["configs", "path", "koch"]) == 0
    assert Path(capsys.readouterr().out.strip()) == bundled()["koch"].path
    assert main(["configs", "path", "nope"]) == 2
    assert "no bundled config 'nope'; there are biped" in capsys.readouterr().err
    assert main(["configs", "export", str(tmp_path / "x")]) == 0
    assert (tmp_path / "x" / "programs" / "walk.smp").exists()
    assert main(["configs", "export", str(tmp_path / "x")]) == 2
    assert "use --force" in capsys.readouterr().err


def test_a_bare_gesture_name_comes_from_the_bundled_lexicon(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`smhw compile hello.gesture` and an utterance naming lexicon gestures work anywhere."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.gesture").write_text("utterance:\n    hello\n    more\n")
    assert main(["compile", "hello.gesture", "-o", "a.toml"]) == 0
    assert main(["compile", "mine.gesture", "-o", "b.toml"]) == 0
    assert "[[target]]" in (tmp_path / "a.toml").read_text()
    assert (tmp_path / "b.toml").stat().st_size > (tmp_path / "a.toml").stat().st_size


def test_a_missing_file_that_smhw_ships_says_where_it_is(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The docs' configs/... paths, outside a checkout."""
    monkeypatch.chdir(tmp_path)
    assert main(["compile", "configs/gestures/hello.gesture"]) == 2
    lexicon_hint = "file not found; smhw ships it in its gesture lexicon: give just hello.gesture"
    assert lexicon_hint in capsys.readouterr().err
    assert main(["walk", "human", "--world", "configs/programs/step.world.toml"]) == 2
    world = (root() / "programs" / "step.world.toml").resolve()
    assert f"file not found; smhw ships a copy at {world}" in capsys.readouterr().err
    assert main(["play", "hello", "--config", "signer", "--bus", "sim"]) == 2
    assert "hello: file not found; the lexicon has a gesture of that name: give hello.gesture" in (
        capsys.readouterr().err
    )
    assert main(["compile", "nothere.gesture"]) == 2
    assert capsys.readouterr().err.strip() == "smhw compile: error: nothere.gesture: file not found"


def test_a_bundled_config_copied_alone_still_finds_what_it_builds_on(tmp_path: Path) -> None:
    """signer.toml has base = "human.toml", so101.toml urdf = "so101.urdf": beside it, else bundled."""
    for name in ("signer", "so101"):
        (tmp_path / f"{name}.toml").write_bytes(bundled()[name].path.read_bytes())
        assert repr(load_puppet(tmp_path / f"{name}.toml").body) == repr(load_puppet(name).body)
    text = (tmp_path / "signer.toml").read_text()
    (tmp_path / "signer.toml").write_text(text.replace('base = "human.toml"', 'base = "mine/human.toml"'))
    line = text.splitlines().index('base = "human.toml"') + 1
    with pytest.raises(ConfigError) as err:
        load_puppet(tmp_path / "signer.toml")
    where = f"{tmp_path / 'signer.toml'}:{line}: base"
    assert str(err.value) == f"{where}: mine/human.toml not found (looked beside this file, in {tmp_path})"
    # one beside it wins over the bundled one
    (tmp_path / "signer.toml").write_text(text)
    (tmp_path / "human.toml").write_text(
        bundled()["human"].path.read_text().replace("stature = 1.75", "stature = 1.5")
    )
    assert repr(load_puppet(tmp_path / "signer.toml").body) != repr(load_puppet("signer").body)


def test_a_body_copied_alone_walks_with_the_bundled_program(tmp_path: Path) -> None:
    from smhw.motor.walk import default_program

    (tmp_path / "human.toml").write_bytes(bundled()["human"].path.read_bytes())
    assert default_program(tmp_path / "human.toml") == root() / "programs" / "walk.smp"
    (tmp_path / "programs").mkdir()
    (tmp_path / "programs" / "walk.smp").write_text("# mine\n")
    assert default_program(tmp_path / "human.toml") == tmp_path / "programs" / "walk.smp"


def test_a_calibration_of_another_puppet_is_named_as_such(tmp_path: Path) -> None:
    from smhw.calibration.data import Calibration, save

    so101 = load_puppet("so101")
    other = save(
        Calibration(puppet="so101", servos={s.name: s.calibration for s in so101.servos}), tmp_path / "c.toml"
    )
    with pytest.raises(ConfigError, match=r"c\.toml: this calibration is of puppet 'so101', not 'koch'"):
        load_puppet("koch", calibration=other)


def test_a_lexicon_directory_that_does_not_exist_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["compile", "hello.gesture", "-L", str(tmp_path / "nodir"), "-o", str(tmp_path / "a.toml")]) == 2
    )
    assert "nodir: no such lexicon directory" in capsys.readouterr().err


def test_a_directory_of_the_same_name_does_not_hide_a_bundled_config(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "so101").mkdir()  # e.g. the user's folder of recordings for that arm
    assert load_puppet("so101").name == "so101"


def test_the_docs_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["docs"]) == 0
    listing = capsys.readouterr().out
    assert "runtime  " in listing and "The runtime: playing the model on servos" in listing
    assert main(["docs", "docs/calibration.md"]) == 0  # as error messages name it
    assert capsys.readouterr().out == (ROOT / "docs" / "calibration.md").read_text()
    assert main(["docs", "sim", "--path"]) == 0
    assert Path(capsys.readouterr().out.strip()).read_bytes() == (ROOT / "docs" / "sim.md").read_bytes()
    assert main(["docs", "runtme"]) == 2
    assert "no doc 'runtme'; did you mean 'runtime'?" in capsys.readouterr().err
