"""The servo loop: kernel == numpy reference, limits, unreachable targets, no NaN, the runtime API."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from smhw.model import kinematics
from smhw.model.chains import Body
from smhw.model.controller import Controller, ModelError, UnreachableTargetWarning
from smhw.model.layout import WINDOW
from smhw.model.reference import ReferenceController
from smhw.model.rotations import axis_angle, matrix_quat
from smhw.model.targets import Target

ARM_START = {"shoulder_flex": 0.5, "shoulder_abd": 0.26, "shoulder_rot": 0.7, "elbow_flex": 1.75}


def human_scenario(ctl: Controller) -> None:
    x0 = ctl.end_point("right_arm")
    ctl.add(
        [
            Target("right_arm", 0.10, position=tuple(x0 + np.array([0.15, 0.05, 0.12])), tau=0.01),
            Target(
                "right_arm",
                0.30,
                position=tuple(x0 + np.array([0.20, 0.12, 0.25])),
                orientation=(0.92, 0.0, 0.39, 0.0),
            ),
            Target("right_hand", 0.05, angles={"index_mcp_flex": 1.2, "thumb_pip": 0.5}),
            Target("right_hand", 0.25, angles={"index_pip": 1.0}, K=2.0, hold=0.1),
            Target("left_leg", 0.05, angles={"knee_flex": 0.8}),
            Target("left_leg", 0.20, position=(0.1, 0.17, -1.3)),
            Target("left_arm", 0.15, orientation=(0.0, 1.0, 0.0, 0.0), tau=0.03),
        ]
    )


def test_kernel_matches_numpy_reference_on_the_human_body(human: Body) -> None:
    """Every chain kind at once: positions, orientations, angles, holds, K, a hand hanging from the arm."""
    fast, slow = (
        Controller(human, pose={"right_arm": ARM_START}),
        ReferenceController(human, pose={"right_arm": ARM_START}),
    )
    for ctl in (fast, slow):
        human_scenario(ctl)
    moved = 0.0
    for k in range(1, 401):
        t = k / 1000
        assert fast.advance(t) == slow.advance(t)
        moved = max(moved, float(np.max(np.abs(fast.q - fast.q[0]))))
        if k % 50 == 0:
            for name in ("q", "y", "v"):
                np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-9)
    assert moved > 0.3  # the scenario really moves
    np.testing.assert_array_equal(fast.cstate_i, slow.cstate_i)


def test_kernel_matches_reference_for_substeps_rates_metric_and_measured(torso_arm: Body) -> None:
    """Chains at different rates advanced by bus-cycle time steps; a Cartesian chain hanging from a
    moving chain; the plain transpose metric; measured joint angles as the observation."""
    from dataclasses import replace

    arm = torso_arm.chain("arm")
    body = replace(
        torso_arm,
        chains=tuple(
            replace(c, loop=c.loop.model_copy(update={"position_metric": "transpose", "observe": "measured"}))
            if c.name == "arm"
            else c
            for c in torso_arm.chains
        ),
    )
    ctls = [Controller(body), ReferenceController(body)]
    x0 = ctls[0].end_point("arm")
    for ctl in ctls:
        ctl.add(
            [
                Target("torso", 0.05, angles={"yaw": 0.6, "pitch": 0.3}),
                Target("arm", 0.1, position=tuple(x0 + np.array([0.1, -0.1, 0.2]))),
                Target("head", 0.02, angles={"pan": -0.5, "roll": 0.2}),
            ]
        )
    for k in range(1, 61):  # a 200 Hz bus: 5 substeps of the 1 kHz chains, 2 of the 400 Hz head
        t = k / 200
        for ctl in ctls:
            if k % 3 == 0:  # a lagging measurement of the arm
                ctl.observe("arm", ctl.state("arm") * 0.9)
            ctl.advance(t)
    for name in ("q", "y", "v"):
        np.testing.assert_allclose(getattr(ctls[0], name), getattr(ctls[1], name), rtol=0, atol=1e-9)
    assert ctls[0].chain_time("head") == pytest.approx(0.3) and ctls[0].chain_time("arm") == pytest.approx(
        0.3
    )
    assert arm.dof == 4


def test_reaches_position_orientation_and_angles(human: Body) -> None:
    ctl = Controller(human, pose={"right_arm": ARM_START})
    x0, r0 = kinematics.end_frame(human, "right_arm", {"right_arm": ctl.state("right_arm")})
    goal = x0 + np.array([0.1, -0.05, 0.15])
    turned = matrix_quat(axis_angle(np.array([0.0, 0.6, 0.8]), 0.4) @ r0)  # hand turned 0.4 rad
    ids = ctl.add(
        [
            Target("right_arm", 0.2, position=tuple(goal), orientation=tuple(turned)),
            Target("right_hand", 0.2, angles={"middle_pip": 1.2, "thumb_mcp_abd": 0.6}),
            Target("right_leg", 0.2, angles={"hip_flex": 0.5, "knee_flex": 1.0, "ankle_flex": -0.2}),
        ]
    )
    ctl.advance(3.0)
    for ident in ids:
        assert ctl.reached(ident), ctl.target_errors(ident)
    hand = ctl.joint_angles("right_hand")
    assert hand["middle_pip"] == pytest.approx(1.2, abs=1e-3)
    assert hand["index_pip"] == pytest.approx(
        human.chain("right_hand").joints[2].rest, abs=1e-9
    )  # not named: kept
    assert ctl.angle("right_leg", "knee_flex") == pytest.approx(1.0, abs=1e-3)
    st = ctl.status("right_arm")
    assert (
        st.target_id == ids[0] and st.reached and st.position_error is not None and st.position_error < 1e-3
    )


def test_unreachable_target_ends_at_nearest_point_with_warning(human: Body) -> None:
    ctl = Controller(human, pose={"right_arm": ARM_START})
    arm = human.chain("right_arm")
    shoulder = np.array([0.0, -0.1295 * 1.75, 0.0])
    far = shoulder + np.array([2.0, -1.0, 0.5])
    with pytest.warns(UnreachableTargetWarning, match="beyond its reach"):
        (ident,) = ctl.add(Target("right_arm", 0.1, position=tuple(far)))
    ctl.advance(4.0)
    x = ctl.end_point("right_arm")
    assert np.all(np.isfinite(ctl.y)) and np.all(np.isfinite(ctl.q))
    # stretched toward the target: nearly full reach, along the shoulder -> target line
    direction = (far - shoulder) / np.linalg.norm(far - shoulder)
    assert np.linalg.norm(x - shoulder) > 0.97 * arm.reach
    assert np.dot((x - shoulder) / np.linalg.norm(x - shoulder), direction) > 0.99
    assert not ctl.reached(ident)


def test_joint_limits_hold_for_extreme_targets(human: Body) -> None:
    rng = np.random.default_rng(5)
    ctl = Controller(human)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnreachableTargetWarning)
        for k in range(12):
            p = rng.normal(size=3) * 10.0 ** rng.integers(-3, 4)
            ctl.add(Target("right_arm", 0.1 * (k + 1), position=tuple(p), tau=10.0 ** rng.uniform(-6, 1)))
            ctl.add(
                Target(
                    "left_arm",
                    0.1 * (k + 1),
                    orientation=tuple(_unit(rng)),
                    K=10.0 ** rng.uniform(-3, 3),
                )
            )
    for k in range(1, 31):
        ctl.advance(k * 0.05)
        assert np.all(np.isfinite(ctl.q)) and np.all(np.isfinite(ctl.y)) and np.all(np.isfinite(ctl.v))
        for c in human.chains:
            y = ctl.angles(c.name)
            assert np.all(y >= c.lower - 1e-12) and np.all(y <= c.upper + 1e-12)


def _unit(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    out: np.ndarray = q / np.linalg.norm(q)
    return out


def test_runtime_api(human: Body) -> None:
    ctl = Controller(human, t=10.0, pose={"right_leg": {"knee_flex": 0.4}})
    assert ctl.angle("right_leg", "knee_flex") == pytest.approx(0.4)
    x_rest = ctl.end_point("right_leg")
    assert ctl.advance(10.0) == 0
    assert ctl.advance(10.005) == 30  # 5 steps of each of the 6 chains at 1 kHz
    np.testing.assert_allclose(ctl.end_point("right_leg"), x_rest)  # no target: the pose is kept exactly
    # targets appended while running; the reactive caller asks for "reached"
    (ident,) = ctl.add(Target("right_leg", ctl.t, angles={"knee_flex": 0.9}))
    for k in range(1, 400):
        ctl.advance(10.005 + k * 0.005)
        if ctl.reached(ident):
            break
    assert ctl.reached(ident) and 10.4 < ctl.t < 12.0
    assert ctl.status("right_leg").target_id == ident
    with pytest.raises(ModelError, match="went backwards"):
        ctl.advance(10.0)
    with pytest.raises(ModelError, match="unknown chain"):
        ctl.observe("tail", [0.0])
    with pytest.raises(ModelError, match="unknown joint"):
        ctl.angle("right_leg", "toe")
    with pytest.raises(ModelError, match="finite"):
        ctl.observe("right_leg", [0.0, math.inf, 0, 0, 0, 0])
    with pytest.raises(ModelError, match="6 joints"):
        ctl.observe("right_leg", [0.0, 0.0])
    with pytest.raises(ModelError, match="finite"):
        ctl.advance(math.nan)
    # a start pose out of the limits is refused, as a target's angles are (not clamped silently)
    with pytest.raises(ModelError, match=r"right_arm\.elbow_flex: -0\.2 rad is outside"):
        ctl.reset(0.0, {"right_arm": {"elbow_flex": -0.2}})


def test_output_filter_is_smooth_and_lags(human: Body) -> None:
    """The servo command (filtered q) starts at rest and has continuous velocity while q jumps."""
    ctl = Controller(human)
    ctl.add(Target("right_leg", 0.0, angles={"knee_flex": 1.0}))
    v_prev = 0.0
    worst = 0.0
    for k in range(1, 300):
        ctl.advance(k / 1000)
        v = float(ctl.velocities("right_leg")[3])
        worst = max(worst, abs(v - v_prev))
        v_prev = v
        assert ctl.angles("right_leg")[3] <= ctl.state("right_leg")[3] + 1e-12  # output lags the state
    assert worst < 0.05  # rad/s per ms: no velocity jump
    assert kinematics.end_point(human.chain("right_leg"), ctl.angles("right_leg"))[0] < 0


def test_a_long_reactive_run_keeps_memory_bounded(human: Body) -> None:
    """A locomotion-style caller appends a target every cycle for a long time."""
    ctl = Controller(human)
    first = None
    for k in range(3000):
        t = k * 0.005
        (ident,) = ctl.add(Target("right_leg", t, angles={"knee_flex": 0.2 + 0.1 * (k % 2)}))
        first = ident if first is None else first
        ctl.advance(t + 0.005)
    assert len(ctl.tracks.by_id) <= 1100
    # every other track keeps its start row; the leg's angle track the rows the blend can still
    # reach: the last completed one, the one before it, the WINDOW steps under way and the newest
    tracks = [track for per_chain in ctl.tracks.tracks for track in per_chain]
    assert sum(len(track.rows) for track in tracks) <= len(tracks) - 1 + WINDOW + 3
    assert ctl.reached(ident) in (True, False)  # recent ids stay known
    with pytest.raises(ModelError, match="no target"):
        ctl.reached(first)
