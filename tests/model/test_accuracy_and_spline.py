"""Two target options: an accuracy (Fitts' W) that slows the final approach, and spline weights
that keep the virtual target moving through evenly spaced targets. Without them nothing changes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from smhw import motorlaws
from smhw.errors import ConfigError
from smhw.model.chains import Body
from smhw.model.coarticulation import homing_gain
from smhw.model.controller import Controller, ModelError
from smhw.model.reference import ReferenceController
from smhw.model.targets import Target, dumps_targets, load_targets, loads_targets, save_targets
from smhw.model.timing import movement_time

ARM_START = {"shoulder_flex": 0.5, "shoulder_abd": 0.26, "shoulder_rot": 0.7, "elbow_flex": 1.75}
DIAGONAL = np.array([0.6, 0.5, 0.62]) / np.linalg.norm([0.6, 0.5, 0.62])


def arm(body: Body, cls: type[Controller] = Controller) -> tuple[Controller, np.ndarray]:
    ctl = cls(body, pose={"right_arm": ARM_START})
    return ctl, ctl.end_point("right_arm")


def run(ctl: Controller, until: float, dt: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """Advance in steps of dt; the filtered end point of the right arm at each step."""
    ts = np.arange(1, round(until / dt) + 1) * dt
    xs = np.empty((len(ts), 3))
    for k, t in enumerate(ts):
        ctl.advance(float(t))
        xs[k] = ctl.end_point("right_arm")
    return ts, xs


def reach(body: Body, distance: float, accuracy: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A crisp reach along the diagonal, stepping at t = 0.5 s; returns t, end points and the goal."""
    ctl, x0 = arm(body)
    goal = x0 + distance * DIAGONAL
    ctl.add(Target("right_arm", 1.0, position=tuple(goal), tau=0.005, accuracy=accuracy))
    t, x = run(ctl, 2.5)
    return t, x, goal


def settle(t: np.ndarray, x: np.ndarray, goal: np.ndarray, radius: float) -> float:
    """From movement onset (5 % of peak speed) until the end point stays within radius."""
    v = motorlaws.speed(t, x)
    first, _ = motorlaws.movement_window(v)
    outside = np.nonzero(np.linalg.norm(x - goal, axis=1) > radius)[0]
    return float(t[outside[-1] + 1] - t[first])


# ---- accuracy ------------------------------------------------------------------------------------


def test_homing_gain_is_the_loops_own_for_loose_targets_and_falls_for_tight_ones(human: Body) -> None:
    p = human.chain("right_arm").loop
    d = 0.2
    loose = 2 * p.gain_knee * d  # the target zone reaches out to the sigmoid's knee
    assert homing_gain(p, loose, d) == homing_gain(p, 10 * loose, d) == p.gain_high
    gains = [homing_gain(p, w, d) for w in (loose / 2, loose / 8, loose / 64, 1e-9)]
    assert gains == sorted(gains, reverse=True) and gains[0] < p.gain_high
    assert p.gain_low < gains[-1] < p.gain_low + 0.01 * (p.gain_high - p.gain_low)
    # relative accuracy is what counts (isochrony); exponent 0 turns the effect off
    assert homing_gain(p, 0.01, 0.1) == pytest.approx(homing_gain(p, 0.03, 0.3))
    off = p.model_copy(update={"accuracy_exponent": 0.0})
    assert homing_gain(off, 0.001, 0.3) == p.gain_high


def test_without_accuracy_or_with_a_loose_one_the_reach_is_unchanged(human: Body) -> None:
    _, plain, _ = reach(human, 0.2, None)
    _, loose, _ = reach(human, 0.2, 0.2)  # W / 2 = 0.1 m >= eps_c D = 0.04 m
    np.testing.assert_array_equal(plain, loose)


