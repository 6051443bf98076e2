"""Every TOML schema a user writes is strict in its value types (smhw.tomlconf.Table).

A quoted number, ``true`` for a number, or a float where a whole number belongs is an error naming
the file, the line and the key, in every kind of file: body, loop parameters, puppet (buses,
servos, calibration, runtime, watchdog), world, sim bus, calibration steps and calibration files,
as target files already were (but for ``version = 1.0``). An integer where a float belongs and a
TOML array for a tuple field still load.
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

import pytest
from pydantic import BaseModel

from smhw.calibration.data import Calibration, ServoCalibration, save
from smhw.calibration.data import load as load_calibration
from smhw.calibration.steps import Steps, StepsFile, load_steps
from smhw.errors import ConfigError
from smhw.model.config import BodySpec, load_body
from smhw.model.params import LoopParams
from smhw.model.targets import _File as TargetFile
from smhw.model.targets import load_targets
from smhw.motor.world import WorldSpec, load_world
from smhw.runtime.config import PuppetSpec, load_puppet
from smhw.sim.config import _SimFile, load_config
from smhw.tomlconf import ARRAY, INTEGER, Table, loads

ROOT = Path(__file__).resolve().parents[2]
BODY = (ROOT / "tests" / "model" / "configs" / "torso_arm.toml").read_text()
PUPPET = (ROOT / "tests" / "runtime" / "configs" / "arm.toml").read_text()
WORLD = (ROOT / "configs" / "programs" / "step.world.toml").read_text()
STEPS = (ROOT / "configs" / "steps" / "so101.toml").read_text()
SIM = """\
version = 1
baud = 1000000
seed = 7

