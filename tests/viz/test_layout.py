"""The picture's layout, measured with matplotlib's renderer: with the signer's 46 joints (the demo
picture, signer-demo.png) the two top panels' titles overlapped, because the joint-angle legend
beside the bottom panel took its width from every panel. Now no two panel texts overlap and the
legend covers no panel."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from smhw.model.config import load_body
from smhw.viz.mpl import pyplot
from smhw.viz.plot import draw_recording
from smhw.viz.recording import read_recording

from ..conftest import HUMAN, ROOT


def _recording(tmp_path: Path, config: Path) -> Path:
    """Every joint of the body's arms and hands turning a little, the arms' end points moving."""
    body = load_body(config)
    arms = [c.name for c in body.chains if c.name.endswith("_arm")]
    joints = [
        f"{c.name}.{j.name}" for c in body.chains if c.name.endswith(("_arm", "_hand")) for j in c.joints
    ]
    ends = [f"{a}.{x}" for a in arms for x in "xyz"]
    rows = [["t", *ends, *joints]]
    for i in range(101):
        t = i / 50
        rows.append(
            [f"{t:g}"]
            + [f"{0.3 + 0.1 * math.sin(t + k):.4f}" for k in range(len(ends))]
            + [f"{0.2 * math.sin(t + k / 7):.4f}" for k in range(len(joints))]
        )
    out = tmp_path / "rec.csv"
    out.write_text("".join(",".join(r) + "\n" for r in rows))
    return out


@pytest.mark.parametrize("config", [ROOT / "configs" / "signer.toml", HUMAN])
def test_no_panel_title_overlaps_another_and_the_legend_covers_no_panel(tmp_path: Path, config: Path) -> None:
    rec = read_recording(_recording(tmp_path, config))
    fig = draw_recording(rec, title="signer on the simulated bus: hello, more")
    try:
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        titles = [ax.title.get_window_extent(r) for ax in fig.axes]
        for i, a in enumerate(titles):
            assert a.x0 >= 0 and a.x1 <= fig.bbox.width, f"title {i} is cut by the figure's edge"
            for b in titles[i + 1 :]:
                assert not a.overlaps(b), "two panel titles overlap"
        angles = next(ax for ax in fig.axes if ax.get_title() == "joint angles")
        legend = angles.get_legend()
        assert legend is not None and len(legend.get_texts()) == len(rec.joints("right_arm")) + sum(
            len(rec.joints(c)) for c in rec.chains if c != "right_arm" and c.endswith(("_arm", "_hand"))
        )
        box = legend.get_window_extent(r)
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(r)), f"the legend covers {ax.get_title()!r}"
            assert not box.overlaps(ax.xaxis.label.get_window_extent(r)), "the legend covers an axis label"
    finally:
        pyplot().close(fig)