def test_tighter_targets_take_longer_by_log_d_over_w_and_keep_one_bell(human: Body) -> None:
    rows = []
    for d, w in ((0.1, 0.04), (0.1, 0.01), (0.2, 0.04), (0.2, 0.02), (0.2, 0.005)):
        t, x, goal = reach(human, d, w)
        v = motorlaws.speed(t, x)
        assert motorlaws.speed_profile(t, x).peaks == 1, (d, w)
        assert float(np.linalg.norm(x[-1] - goal)) < w / 4  # it does get there
        rows.append((d, w, settle(t, x, goal, w / 2), float(v.max())))
    times = {(d, w): mt for d, w, mt, _ in rows}
    peaks = {(d, w): pk for d, w, _, pk in rows}
    assert times[(0.2, 0.04)] < times[(0.2, 0.02)] < times[(0.2, 0.005)]
    assert peaks[(0.2, 0.04)] > peaks[(0.2, 0.02)] > peaks[(0.2, 0.005)]  # slower for tighter targets
    assert times[(0.1, 0.01)] > times[(0.1, 0.04)] + 0.1
    assert times[(0.1, 0.01)] == pytest.approx(times[(0.2, 0.02)], abs=0.01)  # equal D / W, equal time
    # MT against ID = log2(D / W + 1): a slope in the human band (80-200 ms per bit)
    ids = [math.log2(d / w + 1) for d, w, _, _ in rows]
    slope = float(np.polyfit(ids, [mt for _, _, mt, _ in rows], 1)[0])
    assert 0.08 <= slope <= 0.2, slope


def test_reached_means_within_half_the_accuracy(human: Body) -> None:
    ctl, x0 = arm(human)
    goal = x0 + 0.2 * DIAGONAL
    plain = ctl.add(Target("right_arm", 1.0, position=tuple(goal), tau=0.005))[0]
    ctl_w, _ = arm(human)
    wide = ctl_w.add(Target("right_arm", 1.0, position=tuple(goal), tau=0.005, accuracy=0.04))[0]
    for k in range(1, 3000):
        ctl.advance(k / 1000)
        ctl_w.advance(k / 1000)
        err = float(np.linalg.norm(ctl_w.end_point("right_arm") - goal))
        if 0.006 < err < 0.02:
            assert ctl_w.reached(wide)
            break
    else:
        raise AssertionError("the reach never passed 6-20 mm from its goal")
    assert not ctl.reached(plain)  # the same moment, 5 mm tolerance: not there yet


def test_a_hold_after_an_accurate_target_waits_for_its_slower_arrival(human: Body) -> None:
    p = human.chain("right_arm").loop
    assert movement_time(p, gain_high=homing_gain(p, 0.002, 0.2)) > movement_time(p) + 0.1
    ctl, x0 = arm(human)
    a, b = x0 + 0.2 * DIAGONAL, x0 + np.array([0.0, 0.0, 0.1])
    ctl.add(
        [
            Target("right_arm", 1.0, position=tuple(a), tau=0.005, accuracy=0.002, hold=0.2),
            Target("right_arm", 1.2, position=tuple(b), tau=0.005),
        ]
    )
    t, x = run(ctl, 4.0)
    v = motorlaws.speed(t, x)
    near = np.linalg.norm(x - a, axis=1) < 0.001
    assert near.any()  # arrives within W / 2
    arrived = int(np.argmax(near))
    left = arrived + int(np.argmax(np.linalg.norm(x[arrived:] - a, axis=1) > 0.002))
    assert t[left] - t[arrived] >= 0.2  # and stays for the hold before setting off
    assert float(v[arrived:left].min()) < 0.01 * float(v.max())


# ---- spline weights ------------------------------------------------------------------------------


def line_targets(x0: np.ndarray, interval: float, tau: float, blend: str, n: int = 12) -> list[Target]:
    step = np.array([0.0, 0.0, 0.01])
    return [
        Target("right_arm", 0.5 + k * interval, position=tuple(x0 + k * step), tau=tau, blend=blend)  # type: ignore[arg-type]
        for k in range(1, n + 1)
    ]


