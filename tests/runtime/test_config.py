"""Puppet configs: the signer and the test arm load; every mistake names file, line and key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from smhw.calibration.data import Calibration, ServoCalibration, default_path, save
from smhw.errors import ConfigError
from smhw.runtime import load_puppet

from .conftest import ARM, SIGNER

ARM_TEXT = ARM.read_text()


def _write(tmp_path: Path, text: str, name: str = "puppet.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _error(tmp_path: Path, text: str) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_puppet(_write(tmp_path, text))
    return info.value


def test_the_signer_has_two_arms_and_two_tendon_hands_on_two_buses() -> None:
    p = load_puppet(SIGNER)
    assert set(p.buses) == {"right", "left"}
    assert p.body.chain_names == ("right_arm", "left_arm", "right_hand", "left_hand")
    for side in ("right", "left"):
        servos = p.on_bus(side)
        arm = [s for s in servos if s.joints[0][0] == f"{side}_arm"]
        hand = [s for s in servos if s.joints[0][0] == f"{side}_hand"]
        shoulder = [s for s in arm if s.joints[0][1].startswith("shoulder")]
        assert 2 <= len(shoulder) <= 3
        assert [s.joints[0][1] for s in arm if s.joints[0][1] == "elbow_flex"] == ["elbow_flex"]
        assert (
            1 <= len([s for s in arm if s.joints[0][1] in ("forearm_pron", "wrist_flex", "wrist_dev")]) <= 2
        )
        assert all(s.model.name.startswith(("xl", "xm")) for s in servos)  # Dynamixel X series
        fingers = {s.joints[0][1].split("_")[0] for s in hand}
        assert fingers == {"thumb", "index", "middle", "ring", "little"}  # one servo per finger
        for s in hand:
            names = [j for _, j, _ in s.joints]
            assert len(names) == 3 and names[0].endswith("mcp_flex")  # a tendon over three joints
    # sized like the human model: the same chains at the same stature
    from smhw.model.config import load_body

    human = load_body(SIGNER.parent / "human.toml")
    assert p.body.chain("right_arm").reach == pytest.approx(human.chain("right_arm").reach)
    # the left side is calibrated mirror-image
    assert p.servo("l_elbow").calibration.direction == -1
    assert p.servo("r_index").calibration.reference_ticks == 1024
    assert p.calibration_source == "config"


def test_the_test_arm_has_a_coupled_servo_and_a_virtual_joint() -> None:
    p = load_puppet(ARM)
    grip = p.servo("grip")
    assert grip.joints == (("grip", "a", 1.0), ("grip", "b", 0.5))
    driven = {(c, j) for s in p.servos for c, j, _ in s.joints}
    assert ("arm", "roll") not in driven
    assert p.servo("elbow").max_velocity == pytest.approx(p.servo("elbow").model.max_speed)
    assert grip.label == "grip (1·grip.a + 0.5·grip.b; bus 'main', id 4)"


@pytest.mark.parametrize(
    ("old", "new", "key", "says"),
    [
        (
            'joint = "arm.elbow"',
            'joint = "arm.knee"',
            "servos.elbow.joint",
            "chain 'arm' has no joint 'knee'",
        ),
        ('joint = "arm.elbow"', 'joint = "leg.knee"', "servos.elbow.joint", "unknown chain 'leg'"),
        ('joint = "arm.elbow"', 'joint = "elbow"', "servos.elbow.joint", "is not <chain>.<joint>"),
        ("id = 2\n", "id = 1\n", "servos.elbow.id", "already servo 'shoulder'"),
        ('bus = "main"\nid = 3', 'bus = "mian"\nid = 3', "servos.wrist.bus", "unknown bus 'mian'"),
        (
            'model = "xl330-m288"\njoint',
            'model = "xl999"\njoint',
            "servos.wrist.model",
            "unknown servo model",
        ),
        (
            'joint = "arm.wrist"',
            'joint = "arm.elbow"',
            "servos.wrist.joint",
            "already driven by servo 'elbow'",
        ),
        ('"grip.b" = 0.5', '"grip.b" = 0.0', "servos.grip.joints.grip.b", "coefficient of 0"),
        (
            "[calibration.elbow]\ndirection = -1",
            "[calibration.elbw]\ndirection = -1",
            "calibration.elbw",
            "no servo",
        ),
        (
            "[calibration.elbow]\ndirection = -1",
            "[calibration.elbow]\nrange_min = 3000\nrange_max = 100",
            "calibration.elbow.range_min",
            "must be below",
        ),
        ("rate = 100\n", "rate = -5\n", "runtime.rate", "greater than or equal to 1"),
        ("rate = 100\n", "rate = 0.5\n", "runtime.rate", "greater than or equal to 1 (got 0.5)"),
        ("rate = 100\n", "rate = 100\nspin = -0.001\n", "runtime.spin", "greater than or equal to 0"),
        ('stop = "rest"', 'stop = "drop"', "runtime.stop", "'rest', 'hold' or 'off'"),
    ],
)
def test_config_mistakes_name_file_line_and_key(
    tmp_path: Path, old: str, new: str, key: str, says: str
) -> None:
    text = (
        ARM_TEXT
        if "stop =" not in old
        else ARM_TEXT.replace("ramp_time = 0.5", 'ramp_time = 0.5\nstop = "rest"')
    )
    assert old in text
    err = _error(tmp_path, text.replace(old, new, 1))
    assert err.file is not None and err.file.endswith("puppet.toml")
    assert err.line is not None
    assert key in str(err), str(err)
    assert says in str(err), str(err)
    line = (tmp_path / "puppet.toml").read_text().splitlines()[err.line - 1]
    last = key.split(".")[-1].strip('"')
    assert last in line or f"[{key}]" in line or line.startswith("["), (line, str(err))


def test_a_joint_and_a_coupling_at_once_is_an_error(tmp_path: Path) -> None:
    text = ARM_TEXT.replace('joint = "arm.elbow"', 'joint = "arm.elbow"\njoints = { "arm.roll" = 1.0 }')
    err = _error(tmp_path, text)
    assert "servos.elbow" in str(err) and "exactly one of joint" in str(err)


def test_mixed_protocols_on_one_bus_are_refused(tmp_path: Path) -> None:
    text = ARM_TEXT.replace(
        'model = "xl330-m288"\njoint = "arm.wrist"', 'model = "sts3215"\njoint = "arm.wrist"'
    )
    err = _error(tmp_path, text)
    assert "servos.wrist.model" in str(err) and "one bus carries one protocol" in str(err)


def test_a_calibrated_range_that_misses_the_joint_limits_is_refused(tmp_path: Path) -> None:
    # elbow limits 0..150 deg; a range of 100 ticks far on the negative side cannot hold it
    text = ARM_TEXT.replace(
        "[calibration.elbow]\ndirection = -1",
        "[calibration.elbow]\nrange_min = 0\nrange_max = 100\nreference_ticks = 100\nreference_angle = -1.0",
    )
    err = _error(tmp_path, text)
    assert ": calibration.elbow.reference_angle: " in str(err) and "does not overlap" in str(err)


def test_a_body_config_is_not_a_puppet() -> None:
    with pytest.raises(ConfigError) as info:
        load_puppet(SIGNER.parent / "human.toml")
    assert "body config, not a puppet" in str(info.value)


def test_the_calibration_file_wins_over_the_config(tmp_path: Path) -> None:
    p = load_puppet(ARM)
    servos = {s.name: s.calibration for s in p.servos}
    servos["shoulder"] = ServoCalibration(
        bus="main",
        id=1,
        model="xl430-w250",
        direction=-1,
        range_min=1000,
        range_max=3000,
        reference_ticks=2100,
    )
    cal = Calibration(puppet="testarm", servos=servos)
    # the default location (SMHW_CONFIG_DIR is a temporary directory here)
    save(cal, default_path("testarm"))
    q = load_puppet(ARM)
    assert q.calibration_source == str(default_path("testarm"))
    assert q.servo("shoulder").calibration.reference_ticks == 2100
    # an explicit file wins over the default location
    other = cal.with_servo("shoulder", servos["shoulder"].model_copy(update={"reference_ticks": 1900}))
    path = save(other, tmp_path / "mine.toml")
    r = load_puppet(ARM, calibration=path)
    assert r.servo("shoulder").calibration.reference_ticks == 1900
    assert r.calibrated


def test_a_calibration_file_for_another_build_is_refused(tmp_path: Path) -> None:
    p = load_puppet(ARM)
    servos = {s.name: s.calibration for s in p.servos}
    servos["elbow"] = ServoCalibration.default("main", 7, "xl430-w250")
    path = save(Calibration(puppet="testarm", servos=servos), tmp_path / "cal.toml")
    with pytest.raises(ConfigError) as info:
        load_puppet(ARM, calibration=path)
    assert "elbow" in str(info.value) and "id 7" in str(info.value)


def test_velocity_limits_and_calibration_are_si(tmp_path: Path) -> None:
    text = ARM_TEXT.replace('joint = "arm.elbow"', 'joint = "arm.elbow"\nmax_velocity = 2.5')
    p = load_puppet(_write(tmp_path, text))
    elbow = p.servo("elbow")
    assert elbow.max_velocity == 2.5
    # direction -1: a positive elbow angle is fewer ticks than mid-range
    assert elbow.calibration.ticks(math.radians(90)) == pytest.approx(2048 - 1024)


def test_a_calibration_file_whose_range_misses_the_joints_is_named_at_its_line(tmp_path: Path) -> None:
    """The error names the calibration file's line, not the puppet config's servo table (which
    is fine): here the reference angle, 90 rad, is what is wrong."""
    from smhw.calibration.data import Calibration
    from smhw.calibration.data import load as load_calibration
    from smhw.calibration.data import save as save_calibration
    from smhw.calibration.puppet import load_uncalibrated

    so101 = Path(__file__).resolve().parents[2] / "configs" / "so101.toml"
    puppet = load_uncalibrated(so101)
    good = tmp_path / "good.toml"
    save_calibration(
        Calibration(puppet=puppet.name, servos={s.name: s.calibration for s in puppet.servos}), good
    )
    text = good.read_text()
    assert load_calibration(good)  # a well-formed file
    lines = text.splitlines()
    table = lines.index("[servos.shoulder_pan]")
    ref = next(i for i in range(table, len(lines)) if lines[i].startswith("reference_angle"))
    lines[ref] = "reference_angle = 90.0"
    bad = tmp_path / "bad.toml"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as info:
        load_puppet(so101, calibration=bad)
    assert str(info.value).startswith(
        f"{bad}:{ref + 1}: servos.shoulder_pan.reference_angle: its calibrated range"
    )
