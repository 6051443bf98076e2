"""``smhw plot``: a recording as one picture: end-point paths, speed profiles, joint angles.

:func:`plot_recording` is what other tools call to picture a run (the runtime's demo writes its
show with it); it takes a CSV path or a :class:`~smhw.viz.recording.Recording`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from smhw import motorlaws
from smhw.fileio import save_figure
from smhw.viz.mpl import pyplot
from smhw.viz.recording import Recording, read_recording

MOVING = 0.005
"""m: a chain whose end point travels less than this is left out of the picture."""


def moving_chains(rec: Recording) -> list[str]:
    """Chains with end points that actually move, in recording order."""
    out = []
    for chain in rec.chains_with_end_points:
        x = rec.end_point(chain)
        if np.all(np.isfinite(x)) and motorlaws.path_length(x) > MOVING:
            out.append(chain)
    return out


def plot_recording(
    recording: Recording | str | Path,
    out: str | Path,
    *,
    chains: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """Write a PNG of ``recording``: paths (front and side views), speeds, joint angles of ``chains``.

    ``chains`` defaults to every chain whose end point moves; their angular-only children (hands)
    are drawn in the joint-angle panel too. Returns the path written.
    """
    rec = recording if isinstance(recording, Recording) else read_recording(recording)
    picked = list(chains) if chains is not None else moving_chains(rec)
    for c in picked:
        rec.end_point(c)  # names a missing chain clearly
    plt = pyplot()
    fig = plt.figure(figsize=(11, 8.5), dpi=100)
    grid = fig.add_gridspec(3, 2, height_ratios=[1.2, 0.8, 1.0])
    front = fig.add_subplot(grid[0, 0])
    side = fig.add_subplot(grid[0, 1])
    speed = fig.add_subplot(grid[1, :])
    angles = fig.add_subplot(grid[2, :])
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, chain in enumerate(picked):
        x = rec.end_point(chain)
        colour = colours[i % len(colours)]
        front.plot(-x[:, 1], x[:, 2], color=colour, label=chain)
        front.plot(-x[0, 1], x[0, 2], "o", color=colour, ms=4)
        side.plot(x[:, 0], x[:, 2], color=colour, label=chain)
        side.plot(x[0, 0], x[0, 2], "o", color=colour, ms=4)
        speed.plot(rec.t, motorlaws.speed(rec.t, x), color=colour, label=chain)
    front.set(
        title="end points, front view (signer's right to the right)", xlabel="right (m)", ylabel="up (m)"
    )
    side.set(title="end points, side view", xlabel="forward (m)", ylabel="up (m)")
    for ax in (front, side):
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    speed.set(title="end-point speed", xlabel="t (s)", ylabel="m/s")
    speed.grid(alpha=0.3)
    shown = _angle_columns(rec, picked)
    for name, col in shown:
        angles.plot(rec.t, np.degrees(col), lw=0.9, label=name)
    angles.set(title="joint angles", xlabel="t (s)", ylabel="deg")
    angles.grid(alpha=0.3)
    if picked:
        front.legend(fontsize=8, loc="best")
        speed.legend(fontsize=8, loc="upper right")
    if shown and len(shown) <= 16:
        angles.legend(fontsize=7, ncol=4, loc="upper right")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(out)
    save_figure(fig, path)
    plt.close(fig)
    return path


def _angle_columns(rec: Recording, chains: Sequence[str]) -> list[tuple[str, np.ndarray]]:
    """The joint columns of the chosen chains and of hands on them (``right_arm`` -> ``right_hand``)."""
    wanted = list(chains)
    for c in chains:
        if c.endswith("_arm"):
            wanted.append(c[: -len("_arm")] + "_hand")
    out = []
    for chain in wanted:
        for joint, col in rec.joints(chain).items():
            if np.all(np.isfinite(col)) and np.ptp(col) > 1e-4:
                out.append((f"{chain}.{joint}", col))
    return out
