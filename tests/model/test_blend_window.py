"""The blend's window: however closely Gaussian targets follow each other, the virtual target of
eq. 2.2 moves continuously (no step counted as done while it is still under way), and the kernel
and the reference leave out the same steps when more are under way than the window holds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smhw.model.chains import Body
from smhw.model.controller import Controller
from smhw.model.layout import WINDOW
from smhw.model.reference import ReferenceController
from smhw.model.targets import Target

ARM_START = {"shoulder_flex": 0.5, "shoulder_abd": 0.26, "shoulder_rot": 0.7, "elbow_flex": 1.75}
GAP = 0.1
"""s between successive targets."""
STEP = 0.01
"""m between successive targets, along one line."""


def line(ctl: Controller, sigma_over_gap: float, n: int = 40) -> float:
    """Gaussian targets every GAP along a vertical line from the hand; returns the logistic width."""
    x0 = ctl.end_point("right_arm")
    up = np.array([0.0, 0.0, STEP])
    tau = 2.0 * (sigma_over_gap * GAP) ** 2
    ctl.add([Target("right_arm", 0.5 + k * GAP, position=tuple(x0 + k * up), tau=tau) for k in range(1, n)])
    return tau / (2.0 * max(GAP, math.sqrt(tau / 2.0)))  # coarticulation: s = tau / (2 gap)


@pytest.mark.parametrize("sigma_over_gap", [0.3, 0.4, 0.7, 1.0, 1.5])
def test_the_virtual_target_moves_continuously_through_closely_spaced_targets(
    human: Body, sigma_over_gap: float
) -> None:
    """0.4 is the gesture compiler's default width; at 1.5 over a hundred steps are under way at
    once, far more than the window holds. The old rule (the oldest step counted as done when a
    fifth one started) jumped 0.94 of a step within one millisecond at 0.4."""
    ctl = Controller(human, pose={"right_arm": ARM_START})
    s = line(ctl, sigma_over_gap)
    dt = 0.001
    ts = np.arange(0.5 + 8 * GAP, 0.5 + 28 * GAP, dt)  # well inside the line of targets
    xs = np.array([ctl.virtual_target("right_arm", float(t)) for t in ts])
    moved = np.linalg.norm(np.diff(xs, axis=0), axis=1) / STEP
    # each step is a logistic of width s, the steps GAP apart: their slopes sum to at most
    # 1 / (4 s) + 1 / GAP steps per second, so no tick may move the target further than that
    bound = dt * (1.0 / (4.0 * s) + 1.0 / GAP)
    assert float(moved.max()) <= bound * (1.0 + 1e-6), (float(moved.max()), bound)
    # and it does move: along the line it covers one step per GAP on average
    assert float(np.sum(moved)) == pytest.approx(len(moved) * dt / GAP, rel=0.02)


def test_kernel_and_reference_leave_out_the_same_steps_when_more_are_under_way(human: Body) -> None:
    pose = {"right_arm": ARM_START}
    ctls = [Controller(human, pose=pose), ReferenceController(human, pose=pose)]
    for ctl in ctls:
        s = line(ctl, 1.5, n=60)
        ctl.add(
            [
                Target("right_hand", 0.05 + 0.02 * k, angles={"index_mcp_flex": 0.3 + 0.2 * math.sin(k)})
                for k in range(60)
            ]
        )
    under_way = 2 * 27.6 * s / GAP  # logistics between 1e-12 and 1 - 1e-12
    assert under_way > 2 * WINDOW
    for k in range(1, 1201):
        t = k / 1000
        assert ctls[0].advance(t) == ctls[1].advance(t)
        if k % 100 == 0:
            for name in ("q", "y", "v"):
                np.testing.assert_allclose(getattr(ctls[0], name), getattr(ctls[1], name), rtol=0, atol=1e-9)
            np.testing.assert_array_equal(ctls[0].cstate_i, ctls[1].cstate_i)
            np.testing.assert_allclose(
                ctls[0].virtual_target("right_arm", t), ctls[1].virtual_target("right_arm", t), atol=1e-12
            )
    assert float(np.max(np.abs(ctls[0].q - Controller(human, pose=pose).q))) > 0.05
