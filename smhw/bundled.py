"""The configs that ship inside the package, and how a config argument finds its file.

Why: ``pip install smhw`` users have no checkout, so the puppets of ``configs/`` (the signer, the
SO-101, the Koch arm, the biped, the human model) travel with the package as ``smhw.configs``,
with the gesture lexicon and the motor programs beside them. Wherever a config is asked for,
``--config signer`` (or ``load_puppet("signer")``) names a bundled one; anything that exists on
disk is taken as the path it is, so a user's own file always wins. ``smhw configs`` lists them
and exports editable copies.
"""

from __future__ import annotations

import argparse
import shutil
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from smhw.errors import ConfigError


@dataclass(frozen=True)
class BundledConfig:
    name: str
    path: Path
    kind: str
    """"puppet" (it has servos and buses) or "body" (the model only)."""
    summary: str
    """The first sentence of the file's opening comment: what it describes."""


def _data_dir(name: str) -> Path:
    """``smhw/NAME`` of the installed package (pyproject.toml maps ``configs/`` and ``docs/`` of
    the source tree there), else ``NAME/`` of the source tree when that is imported directly.

    Found through ``smhw`` itself: a data directory without ``__init__.py`` is a namespace
    package, whose ``resources.files`` is not one directory."""
    path = Path(str(resources.files("smhw"))) / name
    if path.is_dir():
        return path
    source = Path(__file__).resolve().parents[1] / name
    if source.is_dir() and (source.parent / "pyproject.toml").is_file():
        return source
    raise ConfigError(f"smhw is installed without its {name} ({path} is missing); reinstall it")


def docs_root() -> Path:
    """The directory of the bundled docs (``smhw.docs``)."""
    return _data_dir("docs")


def root() -> Path:
    """The directory of the bundled configs (``smhw.configs``)."""
    return _data_dir("configs")


def bundled_lexicon() -> Path:
    """The gesture lexicon that ships with smhw (NAME.gesture files), the last place names are
    looked up (:mod:`smhw.gesture.library`)."""
    return root() / "gestures"


def bundled() -> dict[str, BundledConfig]:
    """Every bundled config by name (the file's stem), sorted."""
    out: dict[str, BundledConfig] = {}
    for path in sorted(root().glob("*.toml")):
        text = path.read_text(encoding="utf-8")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError:  # a broken bundled file is a packaging bug; still list it
            data = {}
        kind = "puppet" if "servos" in data else "body"
        out[path.stem] = BundledConfig(path.stem, path.resolve(), kind, _summary(text))
    return out


def _summary(text: str, width: int = 88) -> str:
    """The first sentence of the opening comment block, cut to ``width`` at a word."""
    words: list[str] = []
    for line in text.splitlines():
        if not line.startswith("#") or not line.strip("# "):
            break
        words += line.lstrip("# ").split()
    sentence = " ".join(words).split(". ")[0].rstrip(".")
    if len(sentence) <= width:
        return sentence
    return sentence[: sentence.rfind(" ", 0, width - 3)] + " ..."


def resolve_config(arg: str | Path) -> Path:
    """The file a config argument means: an existing path as given, else a bundled config's name.

    ``signer`` and ``signer.toml`` name the bundled signer. A path that does not exist is a
    ConfigError that says which bundled config has that name, if one does (the README's
    ``configs/signer.toml`` outside a checkout), and lists the bundled names otherwise.
    """
    path = Path(arg)
    if path.is_file():
        return path
    name = path.name.removesuffix(".toml")
    shipped = root() / f"{name}.toml"
    if path.parent == Path(".") and shipped.is_file():
        return shipped.resolve()
    known = bundled()  # read only to explain the error
    names = ", ".join(known)
    if name in known:
        hint = (
            f"smhw ships a config named {name!r}: give `{name}` to use it, or "
            f"`smhw configs export DIR` for copies to edit"
        )
    else:
        hint = f"give a config file or the name of a bundled config ({names}; `smhw configs` lists them)"
    raise ConfigError(f"file not found; {hint}", file=path)


def resolve_steps(arg: str | Path) -> Path:
    """A calibration steps script: an existing path as given, else a bundled script's name
    (``so101``: ``configs/steps/so101.toml``, a scripted hand for that puppet on the simulator)."""
    path = Path(arg)
    if path.is_file() or path.parent != Path("."):
        return path
    name = path.name.removesuffix(".toml")
    shipped = root() / "steps" / f"{name}.toml"
    return shipped.resolve() if shipped.is_file() else path


def referenced(config: Path, ref: str) -> Path | None:
    """The file a config refers to (``base = "human.toml"``, ``urdf = "so101.urdf"``): beside the
    config if it is there, else the bundled file of that bare name (so a bundled config copied
    alone still finds what it builds on); None if neither exists."""
    beside = (config.parent / ref).resolve()
    if beside.exists():
        return beside
    if Path(ref).parent == Path("."):
        try:
            shipped = root() / ref
        except ConfigError:
            return None
        if shipped.is_file():
            return shipped.resolve()
    return None