def virtual_speed(ctl: Controller, ts: Sequence[float]) -> np.ndarray:
    xs = np.array([ctl.virtual_target("right_arm", t) for t in ts])
    return np.asarray(np.linalg.norm(np.diff(xs, axis=0), axis=1) / np.diff(ts))


def test_spline_weights_spaced_at_their_knots_move_the_virtual_target_at_constant_speed(human: Body) -> None:
    dt = 0.1
    ctl, x0 = arm(human)
    targets = line_targets(x0, dt, tau=2 * dt * dt / 3, blend="spline")  # h = sqrt(1.5 tau) = dt
    ctl.add(targets)
    v = virtual_speed(ctl, np.arange(0.5 + 3 * dt, 0.5 + 9 * dt, 0.001))
    np.testing.assert_allclose(v, 0.01 / dt, rtol=1e-9)
    # at a target's time only it and its two neighbours weigh: 1/6, 2/3, 1/6 (a uniform cubic B-spline)
    for j in (4, 5, 6):
        expect = (np.array(targets[j - 1].position) + 4 * np.array(targets[j].position)) / 6 + np.array(
            targets[j + 1].position
        ) / 6
        np.testing.assert_allclose(ctl.virtual_target("right_arm", targets[j].t), expect, atol=1e-12)


def test_spline_weights_of_the_compilers_width_keep_moving(human: Body) -> None:
    dt = 0.1
    ctl, x0 = arm(human)
    ctl.add(line_targets(x0, dt, tau=2 * (0.4 * dt) ** 2, blend="spline"))  # sigma = 0.4 x interval
    v = virtual_speed(ctl, np.arange(0.5 + 3 * dt, 0.5 + 9 * dt, 0.001))
    assert float(v.min()) / float(v.mean()) > 0.8 and float(v.max()) / float(v.mean()) < 1.2


def test_a_spline_target_from_rest_leaves_exactly_at_rest(human: Body) -> None:
    ctl, x0 = arm(human)
    q0 = ctl.state("right_arm")
    tau = 0.02
    ctl.add(Target("right_arm", 1.0, position=tuple(x0 + 0.1 * DIAGONAL), tau=tau, blend="spline"))
    h = math.sqrt(1.5 * tau)
    ctl.advance(0.5 - 1.5 * h - 0.002)  # the crossover is centred at 0.5 s and spans +-1.5 h
    np.testing.assert_array_equal(ctl.state("right_arm"), q0)
    ctl.advance(0.5)
    assert not np.array_equal(ctl.state("right_arm"), q0)


def test_kernel_matches_reference_with_spline_and_accuracy_targets(human: Body) -> None:
    ctls = [arm(human, Controller)[0], arm(human, ReferenceController)[0]]
    x0 = ctls[0].end_point("right_arm")
    for ctl in ctls:
        ctl.add(
            [
                Target("right_arm", 0.08, position=tuple(x0 + 0.12 * DIAGONAL), tau=0.004, accuracy=0.004),
                *(
                    Target(
                        "right_arm",
                        0.12 + 0.04 * k,
                        position=tuple(x0 + np.array([0.05 * math.cos(k), 0.05 * math.sin(k), 0.02 * k])),
                        orientation=(math.cos(0.1 * k), 0.0, math.sin(0.1 * k), 0.0) if k % 2 else None,
                        tau=0.0005,
                        blend="spline",
                        accuracy=0.01 if k == 3 else None,
                        hold=0.02 if k == 2 else 0.0,
                    )
                    for k in range(1, 5)
                ),
                Target("right_hand", 0.05, angles={"index_mcp_flex": 1.0}, blend="spline"),
                Target("right_hand", 0.15, angles={"index_pip": 0.8}, tau=0.01, blend="spline"),
            ]
        )
    for k in range(1, 401):
        t = k / 1000
        assert ctls[0].advance(t) == ctls[1].advance(t)
        if k % 50 == 0:
            for name in ("q", "y", "v"):
                np.testing.assert_allclose(getattr(ctls[0], name), getattr(ctls[1], name), rtol=0, atol=1e-9)
    assert float(np.max(np.abs(ctls[0].q - arm(human)[0].q))) > 0.2  # it really moves
    np.testing.assert_array_equal(ctls[0].cstate_i, ctls[1].cstate_i)


