"""Previews draw the body there is: a two-arm puppet with no torso (the duo) was drawn on the human
model's torso and head, a picture of a body the user does not have. Now a torso and a head are
drawn only for a body whose config gives a stature (the human model, and configs built on it);
every body is drawn as its own chains with a dot where each is mounted. What the compiler says
about the duo (statements its arms cannot perform) is printed, as smhw compile prints it (preview
said nothing)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from smhw.cli import main
from smhw.model.chains import Body
from smhw.model.config import load_body
from smhw.viz.mpl import pyplot
from smhw.viz.preview import STYLE, draw
from smhw.viz.stick import HEAD_HEIGHT, skeleton

from ..conftest import HUMAN, ROOT

LEXICON = ROOT / "configs" / "gestures"

DUO = """\
version = 1
name = "duo"

[chains.right_arm]
root = "body"
origin = { xyz = [0, -0.08, 0] }
end = { joint = "wrist_flex", xyz = [0, 0, -0.04] }

[[chains.right_arm.joints]]
name = "shoulder_flex"
axis = [0, -1, 0]
limits_deg = [-60, 170]
rest_deg = 5

[[chains.right_arm.joints]]
name = "shoulder_abd"
axis = [-1, 0, 0]
limits_deg = [-10, 150]
rest_deg = 5

[[chains.right_arm.joints]]
name = "elbow_flex"
origin = { xyz = [0, 0, -0.09] }
axis = [0, -1, 0]
limits_deg = [0, 140]
rest_deg = 15

[[chains.right_arm.joints]]
name = "wrist_flex"
origin = { xyz = [0, 0, -0.08] }
axis = [0, -1, 0]
limits_deg = [-80, 80]

[chains.left_arm]
mirror = "right_arm"
"""


@pytest.fixture(scope="module")
def duo_config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("duo") / "duo.toml"
    path.write_text(DUO)
    return path


def _rest(body: Body) -> dict[str, np.ndarray]:
    return {c.name: c.rest for c in body.chains}


def test_a_body_without_a_stature_is_drawn_as_its_chains_only(duo_config: Path) -> None:
    duo = load_body(duo_config)
    assert duo.stature is None
    skel = skeleton(duo, _rest(duo))
    assert skel.head is None
    assert [kind for kind, _ in skel.strips] == ["arm", "arm"]  # one strip per arm, nothing else
    np.testing.assert_allclose(skel.mounts, [[0, -0.08, 0], [0, 0.08, 0]])
    plt = pyplot()
    fig = plt.figure()
    try:
        ax = fig.add_subplot(projection="3d")
        lines = draw(ax, skel)
        # the two arms and the mount dots: no torso-coloured line, no head ring
        assert len(lines) == 3 == len(ax.get_lines())
        assert not [ln for ln in ax.get_lines() if ln.get_color() == STYLE["torso"]["color"]]
    finally:
        plt.close(fig)


@pytest.mark.parametrize(("text", "stature"), [(None, 1.75), ('base = "human.toml"\nstature = 1.2\n', 1.2)])
def test_a_body_with_a_stature_has_the_human_torso_and_head_at_its_height(
    tmp_path: Path, text: str | None, stature: float
) -> None:
    if text is None:
        body = load_body(HUMAN)
    else:  # a child-sized human, and only its arms: the stature comes with the base
        (tmp_path / "human.toml").write_text(HUMAN.read_text())
        (tmp_path / "child.toml").write_text(f'version = 1\nname = "child"\n{text}')
        (tmp_path / "arms.toml").write_text(
            'version = 1\nname = "arms"\nbase = "child.toml"\nuse = ["right_arm", "left_arm"]\n'
        )
        body = load_body(tmp_path / "arms.toml")
    assert body.stature == pytest.approx(stature)
    skel = skeleton(body, _rest(body))
    assert skel.head is not None
    centre, radius = skel.head
    assert centre[2] == pytest.approx((HEAD_HEIGHT - 0.818) * stature)
    assert radius == pytest.approx(0.065 * stature)
    assert sum(kind == "torso" for kind, _ in skel.strips) == 4  # shoulders, spine, hips, neck
    # the shoulder bar ends at the arms' own shoulder joints
    bar = next(pts for kind, pts in skel.strips if kind == "torso")
    shoulders = sorted(float(body.chain(a).root_origin[1, 3]) for a in ("right_arm", "left_arm"))
    np.testing.assert_allclose(sorted((bar[0, 1], bar[-1, 1])), shoulders, atol=1e-9)


def test_smhw_preview_of_the_duo_draws_it_and_says_what_its_arms_cannot_do(
    duo_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "duo.png"
    gesture = LEXICON / "hello.gesture"
    assert main(["preview", str(gesture), "--config", str(duo_config), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"smhw preview: warning: {gesture}:3:5: gesture 'hello': right_arm has no hand chain" in err
    assert "'shape flat' is left out" in err
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] > 3 * im.size[1]


def test_the_human_torso_reads_the_bodys_own_shoulders_and_the_head_site() -> None:
    """One definition of each proportion: the shoulder bar ends where the body's arms are mounted
    (the config's origins, not a copy of 0.1295 H in the drawing code), and the head is drawn at
    the head site of smhw.gesture.space."""
    import dataclasses

    from smhw.gesture.space import HEAD_HEIGHT as HEAD_SITE
    from smhw.gesture.space import SHOULDER_HEIGHT

    human = load_body(HUMAN)
    chains = []
    for c in human.chains:  # shoulders 4 cm wider than the model's and 2 cm forward
        if c.name in ("right_arm", "left_arm"):
            origin = c.root_origin.copy()
            origin[0, 3] += 0.02
            origin[1, 3] += 0.04 if origin[1, 3] > 0 else -0.04
            c = dataclasses.replace(c, root_origin=origin)
        chains.append(c)
    wide = dataclasses.replace(human, chains=tuple(chains))
    skel = skeleton(wide, _rest(wide))
    bar = next(pts for kind, pts in skel.strips if kind == "torso")
    mounts = {a: wide.chain(a).root_origin[:3, 3] for a in ("right_arm", "left_arm")}
    np.testing.assert_allclose(bar[0], mounts["right_arm"], atol=1e-12)
    np.testing.assert_allclose(bar[-1], mounts["left_arm"], atol=1e-12)
    assert skel.head is not None
    assert wide.stature is not None
    assert skel.head[0][2] == pytest.approx((HEAD_SITE - SHOULDER_HEIGHT) * wide.stature)
