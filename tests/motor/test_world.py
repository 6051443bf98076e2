"""The kinematic world: where the body stands, and the contact, liftoff and collision events of the feet.

The feet are moved by setting the controller's output angles directly, so each test poses the legs
exactly as it needs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from smhw.errors import ConfigError
from smhw.model.chains import Body
from smhw.model.controller import Controller
from smhw.motor.world import KinematicWorld, Obstacle, Step, WorldSpec, default_feet, load_world


def set_leg(ctl: Controller, chain: str, **deg: float) -> None:
    c = ctl.body.chain(chain)
    sl = ctl.slice(chain)
    for joint, value in deg.items():
        ctl.y[sl.start + c.joint_index(joint)] = math.radians(value)


def level(ctl: Controller, chain: str, hip: float, knee: float) -> None:
    """Hip and knee flexion with the ankle keeping the foot level (no pelvis tilt)."""
    set_leg(ctl, chain, hip_flex=hip, knee_flex=knee, ankle_flex=knee - hip)


FLAT = WorldSpec(pelvis_tilt_deg=0)


def standing(body: Body) -> Controller:
    """Both legs straight with flat feet."""
    ctl = Controller(body)
    level(ctl, "left_leg", 0, 0)
    level(ctl, "right_leg", 0, 0)
    return ctl


def test_feet_from_the_body(human: Body) -> None:
    assert default_feet(human) == {"right_foot": "right_leg", "left_foot": "left_leg"}
    with pytest.raises(ConfigError, match="unknown chain 'tail'"):
        KinematicWorld(human, WorldSpec(feet={"left_foot": "tail"}))
    with pytest.raises(ConfigError, match="has no end point"):
        KinematicWorld(human, WorldSpec(feet={"hand": "right_hand"}))


def test_standing_both_feet_on_the_ground(human: Body) -> None:
    ctl = standing(human)
    world = KinematicWorld(human, FLAT)
    assert world.update(0.0, ctl) == []
    assert world.in_contact("left_foot") and world.in_contact("right_foot")
    for foot in ("left_foot", "right_foot"):
        heel, toe = world.points(foot)
        assert heel[2] == pytest.approx(0.0, abs=1e-9) and toe[2] == pytest.approx(0.0, abs=1e-9)
        assert toe[0] - heel[0] == pytest.approx(0.16 * human.chain("left_leg").reach)
    values = dict(zip(world.columns, world.values(), strict=True))
    # the body origin (between the shoulders) stands a hip height plus a straight leg above the ground
    assert values["world.z"] == pytest.approx(0.288 * 1.75 + human.chain("left_leg").reach)
    # pitched forward by the default pelvis tilt, straight legs lean back and stand on their toes
    tilted = KinematicWorld(human)
    tilted.update(0.0, ctl)
    heel, toe = tilted.points("left_foot")
    assert toe[2] == pytest.approx(0.0, abs=1e-9)
    assert heel[2] == pytest.approx((toe[0] - heel[0]) * math.tan(math.radians(10)), abs=1e-3)


def test_lift_and_land_one_foot(human: Body) -> None:
    ctl = standing(human)
    world = KinematicWorld(human, FLAT)
    world.update(0.0, ctl)
    events = []
    for k, knee in enumerate([10, 20, 40, 60, 40, 20, 10, 5, 0]):
        level(ctl, "left_leg", knee / 2, knee)
        events += world.update(0.1 * (k + 1), ctl)
    kinds = [(e.kind, e.subject) for e in events]
    assert kinds == [("liftoff", "left_foot"), ("contact", "left_foot")]
    assert "heel" in events[1].detail
    assert world.support == "left_foot"
    assert world.max_scuff == 0.0


def test_support_foot_does_not_slide_and_the_body_moves_over_it(human: Body) -> None:
    ctl = standing(human)
    world = KinematicWorld(human, FLAT)
    world.update(0.0, ctl)
    level(ctl, "left_leg", 20, 40)  # lift the left foot: the right carries the body
    world.update(0.1, ctl)
    right_heel = world.values()[world.columns.index("world.right_foot.x")]
    x0 = world.position[0]
    for k in range(1, 6):
        level(ctl, "right_leg", -3.0 * k, 0)  # the stance leg swings back, its foot flat ...
        world.update(0.1 + 0.1 * k, ctl)
        assert world.values()[world.columns.index("world.right_foot.x")] == pytest.approx(
            right_heel, abs=1e-9
        )
    assert world.position[0] > x0 + 0.05  # ... so the body moves forward


def test_a_raised_step_is_met_earlier(human: Body) -> None:
    """A foot held forward comes down as the stance knee bends: on a 5 cm step it lands sooner."""

    def landing_knee(spec: WorldSpec) -> float:
        ctl = standing(human)
        world = KinematicWorld(human, spec)
        world.update(0.0, ctl)
        level(ctl, "left_leg", 30, 20)
        world.update(0.01, ctl)
        for k, knee in enumerate(np.linspace(0, 60, 121)):
            level(ctl, "right_leg", float(knee) / 2, float(knee))
            for e in world.update(0.02 + 0.01 * k, ctl):
                if e.kind == "contact" and e.subject == "left_foot":
                    assert world.support == "left_foot"
                    return float(knee)
        raise AssertionError("never landed")

    flat = landing_knee(FLAT)
    step = landing_knee(WorldSpec(pelvis_tilt_deg=0, steps=[Step(x0=0.2, x1=1.0, height=0.05)]))
    assert 0 < step < flat - 10  # the higher ground is met while the stance knee is still straighter


def test_side_of_a_step_and_an_obstacle_are_collisions(human: Body) -> None:
    ctl = standing(human)
    spec = WorldSpec(pelvis_tilt_deg=0, obstacles=[Obstacle(name="box", x0=0.25, x1=0.35, z0=0.0, z1=0.3)])
    world = KinematicWorld(human, spec)
    world.update(0.0, ctl)
    events = []
    level(ctl, "left_leg", 15, 40)
    events += world.update(0.1, ctl)
    for k, hip in enumerate(range(15, 60, 3)):  # swing the lifted foot forward into the box
        level(ctl, "left_leg", hip, 40)
        events += world.update(0.2 + 0.1 * k, ctl)
    hits = [e for e in events if e.kind == "collision"]
    assert hits and "box" in hits[0].detail
    assert len(hits) <= 2  # heel and toe each report entering once, not every cycle

    ctl = standing(human)
    world = KinematicWorld(human, WorldSpec(pelvis_tilt_deg=0, steps=[Step(x0=0.25, x1=2.0, height=0.15)]))
    world.update(0.0, ctl)
    events = []
    level(ctl, "left_leg", 15, 40)
    events += world.update(0.1, ctl)
    for k, hip in enumerate(range(15, 60, 3)):
        level(ctl, "left_leg", hip, 40)
        events += world.update(0.2 + 0.1 * k, ctl)
    hits = [e for e in events if e.kind == "collision"]
    assert hits and "side of step 1" in hits[0].detail


def test_toe_scuff_is_a_collision_not_a_landing(human: Body) -> None:
    ctl = standing(human)
    world = KinematicWorld(human, FLAT)
    world.update(0.0, ctl)
    level(ctl, "left_leg", 10, 20)
    events = world.update(0.1, ctl)
    assert [e.kind for e in events] == ["liftoff"]
    set_leg(ctl, "left_leg", ankle_flex=-45)  # point the toe into the ground
    events = world.update(0.2, ctl)
    assert [e.kind for e in events] == ["collision"] and "toe scuffed" in events[0].detail
    assert not world.in_contact("left_foot") and world.max_scuff > 0.0


def test_world_file_errors_name_file_line_key(tmp_path) -> None:  # type: ignore[no-untyped-def]
    good = tmp_path / "w.toml"
    good.write_text("version = 1\n[[steps]]\nx0 = 1.0\nx1 = 2.0\nheight = 0.1\n")
    assert load_world(good).steps[0].height == 0.1
    bad = tmp_path / "bad.toml"
    bad.write_text("version = 1\n[[steps]]\nx0 = 1.0\nx1 = 0.5\nheight = 0.1\n")
    with pytest.raises(ConfigError) as info:
        load_world(bad)
    assert "bad.toml:4: steps[0].x1: x1 (0.5) must be beyond x0 (1.0)" in str(info.value)  # the line of x1
    typo = tmp_path / "typo.toml"
    typo.write_text("version = 1\nstep = []\n")
    with pytest.raises(ConfigError, match=r"typo\.toml:2: step: unknown key"):
        load_world(typo)


def test_the_shipped_step_world_is_walked(human: Body) -> None:
    from smhw.motor.walk import prepare, run_program

    from .conftest import ROOT, WALK

    spec = load_world(ROOT / "configs" / "programs" / "step.world.toml")
    compiled, world = prepare(WALK, human, world=spec, params={"steps": 8})
    result = run_program(compiled, world)
    assert result.finished
    on_step = [e for e in result.events if e.kind == "contact" and "on step 1" in e.detail]
    assert len(on_step) >= 3 and not [e for e in result.events if "side of step" in e.detail]
