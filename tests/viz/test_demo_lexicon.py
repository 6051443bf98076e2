"""The demo's lexicon: a copy of signer.toml in a directory without gestures/ uses the bundled
lexicon, as smhw play does (smhw demo --config failed with '--lexicon: gestures: no such lexicon
directory', an option demo does not have)."""

from __future__ import annotations

import shutil
from pathlib import Path

from smhw.runtime import load_puppet
from smhw.runtime.demo import demo_targets

from ..conftest import ROOT


def test_a_copied_signer_config_without_gestures_uses_the_bundled_lexicon(tmp_path: Path) -> None:
    for name in ("signer.toml", "human.toml"):
        shutil.copy(ROOT / "configs" / name, tmp_path / name)
    assert not (tmp_path / "gestures").exists()
    copied = demo_targets(load_puppet(tmp_path / "signer.toml"), tmp_path / "signer.toml")
    signer = ROOT / "configs" / "signer.toml"
    shipped = demo_targets(load_puppet(signer), signer)
    assert [(t.chain, t.t, t.position) for t in copied] == [(t.chain, t.t, t.position) for t in shipped]
