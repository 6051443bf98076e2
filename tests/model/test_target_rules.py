"""One set of target rules: what the file reader refuses, Controller.add and the writer refuse too;
numpy numbers are plain numbers; a start pose obeys the limits a target's angles obey."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smhw.errors import ConfigError
from smhw.model.chains import Body
from smhw.model.controller import Controller, ModelError
from smhw.model.targets import Target, dumps_targets, load_targets, save_targets

P3 = (0.3, -0.2, -0.25)

BAD = [
    (Target("right_arm", -1.0, position=P3), "t", ">= 0"),
    (Target("right_arm", float("nan"), position=P3), "t", "finite"),
    (Target("right_arm", 1.0, position=P3, tau=-1.0), "tau", "> 0"),
    (Target("right_arm", 1.0, position=P3, K=0.0), "K", "> 0"),
    (Target("right_arm", 1.0, orientation=(1.0, 0.0, 0.0)), "orientation", "needs 4 numbers"),  # type: ignore[arg-type]
    (Target("right_arm", 1.0, position="abc"), "position", "needs 3 numbers"),  # type: ignore[arg-type]
]


@pytest.mark.parametrize(("target", "key", "words"), BAD)
def test_controller_add_refuses_what_the_file_reader_refuses(
    human: Body, target: Target, key: str, words: str
) -> None:
    with pytest.raises(ModelError, match=rf"{key}: .*{words}"):
        Controller(human).add([target])


@pytest.mark.parametrize(("target", "key", "words"), BAD)
def test_writer_refuses_a_target_the_reader_would_refuse(
    tmp_path: Path, target: Target, key: str, words: str
) -> None:
    good = Target("right_arm", 0.5, position=P3)
    with pytest.raises(ConfigError, match=rf"target\[1\]\.{key}: .*{words}"):
        dumps_targets([good, target])
    path = tmp_path / "t.toml"
    with pytest.raises(ConfigError):
        save_targets(path, [good, target])
    assert not path.exists()


def test_numpy_numbers_and_arrays_are_accepted(human: Body, tmp_path: Path) -> None:
    tgs = [
        Target("right_arm", np.int64(1), position=np.array(P3), tau=np.float32(0.02), K=np.float64(2)),
        Target("right_arm", np.float32(2.0), orientation=np.array([1.0, 0.0, 0.0, 0.0]), hold=np.int32(0)),
        Target("right_hand", np.float32(0.8), angles={"index_pip": np.float32(0.5)}),
    ]
    assert tgs[0].position == P3 and type(tgs[0].t) is float and type(tgs[0].position[0]) is float
    ids = Controller(human).add(tgs)
    assert len(ids) == 3
    path = tmp_path / "np.toml"
    save_targets(path, tgs)
    back = load_targets(path, human)
    assert back[0].position == P3 and back[0].K == 2.0 and back[2].angles["index_pip"] == pytest.approx(0.5)


def test_pose_outside_the_limits_is_refused_with_a_degrees_hint(human: Body) -> None:
    with pytest.raises(
        ModelError, match=r"right_arm\.elbow_flex: 90 rad is outside .*limits.* deg would be 1\.571"
    ):
        Controller(human, pose={"right_arm": {"elbow_flex": 90}})
    ctl = Controller(human)
    with pytest.raises(ModelError, match="elbow_flex"):
        ctl.reset(0.0, {"right_arm": {"elbow_flex": -1.0}})
    ok = Controller(human, pose={"right_arm": {"elbow_flex": np.float32(1.0)}})
    assert ok.joint_angles("right_arm")["elbow_flex"] == pytest.approx(1.0, abs=1e-6)


def test_virtual_target_refuses_what_it_cannot_answer(human: Body) -> None:
    ctl = Controller(human)
    with pytest.raises(ModelError, match=r"'right_hand' has no end point.*kind='angles'"):
        ctl.virtual_target("right_hand", 0.5)
    with pytest.raises(ModelError, match="finite"):
        ctl.virtual_target("right_arm", float("nan"))
    assert ctl.virtual_target("right_hand", 0.5, "angles").shape == (human.chain("right_hand").dof,)
    np.testing.assert_allclose(ctl.virtual_target("right_arm", 0.0), ctl.end_point("right_arm"), atol=1e-9)
