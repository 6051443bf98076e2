"""A fault aimed at a servo ID that no simulated bus has is an error, not a fault that never fires."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from smhw.cli import main
from smhw.errors import ConfigError
from smhw.runtime import load_puppet, simulated_buses
from smhw.sim.faults import check_servo_ids

ROOT = Path(__file__).resolve().parents[2]
KOCH = ROOT / "configs" / "koch.toml"  # one bus "arm", servos 1-6
SIGNER = ROOT / "configs" / "signer.toml"  # buses "right" and "left", servos 1-11 on each

ARM = {"arm": [1, 2, 3, 4, 5, 6]}


@pytest.mark.parametrize(
    ("spec", "item", "missing"),
    [
        ("unplug@9:1s", "unplug@9:1s", "no servo 9 "),
        ("unplug@2+9:1s-2s", "unplug@2+9:1s-2s", "no servo 9 "),
        ("drop@1+7+8:0.1", "drop@1+7+8:0.1", "no servos 7, 8 "),
        ("corrupt@0:5%", "corrupt@0:5%", "no servo 0 "),
        ("truncate@12:0.1", "truncate@12:0.1", "no servo 12 "),
        ("noise@7:0.1", "noise@7:0.1", "no servo 7 "),
        ("drop:0.01, late@99:0.1/30ms", "late@99:0.1/30ms", "no servo 99 "),
    ],
)
def test_every_targeted_kind_names_the_id_the_item_and_the_ids_there_are(
    spec: str, item: str, missing: str
) -> None:
    with pytest.raises(ConfigError) as exc:
        check_servo_ids(spec, ARM)
    msg = str(exc.value)
    assert msg.startswith(f"--faults: {item!r}: {missing}on the simulated bus"), msg
    assert msg.endswith("bus 'arm' has IDs 1, 2, 3, 4, 5, 6"), msg


def test_faults_on_servos_that_exist_or_on_every_servo_pass() -> None:
    check_servo_ids("unplug@6:1s,drop@1+2:0.1,late:0.1/30ms,brownout:2s,noise:0.01", ARM)
    check_servo_ids("", ARM)


def test_one_spec_for_every_bus_needs_the_id_on_some_bus_and_per_bus_specs_on_their_bus() -> None:
    buses = {"right": [1, 2, 3], "left": [7, 8]}
    check_servo_ids("unplug@3+8:1s", buses)  # every bus gets the SPEC; each ID is on one of them
    with pytest.raises(
        ConfigError,
        match=r"'drop@5:0.1': no servo 5 on any simulated bus; bus 'right' has "
        r"IDs 1, 2, 3; bus 'left' has IDs 7, 8",
    ):
        check_servo_ids("drop@5:0.1", buses)
    with pytest.raises(ConfigError, match=r"'unplug@8:1s': no servo 8 on bus 'right'"):
        check_servo_ids({"right": "unplug@8:1s", "left": ""}, buses)
    with pytest.raises(
        ConfigError, match=r"faults for bus 'middle', which is not simulated; the buses are right, left"
    ):
        check_servo_ids({"middle": "drop:0.1"}, buses)


def test_simulated_buses_refuse_a_fault_on_a_missing_servo() -> None:
    signer = load_puppet(SIGNER)
    with pytest.raises(
        ConfigError, match=r"'unplug@12:1s': no servo 12 on any simulated bus; bus 'right' has IDs 1, "
    ):
        simulated_buses(signer, faults="unplug@12:1s")
    with pytest.raises(ConfigError, match=r"'unplug@4\+12:1s': no servo 12 on bus 'left'"):
        simulated_buses(signer, faults={"left": "unplug@4+12:1s", "right": ""})
    sims = simulated_buses(signer, faults={"right": "unplug@11:1s", "left": "drop@1:0.5"})
    assert [f.ids for f in sims["right"].faults.faults] == [frozenset({11})]


def test_play_refuses_the_fault_before_the_show(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    show = tmp_path / "reach.toml"
    show.write_text('version = 1\n[[target]]\nchain = "arm"\nt = 0.5\nangles = { shoulder_pan = 0.5 }\n')
    record = tmp_path / "out.csv"
    args = ["play", str(show), "--config", str(KOCH), "--bus", "sim", "--record", str(record)]
    assert main([*args, "--faults", "unplug@9:1s"]) == 2
    err = capsys.readouterr().err
    assert (
        "smhw play: error: --faults: 'unplug@9:1s': no servo 9 on the simulated bus; "
        "bus 'arm' has IDs 1, 2, 3, 4, 5, 6" in err
    )
    assert not record.exists()  # refused before anything ran


def test_sim_serve_and_sim_config_files_refuse_faults_on_missing_servos(tmp_path: Path) -> None:
    """The same rule where a simulated bus is described on its own: ``smhw sim serve --faults``,
    the ``faults`` key of a sim config file, and any spec built into a bus."""
    from smhw.sim.config import BusSpec, build_bus, spec_from_args

    with pytest.raises(
        ConfigError,
        match=r"^--faults: 'unplug@9:1s': no servo 9 on the simulated bus; bus 'sim' has IDs 1, 2$",
    ):
        spec_from_args(["1=xl430-w250", "2=xl430-w250"], faults="unplug@9:1s")
    config = tmp_path / "bus.toml"
    config.write_text('faults = "drop@3:0.1"\n\n[[servo]]\nid = 1\nmodel = "xl430-w250"\n')
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(config))}:1: faults: 'drop@3:0.1': no servo 3 "):
        spec_from_args([], config=config)  # at the file's line (D7)
    spec_from_args(["3=xl430-w250"], config=config)  # the servo comes from the command line: fine
    with pytest.raises(ConfigError, match="no servo 5 "):
        build_bus(BusSpec(spec_from_args(["1=xl430-w250"]).servos, faults="late@5:0.1/30ms"))
    assert main(["sim", "serve", "--servo", "1=xl430-w250", "--faults", "unplug@9:1s"]) == 2