def not_found(path: str | Path, what: str = "file") -> ConfigError:
    """ "file not found" for ``path``, with a hint when smhw ships a file of that name.

    The docs' paths (``configs/gestures/hello.gesture``, ``configs/programs/step.world.toml``)
    exist only in a checkout; for a pip user the error says where the installed copy is.
    """
    p = Path(path)
    message = f"{what} not found"
    try:
        base = root()
    except ConfigError:
        return ConfigError(message, file=p)
    parts = p.parts[1:] if p.is_absolute() else p.parts
    for k in range(len(parts)):
        rel = Path(*parts[k:])
        shipped = base / rel
        if shipped.is_file():
            if shipped.parent == bundled_lexicon() and p.parent != Path("."):
                hint = f"smhw ships it in its gesture lexicon: give just {rel.name}"
            else:
                hint = f"smhw ships a copy at {shipped.resolve()} (`smhw configs export DIR` copies them all)"
            return ConfigError(f"{message}; {hint}", file=p)
    gesture = bundled_lexicon() / f"{p.name}.gesture"
    if not p.suffix and gesture.is_file():
        hint = f"the lexicon has a gesture of that name: give {p.name}.gesture"
        return ConfigError(f"{message}; {hint}", file=p)
    return ConfigError(message, file=p)


def export(dest: str | Path, *, force: bool = False) -> list[Path]:
    """Copy every bundled file (configs, gesture lexicon, motor programs) under ``dest``.

    Refuses, before copying anything, when a file would be overwritten (unless ``force``), so an
    edited copy is never lost. Returns the files written.
    """
    src = root()
    out = Path(dest)
    files = sorted(p for p in src.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    targets = [(p, out / p.relative_to(src)) for p in files]
    clash = [t for _, t in targets if t.exists()]
    if clash and not force:
        shown = ", ".join(str(t) for t in clash[:3]) + (" ..." if len(clash) > 3 else "")
        raise ConfigError(
            f"would overwrite {len(clash)} file(s) ({shown}); use --force to replace them", file=out
        )
    if out.exists() and not out.is_dir():
        raise ConfigError("exists and is not a directory", file=out)
    for p, t in targets:
        t.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(p, t)
    return [t for _, t in targets]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "configs",
        help="list the configs that ship with smhw, or export copies to edit",
        description=(
            "The configs that ship with smhw (puppets and body models, with the gesture lexicon and "
            "the motor programs). Any command's CONFIG can be one of these names. With no action: "
            "list them."
        ),
    )
    acts = p.add_subparsers(dest="action", metavar="ACTION")
    acts.add_parser("list", help="name, kind and description of each (the default)")
    path = acts.add_parser("path", help="print the file of a bundled config")
    path.add_argument("name", metavar="NAME")
    exp = acts.add_parser("export", help="copy every bundled file into DIR, to edit")
    exp.add_argument("dest", metavar="DIR")
    exp.add_argument("--force", action="store_true", help="replace files that exist in DIR")
    p.set_defaults(func=run)

    d = sub.add_parser(
        "docs",
        help="read the documentation that ships with smhw (docs/*.md)",
        description="Print one of smhw's docs (the files error messages and --help point to as "
        "docs/NAME.md), or list them. Pipe it to a pager: smhw docs runtime | less",
    )
    d.add_argument(
        "topic", nargs="?", metavar="TOPIC", help="e.g. runtime, calibration (docs/runtime.md ...)"
    )
    d.add_argument("--path", action="store_true", help="print the file's path instead of its text")
    d.set_defaults(func=run_docs)


def run_docs(args: argparse.Namespace) -> int:
    pages = {p.stem: p for p in sorted(docs_root().glob("*.md"))}
    if args.topic is None:
        width = max(len(n) for n in pages)
        for name, page in pages.items():
            lines = page.read_text(encoding="utf-8").splitlines()
            title = next((line.lstrip("# ").strip() for line in lines if line.strip()), "")
            print(f"{name:<{width}}  {title}")
        print(f"\n(in {docs_root()}; `smhw docs NAME` prints one)")
        return 0
    topic = args.topic.removeprefix("docs/").removesuffix(".md")
    chosen = pages.get(topic) or next((p for n, p in pages.items() if n.lower() == topic.lower()), None)
    if chosen is None:
        from smhw.textsource import suggest

        raise ConfigError(f"no doc {args.topic!r}; {suggest(topic, pages, 'the docs')}", key="TOPIC")
    if args.path:
        print(chosen.resolve())
    else:
        print(chosen.read_text(encoding="utf-8"), end="")
    return 0


def run(args: argparse.Namespace) -> int:
    known = bundled()
    if args.action == "path":
        if args.name not in known:
            raise ConfigError(f"no bundled config {args.name!r}; there are {', '.join(known)}")
        print(known[args.name].path)
        return 0
    if args.action == "export":
        written = export(args.dest, force=args.force)
        example = Path(args.dest) / "signer.toml"
        print(f"wrote {len(written)} files under {args.dest}; e.g. --config {example}")
        return 0
    width = max(len(n) for n in known)
    for c in known.values():
        print(f"{c.name:<{width}}  {c.kind:<6}  {c.summary}")
    print(f"\n(in {root()}; `smhw configs export DIR` copies them to edit)")
    return 0