[[servo]]
id = 1
model = "xl430-w250"
position_ticks = 1000
voltage = 12
registers = { return_delay_time = 0 }
"""

TARGETS = 'version = 1\n\n[[target]]\nchain = "right_arm"\nt = 0.5\nposition = [0.3, -0.2, -0.25]\n'

Loader = Callable[[Path], object]


@pytest.fixture(autouse=True)
def _no_user_calibration(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SMHW_CONFIG_DIR", str(tmp_path / "smhw-config"))


def _steps(path: Path) -> Steps:
    return load_steps(path, load_puppet("so101"))


def _targets(path: Path) -> object:
    return load_targets(path, load_body("human"))


def _calibration_text(tmp_path: Path) -> str:
    cal = Calibration(puppet="p", servos={"pan": ServoCalibration.default("main", 1, "sts3215")})
    return save(cal, tmp_path / "made.toml").read_text()


FILES: dict[str, tuple[Callable[[Path], str], Loader]] = {
    "body": (lambda _: BODY, load_body),
    "puppet": (lambda _: PUPPET, load_puppet),
    "world": (lambda _: WORLD, load_world),
    "sim": (lambda _: SIM, load_config),
    "steps": (lambda _: STEPS, _steps),
    "calibration": (_calibration_text, load_calibration),
    "targets": (lambda _: TARGETS, _targets),
}

# (file kind, text to change, what it becomes, key in the message, words of the message)
REFUSED = [
    # a quoted number
    (
        "body",
        "rest_deg = -60",
        'rest_deg = "-60"',
        "chains.arm.joints[0].rest_deg",
        "valid number (got '-60')",
    ),
    ("body", "axis = [0, 0, 1]", 'axis = [0, 0, "1"]', "chains.torso.joints[0].axis[2]", "valid number"),
    ("body", "rate = 1000", 'rate = "1000"', "loop.rate", "valid number (got '1000')"),
    ("body", "rate = 400", 'rate = "400"', "loop.chain.head.rate", "valid number (got '400')"),
    ("puppet", "rate = 100\n", 'rate = "100"\n', "runtime.rate", "valid number (got '100')"),
    ("puppet", "id = 4\n", 'id = "4"\n', "servos.grip.id", "valid integer (got '4')"),
    ("puppet", '"grip.b" = 0.5', '"grip.b" = "0.5"', "servos.grip.joints", "valid number (got '0.5')"),
    ("world", "pelvis_tilt_deg = 10", 'pelvis_tilt_deg = "10"', "pelvis_tilt_deg", "valid number (got '10')"),
    ("sim", "baud = 1000000", 'baud = "1000000"', "baud", "valid integer (got '1000000')"),
    ("sim", "voltage = 12", 'voltage = "12"', "servo[0].voltage", "valid number (got '12')"),
    ("steps", "rate = 50 ", 'rate = "50" ', "rate", "valid number (got '50')"),
    ("steps", "zero = 1200", 'zero = "1200"', "sim.servos.elbow_flex.zero", "valid number (got '1200')"),
    ("calibration", "format = 1", 'format = "1"', "format", "must be the integer 1 (got '1')"),
    # true or false where a number belongs (no schema has a boolean field: see the Table test)
    (
        "body",
        "filter_frequency = 12",
        "filter_frequency = true",
        "loop.chain.head.filter_frequency",
        "(got True)",
    ),
    ("body", "version = 1", "version = true", "version", "must be the integer 1 (got True)"),
    ("puppet", "slow_every = 5", "slow_every = true", "runtime.slow_every", "valid integer (got True)"),
    ("puppet", "direction = -1", "direction = true", "calibration.elbow.direction", "the integer 1 or -1"),
    ("puppet", "ramp_time = 0.5", "ramp_time = false", "runtime.ramp_time", "valid number (got False)"),
    ("world", "height = 0.01", "height = true", "steps[0].height", "valid number (got True)"),
    ("sim", "seed = 7", "seed = true", "seed", "valid integer (got True)"),
    ("sim", "return_delay_time = 0", "return_delay_time = false", "servo[0].registers", "(got False)"),
    ("steps", "direction = -1", "direction = true", "sim.servos.shoulder_pan.direction", "integer 1 or -1"),
    ("steps", "duration = 0.2", "duration = true", "step[0].duration", "valid number (got True)"),
    ("calibration", "format = 1", "format = true", "format", "must be the integer 1 (got True)"),
    # a float where a whole number belongs
    ("body", "version = 1", "version = 1.0", "version", "must be the integer 1 (got 1.0)"),
    ("puppet", "baud = 1_000_000", "baud = 1e6", "buses.main.baud", "valid integer (got 1000000.0)"),
    ("puppet", "slow_every = 5", "slow_every = 5.0", "runtime.slow_every", "valid integer (got 5.0)"),
    ("puppet", "id = 4\n", "id = 4.0\n", "servos.grip.id", "valid integer (got 4.0)"),
    (
        "puppet",
        "direction = -1",
        "direction = -1.0",
        "calibration.elbow.direction",
        "integer 1 or -1 (got -1.0)",
    ),
    (
        "puppet",
        "direction = -1",
        "range_min = 10.0",
        "calibration.elbow.range_min",
        "valid integer (got 10.0)",
    ),
    (
        "puppet",
        "ramp_time = 0.5",
        "ramp_time = 0.5\nwatchdog = { missed_cycles = 5.0 }",
        "runtime.watchdog.missed_cycles",
        "valid integer (got 5.0)",
    ),
    ("puppet", "baud = 1_000_000", "baud = 1_000_000\nretries = 1.0", "buses.main.retries", "(got 1.0)"),
    ("world", "version = 1", "version = 1.0", "version", "valid integer (got 1.0)"),
    ("sim", "id = 1", "id = 1.0", "servo[0].id", "valid integer (got 1.0)"),
    ("sim", "position_ticks = 1000", "position_ticks = 1000.0", "servo[0].position_ticks", "(got 1000.0)"),
    (
        "steps",
        "homing_offset = 1500",
        "homing_offset = 1500.0",
        "sim.servos.shoulder_pan.homing_offset",
        "(got 1500.0)",
    ),
    ("steps", "version = 1", "version = 1.0", "version", "must be the integer 1 (got 1.0)"),
    ("calibration", "format = 1", "format = 1.0", "format", "must be the integer 1 (got 1.0)"),
    ("targets", "version = 1", "version = 1.0", "version", "must be the integer 1 (got 1.0)"),
]


@pytest.mark.parametrize(
    ("kind", "old", "new", "key", "words"), REFUSED, ids=[f"{c[0]}:{c[2].strip()}" for c in REFUSED]
)
def test_a_value_of_the_wrong_type_is_an_error_at_its_line(
    tmp_path: Path, kind: str, old: str, new: str, key: str, words: str
) -> None:
    text_of, load = FILES[kind]
    text = text_of(tmp_path)
    assert old in text
    bad = text.replace(old, new, 1)
    path = tmp_path / f"{kind}.toml"
    path.write_text(bad)
    line = bad[: bad.index(new)].count("\n") + 1 + new[: new.rindex("=")].count("\n")
    with pytest.raises(ConfigError) as exc:
        load(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}:{line}: {key}"), msg
    assert words in msg, msg
    assert "\n" not in msg, msg  # one problem, one line


def test_integers_for_floats_and_arrays_for_tuples_still_load(tmp_path: Path) -> None:
    """``rate = 100``, ``axis = [0, 0, 1]``, ``limits_deg = [-90, 90]``: integers where floats
    belong and arrays where tuples belong, in every kind of file."""
    body = load_body(_write(tmp_path / "body.toml", BODY.replace("rest_deg = -60", "rest = 1")))
    torso = body.chain("torso")
    assert torso.loop.rate == 1000.0 and isinstance(torso.loop.rate, float)
    assert body.chain("head").loop.filter_frequency == 12.0
    assert list(torso.joints[0].axis) == [0.0, 0.0, 1.0]
    assert body.chain("arm").joints[0].rest == 1.0
    puppet = load_puppet(_write(tmp_path / "arm.toml", PUPPET.replace("ramp_time = 0.5", "ramp_time = 1")))
    assert puppet.runtime.rate == 100.0 and puppet.runtime.ramp_time == 1.0
    assert puppet.servo("grip").joints[0][2] == 1.0
    assert load_world(_write(tmp_path / "w.toml", WORLD)).pelvis_tilt_deg == 10.0
    assert load_config(_write(tmp_path / "sim.toml", SIM)).servos[0].voltage == 12.0
    assert _steps(_write(tmp_path / "steps.toml", STEPS)).rate == 50.0


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


class Demo(Table):
    on: bool = False
    label: str = ""
    pair: Annotated[tuple[float, float], ARRAY] = (0.0, 0.0)
    sign: Annotated[Literal[1, -1], INTEGER] = 1


def test_the_table_rule_for_booleans_strings_and_its_two_markers() -> None:
    """What no shipped schema has yet: a boolean takes only true or false, a string only a
    string; ARRAY and INTEGER as the schemas' fields use them."""

    def problem(text: str) -> str:
        with pytest.raises(ConfigError) as exc:
            loads(text, "demo.toml").validate(Demo)
        return str(exc.value)

    assert problem("on = 1") == "demo.toml:1: on: Input should be a valid boolean (got 1)"
    assert problem('on = "true"') == "demo.toml:1: on: Input should be a valid boolean (got 'true')"
    assert problem("label = 5").startswith("demo.toml:1: label: Input should be a valid string")
    assert problem('pair = [1, "2"]').startswith("demo.toml:1: pair[1]: Input should be a valid number")
    assert problem("sign = true") == "demo.toml:1: sign: must be the integer 1 or -1 (got True)"
    assert problem("sign = 2").startswith("demo.toml:1: sign: Input should be 1 or -1")
    assert problem("zzz = 1").startswith("demo.toml:1: zzz: unknown key")
    ok = loads("on = true\nlabel = 'x'\npair = [1, 2.5]\nsign = -1\n", "demo.toml").validate(Demo)
    assert (ok.on, ok.label, ok.pair, ok.sign) == (True, "x", (1.0, 2.5), -1)


