"""The distribution installs exactly one import root, ``smhw``, with every source module in it."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MAPPED = {"smhw": "smhw", "drivers": "smhw/drivers", "calibration": "smhw/calibration", "sim": "smhw/sim"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(out)],
        check=True,
    )
    (whl,) = out.glob("smhw-*.whl")
    return zipfile.ZipFile(whl)


def test_single_top_level_name(wheel: zipfile.ZipFile) -> None:
    tops = {name.split("/")[0] for name in wheel.namelist() if not name.split("/")[0].endswith(".dist-info")}
    assert tops == {"smhw"}


def test_every_source_module_is_packaged(wheel: zipfile.ZipFile) -> None:
    names = set(wheel.namelist())
    missing = []
    for src, dest in MAPPED.items():
        for py in (ROOT / src).rglob("*.py"):
            rel = py.relative_to(ROOT / src)
            if src == "smhw" and rel.parts[0] in ("drivers", "calibration", "sim"):
                continue
            if f"{dest}/{rel.as_posix()}" not in names:
                missing.append(f"{src}/{rel.as_posix()}")
    assert not missing, f"not in the wheel (add the package to pyproject.toml): {missing}"


def test_console_script_declared(wheel: zipfile.ZipFile) -> None:
    (ep,) = [n for n in wheel.namelist() if n.endswith("entry_points.txt")]
    text = wheel.read(ep).decode()
    assert "smhw = smhw.cli:main" in text


def test_mypy_checks_through_the_current_link_tree() -> None:
    import tomllib

    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())
    version = conf["project"]["version"]
    assert conf["tool"]["mypy"]["mypy_path"] == f"build/__editable__.smhw-{version}-py3-none-any"


def test_every_config_file_is_packaged(wheel: zipfile.ZipFile) -> None:
    """configs/ ships as smhw/configs, so `smhw demo` and `--config signer` work without a checkout."""
    names = set(wheel.namelist())
    files = [p for p in (ROOT / "configs").rglob("*") if p.is_file()]
    assert len(files) > 30  # the puppets, the lexicon, the programs
    rel = [p.relative_to(ROOT / "configs").as_posix() for p in files]
    missing = [r for r in rel if f"smhw/configs/{r}" not in names]
    assert not missing, f"not in the wheel (add its pattern to package-data in pyproject.toml): {missing}"
    docs = [f"smhw/docs/{p.name}" for p in (ROOT / "docs").glob("*.md")]
    assert len(docs) >= 10 and not [
        d for d in docs if d not in names
    ]  # `smhw docs` and the errors' docs/*.md


def test_the_installed_package_finds_its_configs_outside_a_checkout(
    wheel: zipfile.ZipFile, tmp_path: Path
) -> None:
    """The wheel's own files, first on the path, from a directory with no configs/ in it."""
    site = tmp_path / "site"
    wheel.extractall(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    script = (
        "import smhw; print(smhw.__file__)\n"
        "from smhw.runtime import load_puppet\n"
        "from smhw.runtime.demo import signer_config\n"
        "from smhw.gesture.library import _source\n"
        "p = signer_config(); print(p)\n"
        "print(len(load_puppet(p).servos), len(load_puppet('so101').servos))\n"
        "print(_source('hello.gesture')[1])\n"
    )
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=elsewhere, env=env, capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[0] == str(site / "smhw" / "__init__.py")  # the wheel's copy, not the checkout's
    assert out[1] == str(site / "smhw" / "configs" / "signer.toml")
    assert out[2] == "22 6"
    assert out[3] == str(site / "smhw" / "configs" / "gestures" / "hello.gesture")
    page = subprocess.run(
        [sys.executable, "-m", "smhw", "docs", "runtime"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
    )
    assert page.returncode == 0 and page.stdout == (ROOT / "docs" / "runtime.md").read_text()
    listing = subprocess.run(
        [sys.executable, "-m", "smhw", "configs"], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert listing.returncode == 0, listing.stderr
    assert [line.split()[:2] for line in listing.stdout.splitlines()[:5]] == [
        ["biped", "puppet"],
        ["human", "body"],
        ["koch", "puppet"],
        ["signer", "puppet"],
        ["so101", "puppet"],
    ]
