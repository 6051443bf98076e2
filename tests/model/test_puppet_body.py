"""A puppet config is also a body config: the model-only commands run the body the puppet has."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.cli import main
from smhw.errors import ConfigError
from smhw.model.config import PUPPET_TABLES, BodySpec, load_body
from smhw.runtime.config import PuppetSpec, load_puppet


def test_the_puppet_tables_are_those_puppet_spec_adds() -> None:
    assert set(PuppetSpec.model_fields) - set(BodySpec.model_fields) == set(PUPPET_TABLES)


@pytest.mark.parametrize("name", ["signer", "so101", "koch", "biped"])
def test_load_body_of_a_puppet_is_the_puppets_body(name: str) -> None:
    assert repr(load_body(name)) == repr(load_puppet(name).body)  # every field (arrays: by value)


def test_a_mistake_in_the_body_part_of_a_puppet_still_names_file_line_and_key(tmp_path: Path) -> None:
    text = Path(load_puppet("so101").path).read_text().replace("[chains.arm]", "[chains.arm]\nbogus = 1", 1)
    bad = tmp_path / "so101.toml"
    bad.write_text(text)
    (tmp_path / "so101.urdf").write_text(Path(load_puppet("so101").path).with_suffix(".urdf").read_text())
    with pytest.raises(ConfigError) as err:
        load_body(bad)
    line = text.splitlines().index("bogus = 1") + 1
    assert str(err.value).startswith(f"{bad}:{line}: chains.arm.bogus: unknown key")


def test_generate_and_compile_take_a_puppet_config(tmp_path: Path) -> None:
    targets = tmp_path / "hello.toml"
    assert main(["compile", "hello.gesture", "--config", "signer", "-o", str(targets)]) == 0
    out = tmp_path / "hello.csv"
    args = ["generate", str(targets), "--config", "signer", "--duration", "1", "--record", str(out)]
    assert main(args) == 0
    assert "right_arm.x" in out.read_text().splitlines()[0]