def test_virtual_target_refuses_an_unknown_kind(human: Body) -> None:
    ctl, _ = arm(human)
    with pytest.raises(ModelError, match="unknown target kind 'pose'"):
        ctl.virtual_target("right_arm", 0.1, "pose")
    np.testing.assert_allclose(ctl.virtual_target("right_arm", 0.1), ctl.end_point("right_arm"), atol=1e-12)


# ---- the target file -----------------------------------------------------------------------------

FILE = """\
version = 1
[defaults]
blend = "spline"
[[target]]
chain = "right_arm"
t = 0.8
position = [0.30, -0.20, -0.25]
accuracy = 0.02
[[target]]
chain = "right_hand"
t = 0.8
angles = { index_mcp_flex = 1.2 }
blend = "gaussian"
"""


def test_target_file_accuracy_and_blend(human: Body, tmp_path: Path) -> None:
    arm_t, hand_t = loads_targets(FILE, human, "w.toml")
    assert (arm_t.accuracy, arm_t.blend) == (0.02, "spline")
    assert (hand_t.accuracy, hand_t.blend) == (None, "gaussian")
    path = tmp_path / "again.toml"
    save_targets(path, [arm_t, hand_t])
    assert load_targets(path, human) == [arm_t, hand_t]
    assert "accuracy = 0.02" in dumps_targets([arm_t]) and 'blend = "spline"' in dumps_targets([arm_t])
    assert "accuracy" not in dumps_targets([hand_t]) and "blend" not in dumps_targets([hand_t])


@pytest.mark.parametrize(
    ("change", "line", "key", "words"),
    [
        (("accuracy = 0.02", "accuracy = 0"), 8, "target[0].accuracy", "greater than 0"),
        (("accuracy = 0.02", "accuracy = -0.01"), 8, "target[0].accuracy", "greater than 0"),
        (("accuracy = 0.02", "accuracy = nan"), 8, "target[0].accuracy", "finite"),
        (('blend = "gaussian"', "accuracy = 0.01"), 13, "target[1].accuracy", "applies to a position"),
        (('blend = "gaussian"', 'blend = "bezier"'), 13, "target[1].blend", "'gaussian' or 'spline'"),
        (('blend = "spline"', 'blend = "linear"'), 3, "defaults.blend", "'gaussian' or 'spline'"),
    ],
)
def test_bad_accuracy_or_blend_names_file_line_field(
    human: Body, change: tuple[str, str], line: int, key: str, words: str
) -> None:
    text = FILE.replace(*change, 1)
    assert text != FILE
    with pytest.raises(ConfigError) as exc:
        loads_targets(text, human, "bad.toml")
    msg = str(exc.value)
    assert msg.startswith(f"bad.toml:{line}: {key}:"), msg
    assert words in msg, msg


def test_api_refuses_bad_accuracy_and_blend(human: Body) -> None:
    ctl = Controller(human)
    for target, words in (
        (Target("right_arm", 1.0, position=(0.3, -0.2, -0.2), accuracy=0.0), "accuracy: must be > 0 m"),
        (Target("right_arm", 1.0, position=(0.3, -0.2, -0.2), accuracy=math.inf), "accuracy: must be finite"),
        (Target("right_hand", 1.0, angles={"index_pip": 0.5}, accuracy=0.01), "applies to a position"),
        (Target("right_arm", 1.0, position=(0.3, -0.2, -0.2), blend="cubic"), "unknown blend 'cubic'"),  # type: ignore[arg-type]
    ):
        with pytest.raises(ModelError, match=words):
            ctl.add(target)