ROOTS: list[type[BaseModel]] = [
    BodySpec,
    PuppetSpec,
    LoopParams,
    WorldSpec,
    _SimFile,
    StepsFile,
    Calibration,
    TargetFile,
]


def _open(kinds: list[Any]) -> Iterator[Any]:
    """The types in ``kinds`` and in their arguments (unions, Annotated, containers)."""
    todo = list(kinds)
    while todo:
        kind = todo.pop()
        yield kind
        todo += [a for a in getattr(kind, "__args__", ()) if not isinstance(a, str | int)]


def _models(root: type[BaseModel]) -> Iterator[type[BaseModel]]:
    seen: set[type] = set()
    todo: list[type[BaseModel]] = [root]
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        yield model
        for f in model.model_fields.values():
            todo += [k for k in _open([f.annotation]) if isinstance(k, type) and issubclass(k, BaseModel)]


def _arrays_marked(annotation: Any, metadata: list[Any]) -> bool:
    """Every tuple in the annotation is under ARRAY (on the field, or on its member of a union)."""
    if typing.get_origin(annotation) is tuple:
        return ARRAY in metadata
    if typing.get_origin(annotation) is Annotated:
        return _arrays_marked(typing.get_args(annotation)[0], [*metadata, *annotation.__metadata__])
    return all(_arrays_marked(a, []) for a in typing.get_args(annotation) if not isinstance(a, str | int))


def test_every_schema_of_a_user_file_is_a_table() -> None:
    """A schema added later with pydantic's lax default would coerce again: every model reachable
    from a file's root schema is a Table, and every tuple field takes arrays (ARRAY)."""
    for root in ROOTS:
        for model in _models(root):
            assert issubclass(model, Table), f"{model.__qualname__} (in {root.__qualname__}) is not a Table"
            for name, field in model.model_fields.items():
                assert _arrays_marked(field.annotation, field.metadata), (
                    f"{model.__qualname__}.{name}: a tuple field needs ARRAY to take a TOML array"
                )
