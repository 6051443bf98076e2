"""``smhw preview``: a gesture performed by a body, as a GIF or a PNG strip of key frames.

The gesture is compiled and run through the model in memory (as ``smhw generate`` would), then
the stick figure of :mod:`smhw.viz.stick` is drawn at each frame: an animation (GIF, matplotlib's
PillowWriter) or the poses at the gestures' sync points side by side (PNG).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from smhw.errors import ConfigError
from smhw.fileio import check_output, save_figure
from smhw.gesture.compiler import Score
from smhw.gesture.library import compile_score
from smhw.gesture.space import SigningSpace
from smhw.model.chains import Body
from smhw.viz.mpl import pyplot
from smhw.viz.recording import Recording, simulate
from smhw.viz.stick import Skeleton, skeleton

STYLE = {
    "torso": {"color": "0.45", "lw": 3.0},
    "arm": {"color": "tab:blue", "lw": 2.5},
    "hand": {"color": "tab:orange", "lw": 1.0},
    "leg": {"color": "0.6", "lw": 2.0},
}
MAX_FRAMES_IN_STRIP = 8
KEY_POINTS = ("ready", "stroke", "stroke_end")


def poses_at(body: Body, rec: Recording, i: int) -> dict[str, np.ndarray]:
    """Joint vectors of every chain at row ``i`` of a recording."""
    out = {}
    for chain in body.chains:
        cols = rec.joints(chain.name)
        out[chain.name] = np.array(
            [cols[j][i] if j in cols else chain.rest[k] for k, j in enumerate(chain.joint_names)]
        )
    return out


def _limits(
    space: SigningSpace, body: Body
) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    h = space.stature
    z0 = space.shoulder_z
    has_legs = any(c.name.endswith("_leg") for c in body.chains)
    bottom = z0 - (0.818 if has_legs else 0.40) * h
    top = z0 + 0.20 * h
    half = 0.5 * (top - bottom)
    return (space.shoulder_x - 0.5 * half, space.shoulder_x + 1.5 * half), (-half, half), (bottom, top)


def _setup(ax: Any, limits: tuple[tuple[float, float], ...], title: str) -> None:
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    ax.set_zlim(*limits[2])
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=12, azim=28)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_zticks([])
    ax.set_title(title, fontsize=9)


def _head_ring(centre: np.ndarray, radius: float) -> list[np.ndarray]:
    s = np.linspace(0, 2 * np.pi, 40)
    front = np.column_stack(
        [centre[0] + 0 * s, centre[1] + radius * np.cos(s), centre[2] + radius * np.sin(s)]
    )
    side = np.column_stack(
        [centre[0] + radius * np.cos(s), centre[1] + 0 * s, centre[2] + radius * np.sin(s)]
    )
    return [front, side]


def draw(ax: Any, skel: Skeleton) -> list[Any]:
    """Draw a skeleton on a 3D axis; returns the line artists, in strip order then the head rings."""
    lines = []
    for kind, pts in skel.strips:
        (line,) = ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], **STYLE[kind])
        lines.append(line)
    for ring in _head_ring(*skel.head):
        (line,) = ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color="0.45", lw=1.5)
        lines.append(line)
    return lines


def key_frame_times(score: Score, limit: int = MAX_FRAMES_IN_STRIP) -> list[tuple[float, str]]:
    """(time, caption) of the strip: the start, each gesture's ready/stroke/stroke_end, the end."""
    out: dict[float, str] = {0.0: "start"}
    for tl in score.timelines:
        for p in KEY_POINTS:
            out.setdefault(round(tl.points[p], 3), f"{tl.gesture}: {p}")
    out.setdefault(round(score.duration + 0.3, 3), "end")
    times = sorted(out.items())
    if len(times) > limit:
        pick = np.linspace(0, len(times) - 1, limit).round().astype(int)
        times = [times[i] for i in sorted(set(pick))]
    return times


def preview(
    sources: str | Path | Sequence[str | Path],
    body: Body,
    out: str | Path,
    *,
    fps: float = 15.0,
    dominant: Literal["right", "left"] = "right",
    search_path: str | Path | Sequence[str | Path] = (),
) -> Path:
    """Render gesture file(s) performed by ``body`` to ``out`` (.gif: animation, .png: key frames)."""
    path = Path(out)
    kind = path.suffix.lower()
    if kind not in (".gif", ".png"):
        raise ConfigError(
            f"cannot write {kind or 'a file without suffix'}: use .gif (animation) or .png (key frames)",
            key="-o",
        )
    check_output(path)  # before the work, not after it
    score = compile_score(sources, body, dominant=dominant, search_path=search_path)
    frames_per_second = max(1, round(fps))
    rate = float(frames_per_second) if kind == ".gif" else 200.0
    rec = simulate(body, score.targets, record_rate=rate, duration=score.duration + 0.6)
    space = SigningSpace(body)
    if kind == ".gif":
        _animate(body, space, rec, path, frames_per_second)
    else:
        _strip(body, space, rec, score, path)
    return path


def _strip(body: Body, space: SigningSpace, rec: Recording, score: Score, path: Path) -> None:
    plt = pyplot()
    times = key_frame_times(score)
    fig = plt.figure(figsize=(2.6 * len(times), 3.4), dpi=100)
    limits = _limits(space, body)
    for n, (t, caption) in enumerate(times, start=1):
        ax = fig.add_subplot(1, len(times), n, projection="3d")
        i = min(int(np.searchsorted(rec.t, t)), len(rec.t) - 1)
        draw(ax, skeleton(body, poses_at(body, rec, i), space))
        _setup(ax, limits, f"{caption}\nt = {rec.t[i]:.2f} s")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def _animate(body: Body, space: SigningSpace, rec: Recording, path: Path, fps: int) -> None:
    from matplotlib.animation import FuncAnimation, PillowWriter

    plt = pyplot()
    fig = plt.figure(figsize=(4.2, 4.6), dpi=80)
    ax = fig.add_subplot(projection="3d")
    limits = _limits(space, body)
    _setup(ax, limits, "")
    lines = draw(ax, skeleton(body, poses_at(body, rec, 0), space))
    hands = [c for c in rec.chains_with_end_points if c.endswith("_arm")]
    trails = [ax.plot([], [], [], ":", color="tab:blue", lw=0.8)[0] for _ in hands]

    def update(i: int) -> list[Any]:
        skel = skeleton(body, poses_at(body, rec, i), space)
        for line, (_, pts) in zip(lines, skel.strips, strict=False):
            line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        for trail, chain in zip(trails, hands, strict=True):
            x = rec.end_point(chain)[: i + 1]
            trail.set_data_3d(x[:, 0], x[:, 1], x[:, 2])
        ax.set_title(f"t = {rec.t[i]:.2f} s", fontsize=9)
        return [*lines, *trails]

    anim = FuncAnimation(fig, update, frames=len(rec.t), blit=False)
    try:
        anim.save(str(path), writer=PillowWriter(fps=fps))
    except OSError as exc:
        raise ConfigError(f"cannot write it: {exc.strerror or exc}", file=Path(path)) from None
    plt.close(fig)
